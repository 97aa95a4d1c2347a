"""The sim moves the robot the way the robot moves: wheels on their axles, torque through the
truss, members that catch the step edge."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from geotruss_core.step_plan import ActuatorCommandSample
from geotruss_core.truss.geometry import (
    ACTUATOR_OUTER_DIAMETER,
    FL,
    FR,
    FT,
    MB,
    MEMBERS,
    N_MEMBERS,
    RL,
    nominal_nodes,
)
from geotruss_sim import mjcf
from geotruss_sim.scenarios import Friction, get_scenario
from geotruss_sim.sim import TrussSim

HOLD = np.zeros(N_MEMBERS)


def _yawed(nodes: np.ndarray, yaw: float, shift: tuple[float, float]) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    out = nodes @ rz.T
    out[:, 0] += shift[0]
    out[:, 1] += shift[1]
    return out


def _run(sim: TrussSim, wheels: np.ndarray, seconds: float) -> None:
    for _ in range(int(round(seconds / 0.02))):
        sim.step(ActuatorCommandSample(0.0, HOLD, wheels), 0.02)


def _axle_yaw(sim: TrussSim) -> float:
    a = sim.axle_directions()[0]
    return math.atan2(a[1], a[0])


@pytest.mark.parametrize("yaw_deg", [0.0, 30.0])
def test_a_yawed_axle_rolls_along_its_rolling_direction_without_sideways_slip(
    yaw_deg: float,
) -> None:
    """Wheel speed 2 rad/s for 3 s with the truss yawed: the robot goes omega r t along the
    direction normal to its axles, not along world x, and does not slide along the axles."""
    sc = get_scenario("source")
    p0 = _yawed(nominal_nodes(sc.params()), math.radians(yaw_deg), (-1.5, 0.0))
    sim = TrussSim(sc, start_nodes=p0)
    sim.reset(settle_s=1.0)
    axle = sim.axle_directions()[0]
    roll_dir = np.array([-axle[1], axle[0], 0.0])  # horizontal normal of the axle (forward)
    roll_dir *= np.sign(roll_dir[0])
    yaw0 = _axle_yaw(sim)
    c0 = sim.node_positions().mean(axis=0)
    slip0 = sim.diagnostics().wheel_slip_m.copy()
    omega, t = 2.0, 3.0
    _run(sim, np.full(4, omega), t)
    dc = sim.node_positions().mean(axis=0) - c0
    along = float(dc @ roll_dir)
    side = float(dc @ axle)
    commanded = omega * sc.params().wheel_radius * t
    assert along == pytest.approx(commanded, rel=0.03)  # spin-up takes a few tens of ms
    assert abs(side) < 0.5e-3
    assert np.all(sim.diagnostics().wheel_slip_m - slip0 < 1e-3)
    assert abs(math.degrees(_axle_yaw(sim) - yaw0)) < 0.2
    assert np.allclose(sim.state().wheel_speeds, omega, atol=0.05)


def test_a_sideways_push_below_the_friction_limit_does_not_move_the_wheels() -> None:
    """Gravity tilted along the 30-degree axle: a push of half the friction limit holds (braked
    wheels, no roll along the axle), one and a half times the limit slides."""
    mu = 0.4
    sc = get_scenario("source").with_(friction=Friction(mu, mu, mu))
    p0 = _yawed(nominal_nodes(sc.params()), math.radians(30.0), (-1.5, 0.0))
    moved = {}
    for ratio in (0.5, 1.5):
        sim = TrussSim(sc, start_nodes=p0)
        sim.reset(settle_s=1.0)
        axle = sim.axle_directions()[0]
        c0 = sim.node_positions().mean(axis=0)
        g = sim.params.gravity
        sim.model.opt.gravity[:] = np.array([0.0, 0.0, -g]) + ratio * mu * g * axle
        _run(sim, np.zeros(4), 1.0)
        moved[ratio] = abs(float((sim.node_positions().mean(axis=0) - c0) @ axle))
    assert moved[0.5] < 0.5e-3
    assert moved[1.5] > 0.05


def _arm_moment_about_axle(sim: TrussSim, name: str) -> float:
    """Moment about the axle line that the torque arm's connect equality puts on the axle."""
    m, d = sim.model, sim.data
    mujoco.mj_forward(m, d)
    eq = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, f"torque_arm_{name}")
    rows = np.flatnonzero((d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY) & (d.efc_id == eq))
    f = np.array(d.efc_force[rows])  # force on body1 (the arm tip) in world axes
    tip = d.site_xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"arm_tip_{name}")]
    body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, mjcf.node_body(FL if name == "F" else RL))
    x = d.xmat[body].reshape(3, 3)[:, 0]
    return float(np.cross(tip - d.xpos[body], f) @ x)


def test_the_wheel_motor_torque_loads_the_truss_members_not_the_world() -> None:
    """Front wheels driven against the step wall: the motors' reaction reaches the truss (the
    torque arm's moment about the axle balances the motor torques, member forces change)."""
    sc = get_scenario("source").with_(height=0.30)
    sim = TrussSim(sc)  # front rims just before the wall
    sim.reset(settle_s=1.0)
    f0 = sim.state().forces.copy()
    arm0 = _arm_moment_about_axle(sim, "F")
    _run(sim, np.array([1.0, 1.0, 0.0, 0.0]), 0.6)
    st = sim.state()
    wheel_act = [
        mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_ACTUATOR, mjcf.wheel_actuator(w))
        for w in (0, 1)
    ]
    torque = float(np.sum(sim.data.actuator_force[wheel_act]))
    assert abs(torque) > 1.0  # the wheels push on the wall (stalled against it)
    arm = _arm_moment_about_axle(sim, "F")
    # the reaction on the axle is -torque about the hinge axis (-x): +torque about x
    assert arm - arm0 == pytest.approx(-torque, rel=0.15)
    assert float(np.max(np.abs(st.forces - f0))) > 2.0


def test_a_member_driven_into_the_step_edge_stops_there() -> None:
    """The front wheels on a 0.15 m step, MB behind the wall, the edge under the member FL-MB:
    MB lowered by its six members at 5 mm/s for 10 s (50 mm) drives FL-MB's capsule onto the
    edge 22 mm below; it stops there (its axis stays a capsule radius from the edge and MB stops
    short of its 50 mm) instead of passing through."""
    h, wall_x = 0.15, 0.15
    sc = get_scenario("source").with_(height=h, wall_x=wall_x)
    p = nominal_nodes(sc.params())
    p[[FL, FR, FT], 2] += h
    p[MB, 2] += 0.02
    sim = TrussSim(sc, start_nodes=p)
    sim.reset(settle_s=0.5)

    def edge_distance() -> float:
        q = sim.node_positions()
        s = np.linspace(0.0, 1.0, 801)[:, None]
        pts = q[MB] * (1 - s) + q[FL] * s
        return float(np.min(np.hypot(pts[:, 0] - wall_x, pts[:, 2] - h)))

    d0 = edge_distance()
    assert d0 > 0.5 * ACTUATOR_OUTER_DIAMETER + 0.015  # clear of the edge at the start
    q = sim.node_positions()
    rates = np.zeros(N_MEMBERS)
    for e, (i, j) in enumerate(MEMBERS):
        if MB in (i, j):
            k = int(j if i == MB else i)
            u = (q[MB] - q[k]) / np.linalg.norm(q[MB] - q[k])
            rates[e] = -0.005 * u[2]  # MB moving down at 5 mm/s
    for _ in range(500):
        sim.step(ActuatorCommandSample(0.0, rates, np.zeros(4)), 0.02)
    dmin = edge_distance()
    names = {
        mujoco.mj_id2name(sim.model, mujoco.mjtObj.mjOBJ_GEOM, g)
        for i in range(sim.data.ncon)
        for g in (int(sim.data.contact[i].geom1), int(sim.data.contact[i].geom2))
    }
    assert set(mjcf.member_geoms(10)) & names  # FL-MB's capsule touches the step
    assert mjcf.TOP_GEOM in names or mjcf.WALL_GEOM in names
    assert dmin < d0 - 0.015  # it was driven onto the edge ...
    assert dmin > 0.5 * ACTUATOR_OUTER_DIAMETER - 0.003  # ... and stopped on its surface
    assert sim.diagnostics().max_contact_penetration_m < 0.003
    # the edge carries the member: the truss is lifted off it instead (MB stops short of the
    # 50 mm it was driven; the rest is the wheels and rims rising)
    assert sim.node_positions()[MB, 2] - q[MB, 2] > -0.045
