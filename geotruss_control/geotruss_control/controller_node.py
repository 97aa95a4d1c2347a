"""Controller node: truss_state + step_plan in, actuator_command + controller_status out.

A thin rclpy lifecycle node around :class:`geotruss_control.controller_core.ControllerCore`.

Execute, don't auto-run.  A plan on ``step_plan`` (StepPlan, transient-local, reliable, depth 1,
as the planner publishes it) is checked and *stored*; it never moves the robot by itself, so a
restarted controller that receives the latched plan again only holds.  The robot moves only
while an ``execute_step`` goal (geotruss_msgs/action/ExecuteStep) executes the stored plan:

- the goal starts the plan at the measured state (:func:`geotruss_control.execution.start_problem`
  says why it cannot: inactive, another goal, no plan, height mismatch, no fresh state; the goal
  is then aborted with that message);
- feedback (contact phase, plan phase, progress, fault, note) every ``FEEDBACK_EVERY`` cycles and
  on every change of phase;
- the result is the verdict: FINISHED when the sequencer finished the plan, CANCELED, or ABORTED
  (deactivate, shutdown, or ``ABORT_AFTER_STOPPED_S`` of stopped cycles), with the counts of
  stopped cycles, QP failures, slack and saturation;
- cancelling stops every member and wheel at once (a stop command from the cancel callback,
  then stop in every cycle), and the robot holds.  The executor serves the action (and
  services, parameters, plans) every ``EXECUTOR_PERIOD_S`` of wall time, so a cancel reaches
  the actuators within one 20 ms control period.

Without an executing goal every cycle sends ``stop`` = true (hold every member, stop every
wheel).  The status reports why: FAULT_NONE with the note "holding: plan stored ..." when a plan
waits for its goal, FAULT_NO_PLAN / FAULT_BAD_PLAN / FAULT_STALE_STATE / FAULT_BAD_STATE
otherwise.  While a goal executes, the core's rules apply (watchdog, QP failure: stop that cycle).

Lifecycle (``autostart``, default true, configures and activates, as the bridge and sim do):
configure creates the topics and the action server, activate starts the control timer,
deactivate aborts a running goal, sends an explicit stop and stops the timer, cleanup drops the
topics and the stored plan.  On SIGINT/SIGTERM :func:`main` takes the node through its shutdown
transition *before* the ROS context goes down (rclpy's own signal handlers are not installed),
so the final explicit stop is published and acknowledged while it can still reach the bridge.

Clocks.  Under ``use_sim_time`` the control timer and the watchdog run on ROS time (/clock).
Otherwise (the robot) they run on the steady clock, so a system-clock step (NTP) forward or
back never stalls or bursts the loop; message stamps are ROS time in both cases.

Topics (relative names)::

    sub  truss_state        geotruss_msgs/TrussState      (raw CDR, feeds the watchdog)
    sub  step_plan          geotruss_msgs/StepPlan        (latched: stored, not executed)
    pub  actuator_command   geotruss_msgs/ActuatorCommand (every cycle)
    pub  controller_status  geotruss_msgs/ControllerStatus (every cycle)
    pub  diagnostics        diagnostic_msgs/DiagnosticArray (diagnostics_rate_hz, and at once
                            when the hold reason or the fault changes): QP failures, slack use,
                            saturated inputs, hold reason, execution state
    act  execute_step       geotruss_msgs/action/ExecuteStep

Parameters: ``config/controller.yaml`` (:data:`geotruss_control.config.SCHEMA`), checked at
start-up and on every set; ``controller`` (pg | ps | rf) switches the formulation at run time.

The node is spun by :func:`geotruss_rclpy.spin_wait.spin`: state, /clock and the control timer
from a direct wait (:meth:`ControllerNode.busy_entities`), the rest through the executor.

BLAS runs single-threaded (``OMP_NUM_THREADS`` = ``OPENBLAS_NUM_THREADS`` = 1, the process
defaults of the venv's start-up hook, :func:`geotruss_core.ros_environment.pth_line`; they must
be set before numpy loads): the cycle's matrices are at most 41 x 41, and an OpenBLAS worker
thread only spins, measured at 2 ms of CPU per cycle on the 2-core machine, taken from the
simulation it runs in lockstep with.
"""

from __future__ import annotations

import dataclasses
import gc
import os
import signal
import sys
import time
from collections import deque
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from geotruss_core import ros_environment as rosenv
from geotruss_core.param_schema import ParamError
from geotruss_core.step_plan import StepPlan
from geotruss_msgs.action import ExecuteStep
from geotruss_msgs.msg import ActuatorCommand, ControllerStatus, TrussState
from geotruss_msgs.msg import StepPlan as StepPlanMsg
from geotruss_rclpy import spin_wait
from geotruss_rclpy.msg_conversions import (
    ConversionError,
    command_to_msg,
    plan_from_msg,
    seconds_to_stamp,
    state_from_cdr,
    state_from_msg,
)
from geotruss_rclpy.node_parameters import declare_parameters, set_parameters_callback
from geotruss_rclpy.steady_wake import SteadyWake
from geotruss_rclpy.stream_qos import recorded_stream_qos

from .config import SCHEMA, ControllerConfig
from .controller_core import ControllerCore, CycleOutput, Fault, StatusSample
from .errors import ConfigError, ControlError, PlanError
from .execution import (
    ABORT_AFTER_STOPPED_S,
    Execution,
    LoopWindow,
    Outcome,
    hold_reason,
    start_problem,
)
from .sequencer import SequencerMode

LATCHED = QoSProfile(
    depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
)
STREAM = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
#: The 50 Hz streams (state in, command and status out) have no QoS-event handlers: rclpy's
#: default ones (incompatible QoS / type warnings) are two waitables per publisher and
#: subscription that the executor adds to and checks after every wait, three waits per cycle.
#: The latched /step_plan subscription, where a QoS mismatch is the likely mistake, keeps them.
NO_EVENTS_PUB = PublisherEventCallbacks(use_default_callbacks=False)
NO_EVENTS_SUB = SubscriptionEventCallbacks(use_default_callbacks=False)
#: Wall time between executor passes (action goals and cancels, services, parameters, plans) [s]:
#: under one control period, so that a cancel stops the actuators within one period.
EXECUTOR_PERIOD_S = 0.01
#: Feedback every this many executing cycles (5 = 10 Hz at 50 Hz), and on every phase change.
FEEDBACK_EVERY = 5
#: How long the final stop may wait for the subscribers' acknowledgement on shutdown [s].
STOP_ACK_TIMEOUT_S = 0.2

_SUCCESS = TransitionCallbackReturn.SUCCESS
_FAILURE = TransitionCallbackReturn.FAILURE


def status_to_msg(s: StatusSample) -> ControllerStatus:
    """StatusSample -> geotruss_msgs/ControllerStatus."""
    msg = ControllerStatus()
    msg.header.stamp = seconds_to_stamp(max(s.stamp, 0.0))
    msg.controller = s.controller
    msg.contact_phase = int(s.contact_phase) & 0xFF
    msg.plan_phase = int(s.plan_phase)
    msg.progress = float(s.progress)
    msg.qp_setup_ms = float(s.qp_setup_ms)
    msg.qp_solve_ms = float(s.qp_solve_ms)
    msg.qp_iterations = int(s.qp_iterations)
    msg.slack_norm = float(s.slack_norm)
    msg.e_perp_ratio = float(s.e_perp_ratio)
    msg.tracking_error = float(s.tracking_error)
    msg.saturated = [bool(b) for b in s.saturated]
    msg.fault_code = int(s.fault_code)
    msg.fault_text = s.fault_text
    msg.note = s.note
    return msg


def stop_command(stamp: Any) -> ActuatorCommand:
    """The explicit stop: every member rate and wheel speed zero, ``stop`` = true."""
    msg = ActuatorCommand()
    msg.header.stamp = stamp
    msg.member_rates = np.zeros(21)
    msg.wheel_speeds = np.zeros(4)
    msg.stop = True
    return msg


class ControllerNode(LifecycleNode):
    """The 50 Hz controller lifecycle node (see the module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("controller", **kwargs)
        values = declare_parameters(
            self, SCHEMA
        )  # raises ParamError with file, key and valid range
        try:
            self.config = ControllerConfig.from_values(values)
        except ConfigError as err:
            raise ParamError(str(err)) from err
        self._diag_every = max(1, round(self.config.rate_hz / values["diagnostics_rate_hz"]))
        self.core = ControllerCore(self.config)
        self.add_on_set_parameters_callback(set_parameters_callback(SCHEMA, self._apply))
        self._cmd_pub: Any = None
        self._status_pub: Any = None
        self._diag_pub: Any = None
        self._state_sub: Any = None
        self._plan_sub: Any = None
        self._action: Any = None
        self._timer: Any = None
        self._wake: SteadyWake | None = None
        #: the loop's clock: ROS time under use_sim_time, else the steady clock (set at configure)
        self.loop_clock: Clock = self.get_clock()
        self._active = False
        self.stored_plan: StepPlan | None = None
        self._plan_rejection = ""  # why the last plan that arrived was rejected ("" = none)
        self.execution: Execution | None = None
        self.last_execution: Execution | None = None  # the one that ended last
        self._goal: Any = None  # the ServerGoalHandle of self.execution
        self._done: Future | None = None  # completed when self.execution ends
        self.window = LoopWindow()
        self._diag_key: tuple[int, str] = (-1, "")
        self._set_priority(self.config.sched_priority)
        self._last_fault = -1
        self._last_note = ""
        #: steady-clock time of every timer callback (period statistics), last 10 min at 50 Hz
        self.tick_times: deque[float] = deque(maxlen=30000)
        self.cycle_ms: deque[float] = deque(maxlen=30000)
        self.start_error: str | None = None
        self.get_logger().info(
            f"controller '{self.config.controller}' at {self.config.rate_hz:g} Hz "
            f"({rosenv.describe()})"
        )
        if values["autostart"]:
            if self.trigger_configure() != _SUCCESS:
                self.start_error = self.start_error or "configure failed"
            elif self.trigger_activate() != _SUCCESS:
                self.start_error = self.start_error or "activate failed"

    def _set_priority(self, prio: int) -> None:
        """SCHED_FIFO for the thread that spins the executor (the timer runs on it)."""
        if prio <= 0:
            return
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
        except (PermissionError, OSError) as err:
            self.get_logger().warning(
                f"sched_priority {prio}: cannot use SCHED_FIFO ({err}); "
                "running with normal scheduling"
            )
            return
        self.get_logger().info(f"control thread runs SCHED_FIFO priority {prio}")

    # -- parameters ---------------------------------------------------------------------------

    def _apply(self, changes: dict[str, Any]) -> None:
        try:
            cfg = self.config.replace(**changes)
            self.core.set_config(cfg)
        except (ConfigError, ControlError) as err:
            raise ParamError(str(err)) from err
        if cfg.controller != self.config.controller:
            self.get_logger().info(f"controller switched to '{cfg.controller}'")
        self.config = cfg

    # -- lifecycle ------------------------------------------------------------------------------

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        sim_time = bool(self.get_parameter("use_sim_time").value)
        self.loop_clock = self.get_clock() if sim_time else Clock(clock_type=ClockType.STEADY_TIME)
        self.core = ControllerCore(self.config)  # a fresh watchdog on this loop clock
        self._cmd_pub = self.create_publisher(
            ActuatorCommand,
            "actuator_command",
            recorded_stream_qos(),
            event_callbacks=NO_EVENTS_PUB,
        )
        self._status_pub = self.create_publisher(
            ControllerStatus,
            "controller_status",
            recorded_stream_qos(),
            event_callbacks=NO_EVENTS_PUB,
        )
        self._diag_pub = self.create_publisher(DiagnosticArray, "diagnostics", QoSProfile(depth=10))
        # raw: the CDR bytes are read straight into a TrussStateSample (conversions.state_from_cdr)
        self._state_sub = self.create_subscription(
            TrussState,
            "truss_state",
            self._on_state,
            STREAM,
            event_callbacks=NO_EVENTS_SUB,
            raw=True,
        )
        self._plan_sub = self.create_subscription(StepPlanMsg, "step_plan", self._on_plan, LATCHED)
        self._action = ActionServer(
            self,
            ExecuteStep,
            "execute_step",
            execute_callback=self._execute,
            goal_callback=lambda _goal: GoalResponse.ACCEPT,
            cancel_callback=self._on_cancel,
        )
        clock = "ROS time (/clock)" if sim_time else "the steady clock"
        self.get_logger().info(f"configured: control loop on {clock}; plans are stored, not run")
        return _SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._start_loop()
        self._active = True
        self.get_logger().info(
            f"active: holding at {self.config.rate_hz:g} Hz until an execute_step goal"
        )
        return _SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._halt(Outcome.ABORTED, "controller deactivated: actuators stopped")
        self._active = False
        self._send_stop(wait_ack=True)
        self._stop_loop()
        self.get_logger().info("inactive: explicit stop sent, no commands until activated")
        return _SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._teardown()
        self.stored_plan, self._plan_rejection, self.last_execution = None, "", None
        self.get_logger().info("cleaned up: topics and the stored plan dropped")
        return _SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._halt(Outcome.ABORTED, "controller shutting down: actuators stopped")
        self._active = False
        if self._send_stop(wait_ack=True):
            self.get_logger().info("shutdown: explicit stop sent")
        self._teardown()
        return _SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._halt(Outcome.ABORTED, "controller error: actuators stopped")
        self._send_stop(wait_ack=False)
        self._teardown()
        return _SUCCESS

    def _start_loop(self) -> None:
        """The control timer on the loop clock; on the steady clock also a SteadyWake, so that
        a system-clock step back cannot hold the wait between two cycles."""
        self._timer = self.create_timer(self.config.dt, self._on_timer, clock=self.loop_clock)
        if self.loop_clock.clock_type == ClockType.STEADY_TIME:
            self._wake = SteadyWake(self, self.config.dt)

    def _stop_loop(self) -> None:
        """Timer and SteadyWake destroyed (idempotent)."""
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None
        if self._wake is not None:
            self._wake.destroy()
            self._wake = None

    def _teardown(self) -> None:
        """Timer, action server, subscriptions and publishers destroyed (idempotent)."""
        self._active = False
        self._stop_loop()
        if self._action is not None:
            self._action.destroy()
            self._action = None
        for sub in (self._state_sub, self._plan_sub):
            if sub is not None:
                self.destroy_subscription(sub)
        self._state_sub = self._plan_sub = None
        for pub in (self._cmd_pub, self._status_pub, self._diag_pub):
            if pub is not None:
                self.destroy_publisher(pub)
        self._cmd_pub = self._status_pub = self._diag_pub = None

    def _send_stop(self, wait_ack: bool) -> bool:
        """Publish the explicit stop (and wait for the reliable subscribers' acknowledgement)."""
        if self._cmd_pub is None or not self.context.ok():
            return False
        try:
            self._cmd_pub.publish(stop_command(self.get_clock().now().to_msg()))
            if wait_ack:
                self._cmd_pub.wait_for_all_acked(Duration(seconds=STOP_ACK_TIMEOUT_S))
        except Exception as err:  # noqa: BLE001 - best effort on the way down
            self.get_logger().error(f"explicit stop could not be sent: {err!r}")
            return False
        return True

    # -- inputs -------------------------------------------------------------------------------

    def _now(self) -> float:
        """Loop time [s]: the steady clock, or ROS time under use_sim_time."""
        return self.loop_clock.now().nanoseconds * 1e-9

    def _on_state(self, msg: TrussState | bytes) -> None:
        now = self._now()
        try:
            state = state_from_cdr(msg) if isinstance(msg, bytes) else state_from_msg(msg)
        except ConversionError as err:
            self.core.feed_bad_state(str(err), now)
            return
        self.core.feed_state(state, now)

    def _on_plan(self, msg: StepPlanMsg) -> None:
        """Check and store a plan (never start it)."""
        try:
            plan = plan_from_msg(msg)
            ControllerCore(self.config, self.core.params).set_plan(plan)  # the core's checks
        except (ConversionError, PlanError) as err:
            reason = f"plan rejected: {err}"
            self._plan_rejection = reason
            if self.execution is not None:
                self.core.reject_plan(reason)  # informational FAULT_BAD_PLAN while tracking
            kept = "keeping the stored plan" if self.stored_plan is not None else "no plan"
            self.get_logger().error(f"plan rejected ({kept}): {err}")
            return
        self.stored_plan, self._plan_rejection = plan, ""
        running = " (the executing goal keeps its plan)" if self.execution is not None else ""
        self.get_logger().info(
            f"plan stored: {plan.source_height:.3f} -> {plan.target_height:.3f} m, "
            f"{sum(len(p.knots) for p in plan.phases)} knots; waiting for an execute_step "
            f"goal{running}"
        )

    # -- the execute step ---------------------------------------------------------------------

    async def _execute(self, goal_handle: Any) -> ExecuteStep.Result:
        """The goal's coroutine: start the stored plan, wait for the outcome, report it."""
        problem = start_problem(
            active=self._active,
            executing=self.execution is not None,
            plan=self.stored_plan,
            target_height=float(goal_handle.request.target_height),
            state_fresh=self.core.watchdog.age(self._now()) < ABORT_AFTER_STOPPED_S,
        )
        if problem:
            self.get_logger().warning(f"execute_step refused: {problem}")
            goal_handle.abort()
            return ExecuteStep.Result(success=False, outcome=int(Outcome.ABORTED), message=problem)
        plan = self.stored_plan
        assert plan is not None
        try:
            self.core.set_plan(plan)  # the sequencer starts at the measured state
        except PlanError as err:
            goal_handle.abort()
            return ExecuteStep.Result(
                success=False, outcome=int(Outcome.ABORTED), message=f"plan rejected: {err}"
            )
        now = self._now()
        ex = Execution(plan, t_start=now, t_last=now)
        done = Future()
        self.execution, self._goal, self._done = ex, goal_handle, done
        self.get_logger().info(f"executing the plan for H = {plan.target_height:.3f} m")
        await done
        result = self._result(ex)
        if ex.outcome == Outcome.FINISHED:
            goal_handle.succeed()
        elif ex.outcome == Outcome.CANCELED and goal_handle.is_cancel_requested:
            goal_handle.canceled()
        else:
            goal_handle.abort()
        self.get_logger().info(f"execute_step {ex.summary()}")
        return result

    def _on_cancel(self, goal_handle: Any) -> CancelResponse:
        """Stop at once: zero command now, hold from the next cycle on."""
        if goal_handle is self._goal:
            self._halt(Outcome.CANCELED, "cancelled by the client: actuators stopped")
        return CancelResponse.ACCEPT

    def _halt(self, outcome: Outcome, message: str) -> None:
        """End the running execution (if any): the core drops its plan, a stop goes out now."""
        ex, done = self.execution, self._done
        if ex is None:
            return
        ex.end(outcome, message)
        self.core.clear_plan()
        self.execution, self._goal, self._done = None, None, None
        self.last_execution = ex
        if outcome != Outcome.FINISHED:
            self._send_stop(wait_ack=False)
        if done is not None and not done.done():
            done.set_result(outcome)

    @staticmethod
    def _result(ex: Execution) -> ExecuteStep.Result:
        return ExecuteStep.Result(
            success=ex.outcome == Outcome.FINISHED,
            outcome=int(ex.outcome if ex.outcome is not None else Outcome.ABORTED),
            message=ex.summary(),
            target_height=float(ex.plan.target_height),
            plan_phase=int(ex.plan_phase) & 0xFF,
            progress=float(ex.progress),
            duration_s=float(ex.duration_s),
            cycles=int(ex.cycles),
            stopped_cycles=int(ex.stopped_cycles),
            qp_failures=int(ex.qp_failures),
            max_slack_norm=float(ex.max_slack_norm),
            saturated_cycles=int(ex.saturated_cycles),
        )

    def _track(self, out: CycleOutput, now: float) -> CycleOutput:
        """Count an executing cycle, publish feedback, end the execution when it is over."""
        ex = self.execution
        assert ex is not None
        phase_before = (ex.plan_phase, ex.contact_phase)
        ex.record(out.status)
        if self._goal is not None and (
            ex.cycles % FEEDBACK_EVERY == 1 or (ex.plan_phase, ex.contact_phase) != phase_before
        ):
            self._goal.publish_feedback(
                ExecuteStep.Feedback(
                    contact_phase=ex.contact_phase & 0xFF,
                    plan_phase=ex.plan_phase & 0xFF,
                    progress=ex.progress,
                    elapsed_s=ex.duration_s,
                    fault_code=ex.fault_code & 0xFF,
                    note=ex.note,
                )
            )
        finished = out.reference is not None and out.reference.mode == SequencerMode.FINISHED
        if finished:
            self._halt(Outcome.FINISHED, "the sequencer finished the plan (restoration done)")
        elif ex.stopped_too_long(now):
            self._halt(
                Outcome.ABORTED,
                f"actuators stopped for {now - (ex.stopped_since or now):.1f} s "
                f"({Fault(ex.fault_code).name}: {ex.note}): execution aborted, robot holding",
            )
        else:
            return out
        return self._hold(out, now)

    def _hold(self, out: CycleOutput, now: float) -> CycleOutput:
        """A cycle without an executing goal: stop every actuator; the status says why, and
        keeps the plan phase and progress where the last execution ended (5 once finished)."""
        st = out.status
        last = self.last_execution
        if last is not None:
            st = dataclasses.replace(st, plan_phase=last.plan_phase, progress=last.progress)
        if st.fault_code in (Fault.NO_PLAN, Fault.BAD_PLAN):
            if self._plan_rejection:
                code, text = Fault.BAD_PLAN, self._plan_rejection
            elif self.stored_plan is not None:
                code, text = Fault.NONE, ""
            else:
                code, text = Fault.NO_PLAN, "no plan received yet"
            st = dataclasses.replace(st, fault_code=int(code), fault_text=text)
        note = hold_reason(st, False, self.stored_plan)
        st = dataclasses.replace(st, note=f"holding: {note}" if note else "holding")
        cmd = dataclasses.replace(
            out.command,
            member_rates=np.zeros_like(out.command.member_rates),
            wheel_speeds=np.zeros_like(out.command.wheel_speeds),
            stop=True,
        )
        return CycleOutput(cmd, st, reference=out.reference)

    # -- the cycle ------------------------------------------------------------------------------

    def _on_timer(self) -> None:
        t0 = time.perf_counter()
        self.tick_times.append(time.monotonic())
        now = self._now()
        stamp = self.get_clock().now().to_msg()
        try:
            out = self.core.tick(now)
            out = self._track(out, now) if self.execution is not None else self._hold(out, now)
        except Exception as err:  # noqa: BLE001 - never leave the actuators running on a bug
            self.get_logger().error(f"control cycle failed: {err!r}")
            self._halt(Outcome.ABORTED, f"control cycle failed: {err!r}")
            self._cmd_pub.publish(stop_command(stamp))
            return
        self._publish(out, stamp)
        self.cycle_ms.append((time.perf_counter() - t0) * 1e3)
        self._log(out)
        self._diagnose(out, stamp)

    def _publish(self, out: CycleOutput, stamp: Any) -> None:
        cmd = command_to_msg(out.command)
        cmd.header.stamp = stamp
        self._cmd_pub.publish(cmd)
        status = status_to_msg(out.status)
        status.header.stamp = stamp
        self._status_pub.publish(status)

    def _log(self, out: CycleOutput) -> None:
        code = out.status.fault_code
        if code != self._last_fault:
            text = out.status.fault_text
            if code == Fault.NONE:
                self.get_logger().info(
                    "controller running" if self.execution is not None else out.status.note
                )
            else:
                self.get_logger().warning(f"{Fault(code).name}: {text}")
            self._last_fault = code
        note = out.reference.note if out.reference is not None else ""
        if note != self._last_note and not note.startswith(("settling", "reference waiting")):
            if note:
                self.get_logger().info(note)
            self._last_note = note

    # -- diagnostics ----------------------------------------------------------------------------

    def _diagnose(self, out: CycleOutput, stamp: Any) -> None:
        """Count the cycle; publish every diagnostics period and when the hold reason or the
        fault changes."""
        self.window.add(out.status)
        executing = self.execution is not None
        reason = hold_reason(out.status, executing, self.stored_plan)
        key = (int(out.status.fault_code), reason)
        if key != self._diag_key or self.window.cycles >= self._diag_every:
            self._diag_key = key
            self._publish_diagnostics(out.status, reason, stamp)
            self.window.restart()

    def _publish_diagnostics(self, st: StatusSample, reason: str, stamp: Any) -> None:
        w, ex = self.window, self.execution
        code = Fault(st.fault_code)
        if code in (Fault.STALE_STATE, Fault.BAD_STATE, Fault.QP) or w.qp_failures:
            level = DiagnosticStatus.ERROR
        elif code == Fault.BAD_PLAN or w.slack_cycles or w.saturated_cycles:
            level = DiagnosticStatus.WARN
        else:
            level = DiagnosticStatus.OK
        if ex is not None and not reason:
            message = f"executing: plan phase {ex.plan_phase}, progress {ex.progress:.2f}"
        else:
            message = f"HOLD: {reason}" if reason else "HOLD"
        extra = []
        if w.qp_failures:
            extra.append(f"{w.qp_failures} QP failures")
        if w.slack_cycles:
            extra.append(f"slack used in {w.slack_cycles} cycles (max {w.max_slack_norm:.2g})")
        if w.saturated_cycles:
            extra.append(f"saturated: {', '.join(w.saturated_names()[:4])}")
        if extra:
            message += " | " + "; ".join(extra)
        kv = {
            "state": "executing" if ex is not None else ("holding" if self._active else "inactive"),
            "controller": st.controller,
            "hold_reason": reason,
            "fault_code": f"{int(code)} ({code.name})",
            "fault_text": st.fault_text,
            "note": st.note,
            "stored_plan_height_m": (
                f"{self.stored_plan.target_height:.3f}" if self.stored_plan is not None else ""
            ),
            "plan_rejection": self._plan_rejection,
            "window_cycles": str(w.cycles),
            "qp_failures": str(w.qp_failures),
            "qp_failures_total": str(w.total_qp_failures),
            "slack_cycles": str(w.slack_cycles),
            "slack_cycles_total": str(w.total_slack_cycles),
            "max_slack_norm": f"{w.max_slack_norm:.3g}",
            "saturated_cycles": str(w.saturated_cycles),
            "saturated_cycles_total": str(w.total_saturated_cycles),
            "saturated_inputs": ",".join(w.saturated_names()),
            "max_qp_solve_ms": f"{w.max_solve_ms:.3f}",
            "cycles_total": str(w.total_cycles),
        }
        if ex is not None:
            kv.update(
                plan_phase=str(ex.plan_phase),
                progress=f"{ex.progress:.3f}",
                execution_cycles=str(ex.cycles),
                execution_stopped_cycles=str(ex.stopped_cycles),
            )
        arr = DiagnosticArray()
        arr.header.stamp = stamp
        arr.status = [
            DiagnosticStatus(
                level=level,
                name=f"{self.get_name()}: control loop",
                message=message,
                hardware_id=f"controller {st.controller}",
                values=[KeyValue(key=k, value=v) for k, v in kv.items()],
            )
        ]
        self._diag_pub.publish(arr)

    # -- spinning ---------------------------------------------------------------------------------

    def busy_entities(self) -> tuple[list[Any], list[Any]]:
        """The control path for :func:`geotruss_rclpy.spin_wait.spin`: /clock (under
        use_sim_time) and the state subscription, in the node's order, and the control timer.

        With rclpy's executor a cycle costs three wake-ups (state, /clock, then the timer the
        clock made ready), each rebuilding the wait set from the node's 20-odd entities: about
        half a millisecond of Python per cycle.  Waited on directly, the timer is checked right
        after the clock callback, and a cycle normally costs one wait.
        """
        hot = {"/clock"}
        if self._state_sub is not None:
            hot.add(self._state_sub.topic_name)
        subs = [s for s in self.subscriptions if s.topic_name in hot]
        return subs, [self._timer] if self._timer is not None else []

    def period_stats(self) -> dict[str, float]:
        """Timer period statistics over the recorded callbacks (steady clock) [ms]."""
        t = np.asarray(self.tick_times)
        if t.size < 3:
            return {"n": float(t.size)}
        p = np.diff(t) * 1e3
        dev = np.abs(p - self.config.dt * 1e3)
        return {
            "n": float(p.size),
            "mean_ms": float(p.mean()),
            "sd_ms": float(p.std()),
            "max_ms": float(p.max()),
            "p99_abs_dev_ms": float(np.percentile(dev, 99)),
        }

    def shutdown_transition(self) -> None:
        """Called by :func:`main` on the way out, before the context goes down: the lifecycle
        shutdown transition (explicit stop, acknowledged) from whatever state the node is in."""
        try:
            self.trigger_shutdown()
        except Exception as err:  # noqa: BLE001 - already finalized, or a transition in progress
            self.get_logger().warning(f"shutdown transition: {err!r}; sending the stop directly")
            self._halt(Outcome.ABORTED, "controller shutting down")
            self._send_stop(wait_ack=True)


class StopSignal(KeyboardInterrupt):
    """SIGINT or SIGTERM, raised in the main thread (a KeyboardInterrupt)."""


#: The stop signal received (0: none).  A signal raised inside a C++ call of rclpy (e.g. while
#: the action server sends a cancel response) comes out as SystemError, not as StopSignal; with
#: this set, :func:`main` takes either as the stop it is.
_signalled = 0


def _raise_stop(signum: int, _frame: Any) -> None:
    global _signalled
    _signalled = signum
    raise StopSignal(signal.Signals(signum).name)


def requested_priority(argv: list[str]) -> int:
    """``sched_priority`` of this node from its ``--ros-args``, before ``rclpy.init``."""
    from geotruss_core.param_schema import requested_sched_priority

    return requested_sched_priority(argv, "controller")


def main(args: list[str] | None = None) -> int:
    rosenv.apply_for_node()
    prio = requested_priority(list(sys.argv if args is None else args))
    if prio > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
        except (PermissionError, OSError) as err:
            print(f"geotruss-controller-node: SCHED_FIFO {prio} not permitted ({err})", flush=True)
    # rclpy's signal handlers would shut the context down before the final stop could go out:
    # SIGINT and SIGTERM raise StopSignal, and the shutdown transition runs while the context
    # is still up.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, _raise_stop)
    signal.signal(signal.SIGTERM, _raise_stop)
    node = None
    code = 0
    try:
        node = ControllerNode()
        if node.start_error is not None:
            print(f"geotruss-controller-node: {node.start_error}", flush=True)
            code = 1
        else:
            gc.collect()
            gc.freeze()  # start-up objects (rclpy, numpy, proxsuite) never rescanned by the GC
            executor = SingleThreadedExecutor()
            executor.add_node(node)
            spin_wait.spin(node, executor, node.busy_entities, service_period_s=EXECUTOR_PERIOD_S)
    except ParamError as err:
        print(f"geotruss-controller-node: {err}", flush=True)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if not _signalled:
            raise
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the stop must not be interrupted
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        if node is not None:
            node.shutdown_transition()
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    raise SystemExit(main())
