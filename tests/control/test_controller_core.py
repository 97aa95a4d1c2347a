"""Closed loop on a kinematic robot, watchdog, metrics and configuration."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from geotruss_control.config import ControllerConfig, default_config_path, load_config
from geotruss_control.controller_core import ControllerCore, Fault, Watchdog
from geotruss_control.errors import ConfigError
from geotruss_control.kinematic_robot import KinematicTruss
from geotruss_control.metrics import (
    CycleMetrics,
    RunMetrics,
    e_perp_ratio,
    primitive_projector,
    saturation_flags,
)
from geotruss_control.qp import make_controller
from geotruss_control.qp_problem import build_problem
from geotruss_control.sequencer import Sequencer, SequencerMode
from geotruss_core.step_plan import StepPlan


@pytest.mark.parametrize("name", ["pg", "ps", "rf"])
def test_tracking_error_shrinks_on_feasible_reference(plan: StepPlan, name: str) -> None:
    """Fixed reference = a knot that is reachable (compatible, in span(B) for PS): the length
    error (PG, PS) or the task error (RF, no length reference) shrinks over 300 cycles."""
    cfg = ControllerConfig(controller=name)
    seq = Sequencer(plan, cfg)
    # P1's endpoint: nominal + b1 is in span(B); reached from the nominal by compatible motion
    target = 1
    robot = KinematicTruss(plan.nominal.nodes, plan.nominal.lengths)
    ref = seq.reference_at(target, 1.0, robot.state())
    ref = dataclasses.replace(ref, ydot_ff=np.zeros(12))
    ctrl = make_controller(name, cfg, plan.primitives)
    u = np.zeros(25)
    errs, task = [], []
    for _ in range(300):
        prob, _ = build_problem(robot.nodes, robot.lengths, ref, u, cfg)
        errs.append(prob.tracking_error)
        task.append(float(np.max(np.abs(prob.task_error[[0, 2, 6, 7, 8, 9]]))))
        u = ctrl.solve(prob).u
        robot.step(u, cfg.dt)
    errs_a, task_a = np.array(errs), np.array(task)
    if name == "rf":
        assert task_a[-1] < 0.2 * task_a[0]
    else:
        assert errs_a[-1] < 0.05 * errs_a[0] and errs_a[-1] < 2e-4
        assert np.all(np.diff(errs_a) <= 1e-6)  # monotone (up to solver accuracy)


def test_watchdog_class() -> None:
    wd = Watchdog(3 * 0.02)
    assert wd.stale(0.0) and math.isinf(wd.age(0.0))
    wd.feed(1.0)
    assert not wd.stale(1.0 + 0.059)
    assert wd.stale(1.0 + 0.061)
    wd.feed(2.0)
    assert not wd.stale(2.0)


def test_watchdog_stops_within_three_periods(plan: StepPlan) -> None:
    cfg = ControllerConfig()
    core = ControllerCore(cfg)
    core.set_plan(plan)
    robot = KinematicTruss(plan.nominal.nodes, plan.nominal.lengths)
    dt = cfg.dt
    t = 0.0
    for _ in range(30):
        core.feed_state(robot.state(), t)
        out = core.tick(t)
        robot.step(np.r_[out.command.member_rates, out.command.wheel_speeds], dt)
        t += dt
    assert not out.command.stop and np.any(out.command.member_rates != 0.0)
    t_last = t - dt  # last state received
    stopped_at = None
    for k in range(1, 8):  # no more state
        out = core.tick(t_last + k * dt)
        if out.command.stop:
            stopped_at = k
            break
        assert out.status.fault_code == Fault.NONE
    assert stopped_at is not None and stopped_at * dt <= 3 * dt + dt + 1e-9
    assert out.status.fault_code == Fault.STALE_STATE and "old" in out.status.fault_text
    assert not np.any(out.command.member_rates) and not np.any(out.command.wheel_speeds)
    # resumes on fresh state
    t = t_last + 10 * dt
    core.feed_state(robot.state(), t)
    out = core.tick(t)
    assert out.status.fault_code == Fault.NONE and not out.command.stop


def test_no_state_and_bad_state(plan: StepPlan) -> None:
    core = ControllerCore(ControllerConfig())
    core.set_plan(plan)
    out = core.tick(0.0)
    assert out.command.stop and out.status.fault_code == Fault.STALE_STATE
    robot = KinematicTruss(plan.nominal.nodes, plan.nominal.lengths)
    bad = dataclasses.replace(robot.state(), lengths=np.full(21, np.nan))
    core.feed_state(bad, 0.0)
    out = core.tick(0.0)
    assert out.command.stop and out.status.fault_code == Fault.BAD_STATE
    assert "NaN" in out.status.fault_text


def test_slack_reported_in_status(plan: StepPlan) -> None:
    """A plan whose endpoint requires FR on TOP, with an unreachable approach speed."""
    phases = list(plan.phases)
    phases[0] = dataclasses.replace(phases[0], knot_surfaces=((1, 0, 1, 1), (1, 3, 1, 1)))
    held = dataclasses.replace(plan, phases=tuple(phases))
    cfg = ControllerConfig(approach_speed=0.5)
    core = ControllerCore(cfg)
    core.set_plan(held)
    robot = KinematicTruss(plan.nominal.nodes, plan.nominal.lengths)
    t = 0.0
    for _ in range(1500):
        core.feed_state(robot.state(), t)
        out = core.tick(t)
        robot.step(np.r_[out.command.member_rates, out.command.wheel_speeds], cfg.dt)
        t += cfg.dt
        if out.reference.mode == SequencerMode.HOLDING:
            break
    assert out.status.fault_code == Fault.NONE
    assert out.status.slack_norm > 1e-3 and out.metrics.slack_norm == out.status.slack_norm
    assert np.all(np.abs(out.command.member_rates) <= cfg.member_rate_limit + 1e-12)


def test_e_perp_and_run_metrics() -> None:
    rng = np.random.default_rng(0)
    b = rng.normal(size=(21, 4))
    proj = primitive_projector(b)
    assert np.allclose(proj @ proj, proj) and np.allclose(proj, proj.T)
    v_in = b @ rng.normal(size=4)
    v_perp = rng.normal(size=21)
    v_perp -= proj @ v_perp
    assert e_perp_ratio(v_in, proj) < 1e-20
    assert abs(e_perp_ratio(v_perp, proj) - 1.0) < 1e-12
    assert e_perp_ratio(np.zeros(21), proj) == 0.0
    cfg = ControllerConfig()
    u = np.zeros(25)
    u[0] = cfg.member_rate_limit
    u[22] = -cfg.wheel_speed_limit
    flags = saturation_flags(u, cfg)
    assert flags[0] and flags[22] and flags.sum() == 2
    run = RunMetrics()
    for v in (v_in, v_perp):
        ep, e = float((v - proj @ v) @ (v - proj @ v)), float(v @ v)
        run.add(CycleMetrics(ep / e, ep, e, 1.0, 0.1, 3, 0.0, flags, 0.0, 0.0, 0.0))
    assert abs(run.e_perp_ratio - (v_perp @ v_perp) / (v_in @ v_in + v_perp @ v_perp)) < 1e-12
    assert run.summary()["saturated_cycles"] == 2.0


def test_config_file_and_validation(tmp_path: Path) -> None:
    assert load_config(default_config_path()) == ControllerConfig(sched_priority=20)
    with pytest.raises(ConfigError, match="expected float, got int"):
        ControllerConfig(primitive_weight=1)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="outside the valid range"):
        ControllerConfig(member_rate_limit=0.01)
    with pytest.raises(ConfigError, match="not valid"):
        ControllerConfig(controller="mpc")
    with pytest.raises(ConfigError, match="12 elements"):
        ControllerConfig(task_weights=(1.0,) * 11)
    with pytest.raises(ConfigError, match="unknown parameter"):
        ControllerConfig.from_values({"primitve_weight": 1.0})
    bad = tmp_path / "c.yaml"
    bad.write_text("controller:\n  ros__parameters:\n    slack_weight: -1.0\n")
    with pytest.raises(ConfigError, match="slack_weight"):
        load_config(bad)
