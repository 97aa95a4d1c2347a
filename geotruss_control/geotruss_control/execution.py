"""The controller's execute step, ROS-free: when a stored plan may start, what one execution
did, and the diagnostics window of the loop.

A plan that arrives on ``step_plan`` is only *stored*; the robot moves only while an
``ExecuteStep`` goal executes (:class:`Execution`).  :func:`start_problem` says why a goal cannot
start; :class:`Execution` counts what the executing cycles did and holds the outcome;
:class:`LoopWindow` collects QP failures, slack use and saturation between two diagnostics
messages; :func:`hold_reason` says in words why the actuators hold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from geotruss_core.step_plan import StepPlan
from geotruss_core.truss.geometry import N_MEMBERS, N_WHEELS

from .controller_core import Fault, StatusSample

#: Goal and stored plan agree when their target heights differ by at most this [m].
TARGET_HEIGHT_TOLERANCE = 1e-3
#: An execution whose every cycle stopped the actuators for this long [s of loop time] is
#: aborted (state lost, QP failing): the robot then holds until a new goal.
ABORT_AFTER_STOPPED_S = 1.0
#: ||xi||_2 above this counts as slack use [m/s] (the solver's residual level is ~1e-9).
SLACK_USE_THRESHOLD = 1e-6
#: Plan phase index of a finished plan (ControllerStatus.plan_phase).
PLAN_FINISHED = 5
#: Names of the 25 inputs (21 member rates, then the wheels FL FR RL RR).
INPUT_NAMES: tuple[str, ...] = tuple(f"member_{i + 1}" for i in range(N_MEMBERS)) + tuple(
    f"wheel_{w}" for w in ("FL", "FR", "RL", "RR")[:N_WHEELS]
)
#: Faults that stop the actuators (FAULT_BAD_PLAN while tracking is informational).
STOPPING_FAULTS = frozenset({Fault.STALE_STATE, Fault.NO_PLAN, Fault.QP, Fault.BAD_STATE})


class Outcome(IntEnum):
    """ExecuteStep.Result.OUTCOME_* values."""

    FINISHED = 0
    CANCELED = 1
    ABORTED = 2


def start_problem(
    *,
    active: bool,
    executing: bool,
    plan: StepPlan | None,
    target_height: float,
    state_fresh: bool,
) -> str:
    """Why an ExecuteStep goal for ``target_height`` [m] (0 = any) cannot start ("" = it can).

    ``state_fresh``: a truss state arrived within ABORT_AFTER_STOPPED_S (a state a few periods
    old only stops the actuators until the next one, the core's watchdog, as during a run)."""
    if not active:
        return "controller is not active (lifecycle): activate it first"
    if executing:
        return "another ExecuteStep goal is executing: cancel it first"
    if plan is None:
        return "no plan stored: request one through plan_step first"
    if not math.isfinite(target_height) or target_height < 0.0:
        return f"target_height must be finite and >= 0 (0 = the stored plan), got {target_height!r}"
    if target_height > 0.0 and abs(target_height - plan.target_height) > TARGET_HEIGHT_TOLERANCE:
        return (
            f"the stored plan is for H = {plan.target_height:.3f} m, the goal asks for "
            f"{target_height:.3f} m (tolerance {TARGET_HEIGHT_TOLERANCE * 1e3:.0f} mm)"
        )
    if not state_fresh:
        return (
            f"no truss state in the last {ABORT_AFTER_STOPPED_S:g} s: the robot's state must "
            "arrive before it moves"
        )
    return ""


@dataclass
class Execution:
    """One ExecuteStep goal from its start to its outcome (times on the loop clock [s])."""

    plan: StepPlan
    t_start: float
    t_last: float = 0.0
    cycles: int = 0
    stopped_cycles: int = 0
    qp_failures: int = 0
    saturated_cycles: int = 0
    max_slack_norm: float = 0.0
    plan_phase: int = 0
    progress: float = 0.0
    contact_phase: int = 255
    fault_code: int = 0
    note: str = ""
    stopped_since: float | None = None
    outcome: Outcome | None = None
    message: str = ""

    @property
    def done(self) -> bool:
        return self.outcome is not None

    @property
    def duration_s(self) -> float:
        return max(self.t_last - self.t_start, 0.0)

    def record(self, status: StatusSample) -> None:
        """Count one executing cycle (its status)."""
        self.t_last = status.stamp
        self.cycles += 1
        code = Fault(status.fault_code)
        stopped = code in STOPPING_FAULTS
        self.stopped_cycles += int(stopped)
        self.qp_failures += int(code == Fault.QP)
        self.saturated_cycles += int(bool(np.any(status.saturated)))
        self.max_slack_norm = max(self.max_slack_norm, float(status.slack_norm))
        self.plan_phase, self.progress = int(status.plan_phase), float(status.progress)
        self.contact_phase, self.fault_code = int(status.contact_phase), int(code)
        self.note = status.fault_text if code != Fault.NONE else status.note
        if not stopped:
            self.stopped_since = None
        elif self.stopped_since is None:
            self.stopped_since = status.stamp

    def stopped_too_long(self, now: float) -> bool:
        """Every cycle for ABORT_AFTER_STOPPED_S stopped the actuators."""
        return self.stopped_since is not None and now - self.stopped_since >= ABORT_AFTER_STOPPED_S

    def end(self, outcome: Outcome, message: str) -> None:
        """Set the outcome once (later calls keep the first)."""
        if self.outcome is None:
            self.outcome, self.message = outcome, message

    def summary(self) -> str:
        """The verdict in words: outcome, message and what was executed."""
        name = "not ended" if self.outcome is None else self.outcome.name.lower()
        return (
            f"{name}: {self.message} (H = {self.plan.target_height:.3f} m, plan phase "
            f"{self.plan_phase}, progress {self.progress:.2f}, {self.cycles} cycles, "
            f"{self.stopped_cycles} stopped, {self.qp_failures} QP failures)"
        )


@dataclass
class LoopWindow:
    """What the control cycles did since the last diagnostics message, and in total."""

    cycles: int = 0
    qp_failures: int = 0
    slack_cycles: int = 0
    max_slack_norm: float = 0.0
    saturated_cycles: int = 0
    saturated_inputs: set[int] = field(default_factory=set)
    max_solve_ms: float = 0.0
    total_cycles: int = 0
    total_qp_failures: int = 0
    total_slack_cycles: int = 0
    total_saturated_cycles: int = 0

    def add(self, status: StatusSample) -> None:
        sat = np.flatnonzero(np.asarray(status.saturated, dtype=bool))
        qp_fail = int(status.fault_code == Fault.QP)
        slack = int(float(status.slack_norm) > SLACK_USE_THRESHOLD)
        self.cycles += 1
        self.qp_failures += qp_fail
        self.slack_cycles += slack
        self.max_slack_norm = max(self.max_slack_norm, float(status.slack_norm))
        self.saturated_cycles += int(sat.size > 0)
        self.saturated_inputs.update(int(i) for i in sat)
        self.max_solve_ms = max(self.max_solve_ms, float(status.qp_solve_ms))
        self.total_cycles += 1
        self.total_qp_failures += qp_fail
        self.total_slack_cycles += slack
        self.total_saturated_cycles += int(sat.size > 0)

    def restart(self) -> None:
        """A new window (the totals stay)."""
        self.cycles = self.qp_failures = self.slack_cycles = self.saturated_cycles = 0
        self.max_slack_norm = self.max_solve_ms = 0.0
        self.saturated_inputs = set()

    def saturated_names(self) -> list[str]:
        return [INPUT_NAMES[i] for i in sorted(self.saturated_inputs) if i < len(INPUT_NAMES)]


def hold_reason(status: StatusSample, executing: bool, stored: StepPlan | None) -> str:
    """Why the actuators hold this cycle ("" while an execution moves them)."""
    code = Fault(status.fault_code)
    if code == Fault.STALE_STATE or code == Fault.BAD_STATE or code == Fault.QP:
        return status.fault_text
    if executing:
        if status.plan_phase >= PLAN_FINISHED:
            return "plan finished"
        return status.note if status.note.startswith("holding") else ""
    if stored is None:
        return status.fault_text or "no plan stored"
    return f"plan stored (H = {stored.target_height:.3f} m), no ExecuteStep goal"
