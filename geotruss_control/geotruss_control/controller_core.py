"""The ROS-free control loop: watchdog, plan handling, sequencer, QP and metrics per cycle.

:class:`ControllerCore` is what the ROS node wraps (and what tests and the benchmark drive
directly).  Per cycle (:meth:`ControllerCore.tick`), in order of precedence:

1. no state yet, or the last state older than watchdog_periods control periods (by its receive
   time on the node clock): every actuator zero, ``stop`` = true, FAULT_STALE_STATE;
2. last state malformed or non-finite: stop, FAULT_BAD_STATE;
3. no valid plan: stop, FAULT_NO_PLAN (FAULT_BAD_PLAN when plans arrived but all were rejected);
4. the state's pose, or the contact of a wheel the current segment acts on
   (:meth:`Sequencer.active_wheels`), flagged invalid (or not provided: SOURCE_NONE) for more
   than invalid_state_periods consecutive cycles, or at all before the plan's first segment has
   started (it starts at the state it is first given): stop (hold), FAULT_BAD_STATE, the
   sequencer not advanced, until they are valid again (a hardware state carries the
   estimator's flags);
5. the sequencer gives the reference; finished plans command zero rates (``stop`` = false);
6. the QP is built and solved; a solver failure stops the actuators with FAULT_QP;
7. otherwise the command is the QP solution.  A rejected plan while a good one is tracked is
   reported as FAULT_BAD_PLAN (informational: the previous plan is kept and tracked).

When the actuators were stopped, u_prev restarts from zero (the smoothing term then ramps the
command up from rest).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from geotruss_core.step_plan import (
    SOURCE_NONE,
    ActuatorCommandSample,
    StepPlan,
    TrussStateSample,
)
from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    N_INPUTS,
    N_MEMBERS,
    N_NODES,
    N_WHEELS,
    FloatArray,
    TrussParams,
)
from geotruss_core.truss.tasks import task_outputs

from .config import ControllerConfig
from .errors import ControlError, PlanError, StateError
from .measurement_filter import MeasurementFilter
from .metrics import (
    CycleMetrics,
    RunMetrics,
    perp_energy,
    perp_ratio,
    primitive_projector,
    saturation_flags,
)
from .qp import QPController, QPResult, make_controller
from .qp_problem import build_problem
from .sequencer import Reference, Sequencer, SequencerMode
from .task_error import POSITION_ROWS, ROTATION_ROWS


class Fault(IntEnum):
    """ControllerStatus.FAULT_* values."""

    NONE = 0
    STALE_STATE = 1
    NO_PLAN = 2
    BAD_PLAN = 3
    QP = 4
    BAD_STATE = 5


class Watchdog:
    """Stale-input detector: stale when nothing was fed for longer than ``timeout_s``.

    Times are seconds on one clock (the node clock in the ROS node).  A watchdog that was never
    fed is stale.
    """

    def __init__(self, timeout_s: float) -> None:
        if not (math.isfinite(timeout_s) and timeout_s > 0.0):
            raise ControlError(f"watchdog timeout must be finite and > 0, got {timeout_s!r}")
        self.timeout_s = float(timeout_s)
        self._last: float | None = None

    def feed(self, t: float) -> None:
        self._last = float(t)

    def age(self, now: float) -> float:
        """Seconds since the last feed (inf when never fed)."""
        return math.inf if self._last is None else float(now) - self._last

    def stale(self, now: float) -> bool:
        return self.age(now) > self.timeout_s

    def reset(self) -> None:
        self._last = None


def invalid_reason(state: TrussStateSample, wheels: tuple[int, ...]) -> str:
    """Why ``state`` cannot be acted on ("" if it can): its pose, or the contact of one of
    ``wheels``, is flagged invalid or not provided."""
    reasons = []
    if state.source_pose == SOURCE_NONE or not state.pose_valid:
        reasons.append("pose invalid")
    if state.source_contacts == SOURCE_NONE:
        reasons.append("contacts not provided")
    else:
        valid = np.asarray(state.wheel_valid, dtype=bool).reshape(-1)
        bad = [w for w in wheels if w < valid.size and not valid[w]]
        if bad:
            reasons.append(f"contact of wheel(s) {bad} invalid")
    return ", ".join(reasons)


def check_state(state: TrussStateSample) -> None:
    """Raise :class:`StateError` if a state sample is malformed or non-finite."""
    shapes = {
        "nodes": (N_NODES, 3),
        "lengths": (N_MEMBERS,),
        "rates": (N_MEMBERS,),
        "wheel_speeds": (N_WHEELS,),
        "wheel_surface": (N_WHEELS,),
        "wheel_contact": (N_WHEELS,),
    }
    for name, shape in shapes.items():
        a = np.asarray(getattr(state, name))
        if a.shape != shape:
            raise StateError(f"state.{name} must have shape {shape}, got {a.shape}")
    for name in ("nodes", "lengths"):
        if not np.all(np.isfinite(np.asarray(getattr(state, name), dtype=float))):
            raise StateError(f"state.{name} contains NaN or infinite values")


@dataclass(frozen=True)
class StatusSample:
    """ROS-free twin of geotruss_msgs/ControllerStatus (units there)."""

    stamp: float
    controller: str
    contact_phase: int
    plan_phase: int
    progress: float
    qp_setup_ms: float
    qp_solve_ms: float
    qp_iterations: int
    slack_norm: float
    e_perp_ratio: float
    tracking_error: float
    saturated: np.ndarray
    fault_code: int
    fault_text: str
    note: str = ""  # the sequencer's hold/wait/settle reason (Reference.note), never a fault


@dataclass(frozen=True)
class CycleOutput:
    """Everything one cycle produced."""

    command: ActuatorCommandSample
    status: StatusSample
    metrics: CycleMetrics | None = None
    reference: Reference | None = None
    result: QPResult | None = None


@dataclass
class _Plan:
    plan: StepPlan
    sequencer: Sequencer
    projector: FloatArray
    runs: dict[str, RunMetrics] = field(default_factory=dict)


class ControllerCore:
    """One controller (pg | ps | rf) tracking one plan at a time."""

    def __init__(self, config: ControllerConfig, params: TrussParams = DEFAULT_PARAMS) -> None:
        self.config = config
        self.params = params
        self.watchdog = Watchdog(config.watchdog_periods / config.rate_hz)
        self._controllers: dict[str, QPController] = {}
        self._plan: _Plan | None = None
        self._plan_error = ""
        self._state: TrussStateSample | None = None
        self._state_error = ""
        self._u_prev = np.zeros(N_INPUTS)
        self._filter = MeasurementFilter(config)
        self._invalid_cycles = 0
        self.run = RunMetrics()

    # -- inputs ---------------------------------------------------------------------------------

    @property
    def controller_name(self) -> str:
        return self.config.controller

    @property
    def plan(self) -> StepPlan | None:
        return None if self._plan is None else self._plan.plan

    @property
    def plan_error(self) -> str:
        """Reason the last plan was rejected ("" when the last plan was accepted)."""
        return self._plan_error

    def controller(self, name: str | None = None) -> QPController:
        """The QP object of a formulation (created on first use, then kept warm)."""
        key = name or self.config.controller
        if key not in self._controllers:
            b = None if self._plan is None else self._plan.plan.primitives
            self._controllers[key] = make_controller(key, self.config, b, self.params)
        return self._controllers[key]

    def set_config(self, config: ControllerConfig) -> None:
        """Apply new parameters (rate_hz is fixed at start)."""
        if config.rate_hz != self.config.rate_hz:
            raise ControlError("rate_hz cannot change at run time")
        self.config = config
        self.watchdog.timeout_s = config.watchdog_periods / config.rate_hz
        for c in self._controllers.values():
            c.set_config(config)
        self._filter.set_config(config)
        if self._plan is not None:
            self._plan.sequencer.set_config(config)
            self._plan.sequencer.gate_lengths = config.controller == "pg"

    def set_plan(self, plan: StepPlan) -> None:
        """Accept a plan (restarts the sequencer at the measured state) or raise PlanError.

        A rejected plan leaves the current one in place; the reason is kept in plan_error.
        """
        try:
            seq = Sequencer(
                plan, self.config, self.params, gate_lengths=self.config.controller == "pg"
            )
            proj = primitive_projector(plan.primitives)
        except PlanError as err:
            self._plan_error = str(err)
            raise
        except (ValueError, TypeError) as err:  # a malformed value object
            self._plan_error = f"plan rejected: {err}"
            raise PlanError(self._plan_error) from err
        self._plan = _Plan(plan, seq, proj)
        self._plan_error = ""
        for c in self._controllers.values():
            c.set_primitives(plan.primitives)
        self.run = RunMetrics()

    def reject_plan(self, reason: str) -> None:
        """Record a plan rejected before it became a StepPlan (e.g. by the message converter)."""
        self._plan_error = reason

    def clear_plan(self) -> None:
        """Stop tracking: no plan from now on (every cycle stops the actuators, FAULT_NO_PLAN),
        u_prev and the measurement filter restart from rest.  The node calls it when an
        execution ends (finished, cancelled, aborted) so that the robot holds."""
        self._plan = None
        self._u_prev = np.zeros(N_INPUTS)
        self._filter.reset()

    def feed_state(self, state: TrussStateSample, t_rx: float) -> None:
        """A new measured state received at ``t_rx`` (node clock) [s]."""
        try:
            check_state(state)
        except StateError as err:
            self._state_error = str(err)
            self._state = None
            self.watchdog.feed(t_rx)
            return
        self._state_error = ""
        self._state = state
        self.watchdog.feed(t_rx)

    def feed_bad_state(self, reason: str, t_rx: float) -> None:
        """A state message that could not be converted."""
        self._state_error = reason
        self._state = None
        self.watchdog.feed(t_rx)

    # -- the cycle ------------------------------------------------------------------------------

    def _status(
        self,
        now: float,
        fault: Fault,
        text: str,
        ref: Reference | None = None,
        m: CycleMetrics | None = None,
    ) -> StatusSample:
        return StatusSample(
            stamp=now,
            controller=self.config.controller,
            contact_phase=255 if ref is None else int(ref.contact_phase),
            plan_phase=0 if ref is None else int(ref.plan_phase),
            progress=0.0 if ref is None else float(ref.progress),
            qp_setup_ms=0.0 if m is None else m.qp_setup_ms,
            qp_solve_ms=0.0 if m is None else m.qp_solve_ms,
            qp_iterations=0 if m is None else m.iterations,
            slack_norm=0.0 if m is None else m.slack_norm,
            e_perp_ratio=0.0 if m is None else m.e_perp_ratio,
            tracking_error=0.0 if m is None else m.tracking_error,
            saturated=np.zeros(N_INPUTS, dtype=bool) if m is None else m.saturated,
            fault_code=int(fault),
            fault_text=text,
            note="" if ref is None else ref.note,
        )

    def _stop(
        self, now: float, fault: Fault, text: str, ref: Reference | None = None
    ) -> CycleOutput:
        self._u_prev = np.zeros(N_INPUTS)
        self._filter.reset()
        return CycleOutput(
            ActuatorCommandSample.zero(now), self._status(now, fault, text, ref), reference=ref
        )

    def tick(self, now: float) -> CycleOutput:
        """One control cycle at time ``now`` (node clock) [s]."""
        if self.watchdog.stale(now):
            age = self.watchdog.age(now)
            text = (
                "no truss state received"
                if math.isinf(age)
                else f"truss state is {age * 1e3:.0f} ms old "
                f"(> {self.watchdog.timeout_s * 1e3:.0f} ms): actuators stopped"
            )
            return self._stop(now, Fault.STALE_STATE, text)
        if self._state is None:
            return self._stop(now, Fault.BAD_STATE, f"bad truss state: {self._state_error}")
        if self._plan is None:
            if self._plan_error:
                return self._stop(now, Fault.BAD_PLAN, self._plan_error)
            return self._stop(now, Fault.NO_PLAN, "no plan received yet")
        pl = self._plan
        why = invalid_reason(self._state, pl.sequencer.active_wheels())
        self._invalid_cycles = self._invalid_cycles + 1 if why else 0
        if why and not pl.sequencer.started:
            # the first segment starts at the state it is first updated with: never an invalid one
            return self._stop(now, Fault.BAD_STATE, f"truss state {why}: the plan waits for it")
        if self._invalid_cycles > self.config.invalid_state_periods:
            return self._stop(
                now,
                Fault.BAD_STATE,
                f"truss state {why} for {self._invalid_cycles} cycles "
                f"(> {self.config.invalid_state_periods}): holding",
            )
        # filtered lengths and forces (MeasurementFilter), predicted with the last command
        state = self._filter.update(self._state, self._u_prev[:N_MEMBERS])
        # the measured task outputs, shared by the sequencer and the QP (check_state: finite)
        y_meas = task_outputs(state.nodes, self.params)
        try:
            ref = pl.sequencer.update(state, y_meas)
        except ControlError as err:
            return self._stop(now, Fault.BAD_STATE, f"sequencer: {err}")
        info_fault, info_text = (
            (Fault.BAD_PLAN, self._plan_error) if self._plan_error else (Fault.NONE, "")
        )
        if ref.mode == SequencerMode.FINISHED:
            self._u_prev = np.zeros(N_INPUTS)
            cmd = ActuatorCommandSample(now, np.zeros(N_MEMBERS), np.zeros(N_WHEELS), False)
            return CycleOutput(cmd, self._status(now, info_fault, info_text, ref), reference=ref)
        ctrl = self.controller()
        try:
            prob, _ = build_problem(
                state.nodes,
                state.lengths,
                ref,
                self._u_prev,
                self.config,
                self.params,
                state.forces,
                pl.plan.member_force_limit,
                y_meas,
            )
            res = ctrl.solve(prob)
        except ControlError as err:
            return self._stop(now, Fault.QP, str(err), ref)
        ep, e = perp_energy(res.member_rates, pl.projector)
        terr = prob.task_error
        rot = terr[ROTATION_ROWS]
        m = CycleMetrics(
            e_perp_ratio=perp_ratio(ep, e),
            e_perp=ep,
            energy=e,
            qp_setup_ms=res.setup_ms,
            qp_solve_ms=res.solve_ms,
            iterations=res.iterations,
            slack_norm=res.slack_norm,
            saturated=saturation_flags(res.u, self.config, prob.lo, prob.hi),
            tracking_error=prob.tracking_error,
            task_error=float(np.abs(terr[POSITION_ROWS]).max()),
            angle_error=math.sqrt(float(rot @ rot)),  # np.linalg.norm(rot), the same dot
        )
        self.run.add(m)
        self._u_prev = res.u.copy()
        cmd = ActuatorCommandSample(now, res.member_rates.copy(), res.wheel_speeds.copy(), False)
        # fault_text stays empty under FAULT_NONE (message contract); hold/wait reasons go in
        # status.note (from CycleOutput.reference.note)
        return CycleOutput(cmd, self._status(now, info_fault, info_text, ref, m), m, ref, res)
