"""The MJCF is generated from the truss model: its numbers are TrussParams', and scenarios load."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    MEMBERS,
    N_MEMBERS,
    NODE_NAMES,
    WHEEL_NODES,
    node_masses,
)
from geotruss_sim import mjcf
from geotruss_sim.errors import ScenarioError, SimError
from geotruss_sim.scenarios import get_scenario, load_scenarios
from geotruss_sim.sim import TrussSim, default_start_nodes

P = DEFAULT_PARAMS


@pytest.fixture(scope="module")
def sim() -> TrussSim:
    return TrussSim(get_scenario("source"))


def _id(m: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    i = mujoco.mj_name2id(m, kind, name)
    assert i >= 0, name
    return i


def test_members_are_tendons_with_the_model_stroke_rate_and_topology(sim: TrussSim) -> None:
    m = sim.model
    assert m.ntendon == N_MEMBERS
    for e, (i, j) in enumerate(MEMBERS):
        t = _id(m, mujoco.mjtObj.mjOBJ_TENDON, mjcf.member_tendon(e))
        assert m.tendon_limited[t]
        np.testing.assert_allclose(m.tendon_range[t], [P.length_min, P.length_max])
        adr = m.tendon_adr[t]
        sites = [m.wrap_objid[adr], m.wrap_objid[adr + 1]]
        assert sites == [
            _id(m, mujoco.mjtObj.mjOBJ_SITE, mjcf.node_site(int(i))),
            _id(m, mujoco.mjtObj.mjOBJ_SITE, mjcf.node_site(int(j))),
        ]
        a = _id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, mjcf.member_actuator(e))
        np.testing.assert_allclose(m.actuator_ctrlrange[a], [-P.member_rate_max, P.member_rate_max])
        lo, hi = m.actuator_actrange[a]
        assert P.length_min < lo < P.length_min + 1e-3 and P.length_max - 1e-3 < hi < P.length_max
        hold = mjcf.DEFAULT_OPTIONS.hold_force_ratio * P.member_force_max
        np.testing.assert_allclose(m.actuator_forcerange[a], [-hold, hold])


def test_wheels_have_model_radius_speed_and_torque_limits(sim: TrussSim) -> None:
    m = sim.model
    for w in range(4):
        g = _id(m, mujoco.mjtObj.mjOBJ_GEOM, mjcf.wheel_geom(w))
        assert m.geom_size[g][0] == pytest.approx(P.wheel_radius)
        a = _id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, mjcf.wheel_actuator(w))
        np.testing.assert_allclose(m.actuator_ctrlrange[a], [-P.wheel_speed_max, P.wheel_speed_max])
        np.testing.assert_allclose(
            m.actuator_forcerange[a], [-P.wheel_torque_max, P.wheel_torque_max]
        )
        # the wheel is centred on its node
        body = m.geom_bodyid[g]
        assert m.body_parentid[body] == _id(
            m, mujoco.mjtObj.mjOBJ_BODY, mjcf.node_body(WHEEL_NODES[w])
        )
        np.testing.assert_allclose(m.body_pos[body], 0.0)


def test_masses_come_from_the_model(sim: TrussSim) -> None:
    """Each node's body, its wheel rotor and the sleeve / torque-arm bodies taken from it add up
    to the node's model mass; the whole model weighs the robot's mass."""
    m = sim.model
    o = mjcf.DEFAULT_OPTIONS
    nm = node_masses(P)
    ends = [int(k) for e in mjcf.SLEEVE_MEMBERS for k in MEMBERS[e]]
    arm_nodes = [n for _, a, _, top in mjcf.AXLES for n in (a, top)]
    for i, name in enumerate(NODE_NAMES):
        b = _id(m, mujoco.mjtObj.mjOBJ_BODY, mjcf.node_body(i))
        total = m.body_mass[b] + (o.wheel_rotor_mass if i in WHEEL_NODES else 0.0)
        total += o.sleeve_mass * ends.count(i) + o.arm_mass * arm_nodes.count(i)
        assert total == pytest.approx(nm[i]), name
    assert float(np.sum(m.body_mass)) == pytest.approx(P.total_mass)


def test_payload_and_force_limit_of_a_scenario_reach_the_model() -> None:
    sc = get_scenario("perturbed")
    s = TrussSim(sc)
    assert float(np.sum(s.model.body_mass)) == pytest.approx(P.total_mass + 0.5)
    enh = TrussSim(get_scenario("enhanced"))
    a = mujoco.mj_name2id(enh.model, mujoco.mjtObj.mjOBJ_ACTUATOR, mjcf.member_actuator(0))
    assert enh.model.actuator_forcerange[a][1] == pytest.approx(
        mjcf.DEFAULT_OPTIONS.hold_force_ratio * 250.0
    )


def test_step_geometry_and_friction_follow_the_scenario() -> None:
    sc = get_scenario("perturbed")
    s = TrussSim(sc)
    m = s.model
    top = _id(m, mujoco.mjtObj.mjOBJ_GEOM, mjcf.TOP_GEOM)
    wall = _id(m, mujoco.mjtObj.mjOBJ_GEOM, mjcf.WALL_GEOM)
    ground = _id(m, mujoco.mjtObj.mjOBJ_GEOM, mjcf.GROUND_GEOM)
    assert m.geom_pos[top][2] + m.geom_size[top][2] == pytest.approx(sc.height)
    assert m.geom_pos[wall][0] - m.geom_size[wall][0] == pytest.approx(sc.wall_x)
    for g, mu in ((top, sc.friction.top), (wall, sc.friction.wall), (ground, sc.friction.ground)):
        assert m.geom_friction[g][0] == pytest.approx(mu)
        assert m.geom_priority[g] > 0  # the surface's friction is the one used
    # model-level numerics of ENVIRONMENT.md
    assert m.opt.timestep == pytest.approx(0.001)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC  # no sideways creep (mjcf docstring)
    assert m.opt.solver == mujoco.mjtSolver.mjSOL_NEWTON
    # self-collision off: robot geoms collide only with the world
    robot = [g for g in range(m.ngeom) if m.geom_bodyid[g] != 0 and m.geom_contype[g]]
    for g in robot:
        for h in robot:
            assert not (m.geom_contype[g] & m.geom_conaffinity[h])


def test_start_pose_is_the_planner_start_plus_offset() -> None:
    from geotruss_core.truss.outcomes import start_nodes

    sc = get_scenario("perturbed")
    assert sc.start_yaw_deg != 0.0
    p = default_start_nodes(sc, sc.params())
    p0 = start_nodes(sc.wall_x, sc.params())
    # a rigid motion: lengths kept, wheel centroid moved by the offset, axles turned by the yaw
    np.testing.assert_allclose(
        np.linalg.norm(p[MEMBERS[:, 0]] - p[MEMBERS[:, 1]], axis=1),
        np.linalg.norm(p0[MEMBERS[:, 0]] - p0[MEMBERS[:, 1]], axis=1),
    )
    w = list(WHEEL_NODES)
    np.testing.assert_allclose(
        p[w].mean(axis=0) - p0[w].mean(axis=0),
        [sc.start_offset[0], sc.start_offset[1], 0.0],
        atol=1e-12,
    )
    for a, b in ((0, 1), (6, 7)):
        d, d0 = p[b] - p[a], p0[b] - p0[a]
        yaw = np.degrees(np.arctan2(d[0], -d[1]) - np.arctan2(d0[0], -d0[1]))
        assert yaw == pytest.approx(-sc.start_yaw_deg) or yaw == pytest.approx(sc.start_yaw_deg)


def test_all_shipped_scenarios_load_and_have_the_issue_heights() -> None:
    sc = load_scenarios()
    heights = {k: v.height for k, v in sc.items()}
    assert heights == {
        "source": 0.10,
        "projected": 0.075,
        "perturbed": 0.075,
        "perturbed_no_yaw": 0.075,
        "enhanced": 0.30,
        "h046": 0.46,
        "prototype": 0.195,
    }
    assert sc["enhanced"].member_force_limit == 250.0
    assert sc["source"].member_force_limit == P.member_force_max
    assert sc["source"].friction.ground == P.friction
    assert sc["perturbed"].noise.enabled and not sc["source"].noise.enabled
    assert get_scenario(None, 0.075).name == "projected"
    assert get_scenario(None, 0.15).height == 0.15  # plain step of another height


@pytest.mark.parametrize(
    "text, needle",
    [
        ("scenarios: {a: {height: 0.9}}", "height"),
        ("scenarios: {a: {height: 0.1, friction: {ground: -1}}}", "friction.ground"),
        ("scenarios: {a: {height: 0.1, payload: {XX: 1.0}}}", "unknown node"),
        ("scenarios: {a: {height: 0.1, colour: red}}", "unknown key"),
        ("scenarios: {a: {height: 0.1, plan: {recompute_policy: sometimes}}}", "recompute_policy"),
        ("scenarios: {a: {height: 0.1, noise: {force_n: -1.0}}}", "noise.force_n"),
        ("scenarios: {a: {description: x}}", "'height' is required"),
        ("scenarios: [1, 2]", "scenarios"),
        ("scenarios: {a: {height: 0.1, start_offset: [0.0]}}", "start_offset"),
    ],
)
def test_bad_scenarios_are_rejected_with_the_key(tmp_path: Path, text: str, needle: str) -> None:
    f = tmp_path / "s.yaml"
    f.write_text(text)
    with pytest.raises(ScenarioError, match=needle):
        load_scenarios(f)


def test_unknown_scenario_and_mismatched_height_are_rejected() -> None:
    with pytest.raises(ScenarioError, match="unknown scenario"):
        get_scenario("nope")
    with pytest.raises(ScenarioError, match="does not match"):
        get_scenario("source", 0.2)


def test_start_pose_outside_the_stroke_is_rejected() -> None:
    s = TrussSim(get_scenario("source"))
    p = s.start_nodes.copy()
    p[2, 2] += 0.3  # FT far above: members to FT far too long
    with pytest.raises(SimError, match="outside its stroke"):
        s.place(p)
