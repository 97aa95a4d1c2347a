"""The execute step's ROS-free parts: when a goal may start, what an execution counts, the
diagnostics window, the hold reason."""

from __future__ import annotations

import numpy as np
import pytest

from geotruss_control.controller_core import Fault, StatusSample
from geotruss_control.execution import (
    ABORT_AFTER_STOPPED_S,
    INPUT_NAMES,
    SLACK_USE_THRESHOLD,
    Execution,
    LoopWindow,
    Outcome,
    hold_reason,
    start_problem,
)
from geotruss_control.kinematic_robot import planner_knot_counts, synthetic_plan


@pytest.fixture(scope="module")
def plan():  # type: ignore[no-untyped-def]
    return synthetic_plan(seed=0, knots_per_phase=planner_knot_counts(), planner_surfaces=True)


def status(t: float, fault: Fault = Fault.NONE, **kw) -> StatusSample:  # type: ignore[no-untyped-def]
    base = dict(
        stamp=t,
        controller="pg",
        contact_phase=0,
        plan_phase=1,
        progress=0.5,
        qp_setup_ms=0.1,
        qp_solve_ms=0.2,
        qp_iterations=3,
        slack_norm=0.0,
        e_perp_ratio=0.0,
        tracking_error=0.0,
        saturated=np.zeros(25, dtype=bool),
        fault_code=int(fault),
        fault_text="" if fault == Fault.NONE else "why",
        note="",
    )
    base.update(kw)
    return StatusSample(**base)


def test_start_problem_names_each_reason(plan) -> None:  # type: ignore[no-untyped-def]
    ok = dict(active=True, executing=False, plan=plan, target_height=0.0, state_fresh=True)
    assert start_problem(**ok) == ""
    assert start_problem(**{**ok, "target_height": plan.target_height}) == ""
    assert "not active" in start_problem(**{**ok, "active": False})
    assert "another ExecuteStep goal" in start_problem(**{**ok, "executing": True})
    assert "no plan stored" in start_problem(**{**ok, "plan": None})
    assert "stored plan is for H" in start_problem(
        **{**ok, "target_height": plan.target_height + 0.01}
    )
    assert "finite and >= 0" in start_problem(**{**ok, "target_height": float("nan")})
    assert "no truss state" in start_problem(**{**ok, "state_fresh": False})


def test_execution_counts_and_aborts_after_stopped_time(plan) -> None:  # type: ignore[no-untyped-def]
    ex = Execution(plan, t_start=10.0, t_last=10.0)
    sat = np.zeros(25, dtype=bool)
    sat[3] = True
    ex.record(status(10.02, slack_norm=0.01, saturated=sat))
    ex.record(status(10.04, Fault.QP))
    ex.record(status(10.06, Fault.BAD_PLAN))  # informational: not a stop
    assert (ex.cycles, ex.stopped_cycles, ex.qp_failures, ex.saturated_cycles) == (3, 1, 1, 1)
    assert ex.max_slack_norm == pytest.approx(0.01) and ex.stopped_since is None
    ex.record(status(10.08, Fault.STALE_STATE))
    assert not ex.stopped_too_long(10.08 + ABORT_AFTER_STOPPED_S - 0.01)
    assert ex.stopped_too_long(10.08 + ABORT_AFTER_STOPPED_S)
    ex.end(Outcome.CANCELED, "cancelled")
    ex.end(Outcome.FINISHED, "later")  # the first outcome stays
    assert ex.outcome == Outcome.CANCELED and "cancelled" in ex.summary()
    assert ex.duration_s == pytest.approx(0.08)


def test_loop_window_and_hold_reason(plan) -> None:  # type: ignore[no-untyped-def]
    w = LoopWindow()
    sat = np.zeros(25, dtype=bool)
    sat[[0, 24]] = True
    w.add(status(0.0, slack_norm=2 * SLACK_USE_THRESHOLD, saturated=sat))
    w.add(status(0.02, Fault.QP))
    assert (w.cycles, w.qp_failures, w.slack_cycles, w.saturated_cycles) == (2, 1, 1, 1)
    assert w.saturated_names() == [INPUT_NAMES[0], "wheel_RR"]
    w.restart()
    assert w.cycles == 0 and w.total_cycles == 2 and w.total_qp_failures == 1
    assert hold_reason(status(0.0, Fault.STALE_STATE), False, plan) == "why"
    assert "no ExecuteStep goal" in hold_reason(status(0.0), False, plan)
    assert hold_reason(status(0.0, Fault.NO_PLAN), False, None) == "why"
    assert hold_reason(status(0.0), True, plan) == ""
    assert hold_reason(status(0.0, plan_phase=5), True, plan) == "plan finished"
    assert hold_reason(status(0.0, note="holding at knot 3"), True, plan) == "holding at knot 3"
