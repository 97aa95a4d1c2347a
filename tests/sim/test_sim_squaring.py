"""Closed loop in MuJoCo: a robot that starts turned against the plan is turned square by the
controller, by rolling (wheels on their axles), with sideways slip under the execution bound."""

from __future__ import annotations

import math

import numpy as np

from geotruss_control.config import default_config_path, load_config
from geotruss_control.controller_core import ControllerCore
from geotruss_control.kinematic_robot import synthetic_plan
from geotruss_core.step_plan import ActuatorCommandSample
from geotruss_core.truss.geometry import WHEEL_NODES
from geotruss_sim.scenarios import get_scenario
from geotruss_sim.sim import TrussSim

SLIP_BOUND_M = 0.005  # geotruss_recording.execution.ExecutionLimits.slip_bound_m


def _yawed(nodes: np.ndarray, yaw_deg: float, shift: tuple[float, float]) -> np.ndarray:
    p = np.array(nodes, dtype=float)
    c = p[list(WHEEL_NODES)].mean(axis=0)
    a = math.radians(yaw_deg)
    rz = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    p[:, :2] = (p[:, :2] - c[:2]) @ rz.T + c[:2]
    p[:, 0] += shift[0]
    p[:, 1] += shift[1]
    return p


def _axle_yaw_deg(sim: TrussSim) -> np.ndarray:
    """Yaw of the front and rear axle against world y [deg], + nose left."""
    a = sim.axle_directions()[[0, 2]]
    return np.degrees(np.arctan(-a[:, 0] / a[:, 1]))


def test_a_yawed_robot_on_flat_ground_turns_square_by_rolling() -> None:
    """3 degrees of start yaw, 1.5 m from the wall: the controller's squaring knots (steer,
    reverse about the ICR, unsteer) bring both axles within 0.3 degrees of square before the
    plan's first knot, and no wheel slides more than the 5 mm bound along its axle."""
    sc = get_scenario("source")
    plan = synthetic_plan()
    cfg = load_config(default_config_path())
    start = _yawed(plan.nominal.nodes, 3.0, (-1.5, 0.02))
    sim = TrussSim(sc, start_nodes=start)
    sim.reset(settle_s=1.0)
    assert np.all(np.abs(_axle_yaw_deg(sim) - 3.0) < 0.2)
    core = ControllerCore(cfg, sc.params())
    core.set_plan(plan)
    cmd = ActuatorCommandSample.zero(sim.time)
    first_knot = None
    t_end = sim.time + 120.0
    while sim.time < t_end:
        st = sim.state()
        core.feed_state(st, st.stamp)
        out = core.tick(st.stamp)
        assert out.status.fault_code == 0, out.status.fault_text
        sim.step(cmd, cfg.dt)  # pipelined: the command acts one period late
        cmd = out.command
        assert out.reference is not None
        if first_knot is None:
            first_knot = out.reference.knot
        if out.reference.knot >= 0:  # the approach is done: the plan's first knot is next
            break
    assert first_knot is not None and first_knot < 0, "no squaring approach was made"
    assert out.reference.knot >= 0, f"squaring not finished by t = {sim.time:.1f} s"
    yaw = _axle_yaw_deg(sim)
    assert np.all(np.abs(yaw) < 0.3), f"axle yaw {yaw} deg after squaring"
    slip = sim.diagnostics().wheel_slip_m
    assert np.all(slip < SLIP_BOUND_M), f"sideways slip {slip * 1e3} mm"
