"""``geotruss-sim-node``: the MuJoCo sim bridge, a lifecycle node (node name ``sim``).

configure   loads the scenario (``scenario`` + overrides ``height``, ``friction``,
            ``member_force_limit``), builds the MuJoCo model, places the robot at the start pose
            and settles it; creates the topics and the reset service.
activate    starts stepping.  ``autostart`` (default true) configures and activates
            the node by itself, since there is no lifecycle manager in this workspace.
deactivate  pauses stepping; cleanup drops the model.

Topics and services
-------------------
publishes  ``/clock`` (rosgraph_msgs/Clock), ``/truss_state`` (geotruss_msgs/TrussState, with the
           scenario's measurement noise), ``/sim/truth`` (noise-free TrussState, only when the
           scenario has noise), at ``publish_rate_hz`` of sim time (50 Hz);
           ``/sim/diagnostics`` (std_msgs/Float64MultiArray, every ``DIAG_EVERY`` periods):
           :func:`.sim.diagnostics_vector` (50 values: stall and holding-limit times, member
           penetration, bad command entries, sideways slip per wheel, contact penetration).
subscribes ``/actuator_command`` (geotruss_msgs/ActuatorCommand); a command older than
           ``command_timeout_s`` of sim time, a missing one and a malformed one (NaN, wrong
           size) all mean: hold every member, stop every wheel.
           ``/step_plan`` (geotruss_msgs/StepPlan, latched): a new plan moves the robot to the
           plan's start pose (+ the scenario's start offset) and settles it.
serves     ``/sim/reset`` (std_srvs/Trigger): back to the start pose (of the last plan if any),
           settled; a changed world parameter rebuilds the model first.

Stepping
--------
One thread does everything (no locks, no thread hand-over latency): each period the node
publishes the state at t_k, then ``/clock`` = t_k, then (``lockstep``) waits until the next
command arrives or ``lockstep_timeout_s`` of wall time passed, then steps one period.  The
command subscription lives on a bare helper node (``sim_io``, no parameter services) that is
waited on directly (:class:`_Taker`): an executor ``spin_once`` costs 0.3-1 ms here, a direct
wait about a tenth of that.  The lifecycle node (services, parameters, plans) is spun every
``SERVICE_EVERY`` periods and ``/sim/diagnostics`` goes out every ``DIAG_EVERY``; in lockstep
both happen right after the state went out, while the controller computes (a reset or a plan
received then skips that period's step, so the step after it answers the new pose).
So a controller on sim time (a 50 Hz timer on /clock) is never outrun, however fast the
machine is; ``real_time_factor`` > 0 additionally caps the speed (0 = as fast as possible).
With ``wait_for_plan`` the clock stands still until the first plan arrives.

``pipelined`` (lockstep only) overlaps the controller's computation with the physics step: the
state at t_k goes out, the sim steps [t_k, t_k+1] with the command that answered the state at
t_k-1, then waits for the answer to t_k.  The controller then acts with one period (20 ms) of
actuation delay, as on the CAN bus, and the loop runs up to a third faster on two cores.

``sched_priority`` > 0 (``config/sim.yaml``: 20, as the controller's) runs the node SCHED_FIFO,
set before ``rclpy.init`` so that the middleware threads inherit it: in lockstep the sim and the
controller alternate on the critical path, and a sim preempted by the recorder (or anything else
on the machine) stalls both.  Out of lockstep the stepping thread returns to normal scheduling.

A MuJoCo instability (bad acceleration, NaN) is fatal: the node logs it and exits with code 3.
"""

from __future__ import annotations

import os
import sys
import time
from typing import Any

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.lifecycle import LifecycleState, TransitionCallbackReturn
from rclpy.lifecycle import Node as LifecycleNode
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from geotruss_core.param_schema import ParamError
from geotruss_core.ros_environment import apply_for_node
from geotruss_core.step_plan import ActuatorCommandSample, StepPlan
from geotruss_msgs.msg import ActuatorCommand, TrussState
from geotruss_msgs.msg import StepPlan as StepPlanMsg
from geotruss_rclpy.msg_conversions import (
    ConversionError,
    command_from_msg,
    plan_from_msg,
    state_to_cdr,
)
from geotruss_rclpy.node_parameters import declare_parameters, set_parameters_callback
from geotruss_rclpy.spin_wait import shutting_down
from geotruss_rclpy.stream_qos import recorded_stream_qos

from .errors import SimError, SimInstabilityError
from .scenarios import Scenario
from .sim import TrussSim, add_noise, diagnostics_vector
from .sim_params import SCHEMA, WORLD_PARAMS, scenario_from_values

EXIT_UNSTABLE = 3
LATCHED = QoSProfile(
    depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
)
PAUSED_REPUBLISH_S = 0.2  # wall s between state/clock re-publications while waiting for a plan
SERVICE_EVERY = 5  # periods between spins of the lifecycle node's executor (10 Hz of sim time)
DIAG_EVERY = 10  # periods between /sim/diagnostics messages (5 Hz of sim time)


def _stamp(t: float) -> Time:
    """Seconds -> builtin_interfaces/Time, carrying a nanosecond part that rounds up to 1 s."""
    sec, nsec = divmod(int(round(t * 1e9)), 1_000_000_000)
    return Time(sec=sec, nanosec=nsec)


class _Taker:
    """Direct wait + take on one subscription (and the SIGINT guard), outside any executor."""

    def __init__(self, node: Any, msg_type: type, topic: str, depth: int = 10) -> None:
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
        from rclpy.signals import SignalHandlerGuardCondition

        self._node = node
        self.sub = node.create_subscription(msg_type, topic, lambda _m: None, depth)
        self._ws = _rclpy.WaitSet(1, 1, 0, 0, 0, 0, node.context.handle)
        self._sigint = SignalHandlerGuardCondition(context=node.context)

    def take_all(self) -> list[Any]:
        """Every message queued now (oldest first), without waiting."""
        out: list[Any] = []
        with self.sub.handle:
            while True:
                info = self.sub.handle.take_message(self.sub.msg_type, self.sub.raw)
                if info is None:
                    return out
                out.append(info[0])

    def wait(self, timeout_s: float) -> bool:
        """Wait until a message is queued (True) or the timeout / SIGINT (False)."""
        ws = self._ws
        ws.clear_entities()
        with self.sub.handle, self._sigint.handle:
            ws.add_subscription(self.sub.handle)
            ws.add_guard_condition(self._sigint.handle)
            ws.wait(max(int(timeout_s * 1e9), 0))
            return bool(ws.get_ready_entities("subscription"))

    def destroy(self) -> None:
        self._node.destroy_subscription(self.sub)
        self._sigint.destroy()


class SimNode(LifecycleNode):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("sim", **kwargs)
        self._values = declare_parameters(self, SCHEMA)
        self.add_on_set_parameters_callback(set_parameters_callback(SCHEMA, self._apply))
        self._world_dirty = False
        self._sim: TrussSim | None = None
        self._scenario: Scenario | None = None
        self._rng = np.random.default_rng(0)
        self._plan: StepPlan | None = None
        self._plan_key: tuple[Any, ...] | None = None
        self._pending_plan: StepPlan | None = None
        self._cmd: ActuatorCommandSample | None = None
        self._cmd_rx_time = -np.inf
        self._cmd_new = False
        self._bad_commands = 0
        self._active = False
        self._placed = 0  # robot placements (reset, plan, rebuild) so far
        self.exit_code = 0
        self._entities: list[Any] = []
        if os.sched_getscheduler(0) == os.SCHED_FIFO:
            prio = os.sched_getparam(0).sched_priority
            self.get_logger().info(f"stepping thread runs SCHED_FIFO priority {prio} (lockstep)")
        if self._values["autostart"]:
            if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                raise SimError("sim node: configure failed (see the log above)")
            self.trigger_activate()

    # --- parameters ---------------------------------------------------------------------

    def _apply(self, changes: dict[str, Any]) -> None:
        if any(k in WORLD_PARAMS for k in changes):
            try:  # a bad combination is rejected before anything changes
                scenario_from_values({**self._values, **changes})
            except SimError as err:
                raise ParamError(str(err)) from err
            self._world_dirty = True
            self.get_logger().info(
                f"world parameter(s) {sorted(k for k in changes if k in WORLD_PARAMS)} "
                "changed: applied on the next /sim/reset"
            )
        self._values.update(changes)

    # --- lifecycle ----------------------------------------------------------------------

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            self._build()
        except SimError as err:
            self.get_logger().error(f"configure failed: {err}")
            return TransitionCallbackReturn.FAILURE
        self._state_pub = self.create_publisher(TrussState, "truss_state", recorded_stream_qos())
        self._truth_pub = self.create_publisher(TrussState, "sim/truth", recorded_stream_qos())
        self._clock_pub = self.create_publisher(Clock, "/clock", 10)
        self._diag_pub = self.create_publisher(
            Float64MultiArray, "sim/diagnostics", recorded_stream_qos()
        )
        # use_global_arguments=False: a command-line "-r __node:=NAME" renames every node of a
        # process; the helper node keeps its own name (and ignores command-line remaps), and
        # takes this node's namespace so that its relative topic follows a `__ns` remap
        self._io: Any = rclpy.create_node(
            f"{self.get_name()}_io",
            namespace=self.get_namespace(),
            context=self.context,
            start_parameter_services=False,
            enable_rosout=False,
            use_global_arguments=False,
        )
        self._cmd_taker = _Taker(self._io, ActuatorCommand, "actuator_command")
        self._entities = [
            self._state_pub,
            self._truth_pub,
            self._clock_pub,
            self._diag_pub,
            self.create_subscription(StepPlanMsg, "step_plan", self._on_plan, LATCHED),
            self.create_service(Trigger, "sim/reset", self._on_reset),
        ]
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._active = True
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._active = False
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._active = False
        self._destroy_entities()
        self._sim = None
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._active = False
        self._destroy_entities()
        return TransitionCallbackReturn.SUCCESS

    def _destroy_entities(self) -> None:
        io = getattr(self, "_io", None)
        if io is not None:
            try:
                self._cmd_taker.destroy()
                io.destroy_node()
            except Exception:  # noqa: BLE001 - best effort while tearing down
                pass
            self._io = None
        for e in self._entities:
            try:
                if hasattr(e, "srv_name"):
                    self.destroy_service(e)
                elif hasattr(e, "topic_name") and hasattr(e, "publish"):
                    self.destroy_publisher(e)
                else:
                    self.destroy_subscription(e)
            except Exception:  # noqa: BLE001 - best effort while tearing down
                pass
        self._entities = []

    # --- model --------------------------------------------------------------------------

    def _build(self, wall_x: float | None = None) -> None:
        """(Re)build the simulator from the parameters; place it at the start pose."""
        sc = scenario_from_values(self._values)
        if wall_x is not None:
            sc = sc.with_(wall_x=wall_x)
        t0 = self._sim.time if self._sim is not None else 0.0
        sim = TrussSim(sc)
        sim.data.time = t0
        self._scenario = sc
        self._sim = sim
        self._rng = np.random.default_rng(sc.noise.seed)
        self._world_dirty = False
        self._place()
        self.get_logger().info(
            f"scenario '{sc.name}': H={sc.height:.3f} m, wall_x={sc.wall_x:.3f} m, "
            f"friction g/w/t={sc.friction.ground}/{sc.friction.wall}/{sc.friction.top}, "
            f"F_max={sc.member_force_limit:.0f} N, payload={sc.to_dict()['payload']}, "
            f"start offset={list(sc.start_offset)} m, noise={'on' if sc.noise.enabled else 'off'}"
        )

    def _place(self) -> None:
        """Start pose (the plan's if any) and settle; the command is forgotten."""
        assert self._sim is not None
        settle = float(self._values["settle_s"])
        if self._plan is not None:
            self._sim.reset_to_plan(self._plan, settle)
        else:
            self._sim.reset(None, settle)
        self._cmd = None
        self._cmd_rx_time = -np.inf
        self._placed += 1

    # --- callbacks ----------------------------------------------------------------------

    def _poll_commands(self) -> None:
        msgs = self._cmd_taker.take_all()
        if msgs:
            self._on_command(msgs[-1])

    def _on_command(self, msg: ActuatorCommand) -> None:
        try:
            cmd = command_from_msg(msg)
        except ConversionError as err:
            self._bad_commands += 1
            if self._bad_commands <= 5 or self._bad_commands % 100 == 0:
                self.get_logger().warning(
                    f"rejected actuator command #{self._bad_commands} ({err}): holding"
                )
            cmd = None
        sim = self._sim
        self._cmd = cmd
        self._cmd_rx_time = sim.time if sim is not None else -np.inf
        self._cmd_new = True

    def _on_plan(self, msg: StepPlanMsg) -> None:
        key = (msg.cache_key, msg.header.stamp.sec, msg.header.stamp.nanosec, msg.target_height)
        if key == self._plan_key:
            return  # the planner re-publishes its latest plan periodically
        try:
            plan = plan_from_msg(msg)
        except ConversionError as err:
            self.get_logger().error(f"rejected step plan: {err}")
            return
        self._plan_key = key
        self._pending_plan = plan

    def _on_reset(self, req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        try:
            if self._world_dirty or self._sim is None:
                self._build(None if self._plan is None else self._plan.step_distance)
            else:
                self._place()
            sim = self._sim
            assert sim is not None
            resp.success = True
            sc = self._scenario
            assert sc is not None
            resp.message = (
                f"reset at t={sim.time:.3f} s (scenario '{sc.name}', H={sc.height:.3f} m)"
            )
        except SimError as err:
            resp.success, resp.message = False, f"reset failed: {err}"
        self.get_logger().info(resp.message)
        return resp

    def _scenario_name(self) -> str:
        return self._scenario.name if self._scenario is not None else "?"

    # --- stepping -----------------------------------------------------------------------

    def _take_plan(self) -> None:
        plan, self._pending_plan = self._pending_plan, None
        if plan is None:
            return
        sc = self._scenario
        assert sc is not None
        if abs(plan.target_height - sc.height) > 1e-6:
            self.get_logger().warning(
                f"plan is for H={plan.target_height:.3f} m but the sim's step is "
                f"{sc.height:.3f} m: running it anyway"
            )
        self._plan = plan
        if abs(plan.step_distance - sc.wall_x) > 1e-9:
            self.get_logger().info(
                f"plan step_distance {plan.step_distance} m != wall_x {sc.wall_x} m: "
                "rebuilding the model"
            )
            self._build(plan.step_distance)
        else:
            self._place()
        sim = self._sim
        assert sim is not None
        self.get_logger().info(
            f"plan received (H={plan.target_height:.3f} m, {len(plan.phases)} phases): "
            f"robot at its start pose, settled, t={sim.time:.3f} s"
        )

    def _publish(self, sim: TrussSim) -> None:
        """The state at the current time, then /clock: serialized straight from the sample
        (conversions.state_to_cdr, the bytes serialize_message(state_to_msg(...)) would give;
        the stamp is the same as :func:`_stamp`'s)."""
        truth = sim.state()
        sc = self._scenario
        assert sc is not None
        stamp = _stamp(truth.stamp)
        if sc.noise.enabled:
            self._truth_pub.publish(state_to_cdr(truth))
            noisy = add_noise(truth, sc.noise, self._rng)
            self._state_pub.publish(state_to_cdr(noisy))
        else:
            self._state_pub.publish(state_to_cdr(truth))
        self._clock_pub.publish(Clock(clock=stamp))

    def _publish_diagnostics(self, sim: TrussSim) -> None:
        data = diagnostics_vector(sim.diagnostics(), self._bad_commands)
        self._diag_pub.publish(Float64MultiArray(data=data))

    def _command_now(self, sim: TrussSim) -> ActuatorCommandSample:
        cmd = self._cmd
        if cmd is None or sim.time - self._cmd_rx_time > float(self._values["command_timeout_s"]):
            return ActuatorCommandSample.zero(sim.time)
        return cmd

    def _wait_command(self, deadline: float) -> None:
        """Wait for a new command until the wall-clock ``deadline``."""
        while not self._cmd_new and rclpy.ok():
            self._poll_commands()
            left = deadline - time.monotonic()
            if self._cmd_new or left <= 0.0:
                return
            self._cmd_taker.wait(left)

    def _sleep_until(self, executor: Executor, deadline: float) -> None:
        """Serve callbacks (and poll commands) until the wall-clock ``deadline``."""
        while rclpy.ok():
            left = deadline - time.monotonic()
            if left <= 0.0:
                return
            executor.spin_once(timeout_sec=min(left, 0.05))
            self._poll_commands()

    def _normal_scheduling(self) -> None:
        """Leave SCHED_FIFO (``sched_priority``) for normal scheduling: a free-running sim would
        hold a core at real-time priority."""
        if os.sched_getscheduler(0) == os.SCHED_OTHER:
            return
        try:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        except OSError as err:
            self.get_logger().warning(f"cannot leave SCHED_FIFO: {err}")
            return
        self.get_logger().info("not in lockstep: normal scheduling")

    def _housekeeping(self, executor: Executor, k: int, sim: TrussSim) -> bool:
        """Diagnostics every DIAG_EVERY periods, the lifecycle node's callbacks (services,
        parameters, plans) every SERVICE_EVERY.  True when the robot was placed (a reset) or a
        plan arrived meanwhile: the published state is then out of date."""
        if k % DIAG_EVERY == 0:
            self._publish_diagnostics(sim)
        if k % SERVICE_EVERY != 0:
            return False
        placed = self._placed
        executor.spin_once(timeout_sec=0.0)
        return (
            self._placed != placed
            or self._pending_plan is not None
            or self._sim is not sim
            or not self._active
        )

    def spin(self, executor: Executor) -> None:
        """The node's main loop: step, publish, wait for commands, all in this thread.

        In lockstep (not pipelined) the housekeeping runs after the state went out, while the
        controller computes its answer, so it costs the loop nothing; a reset or plan that it
        brings skips the step (the next state is published from the new pose and answered).
        """
        log = self.get_logger()
        wall0, sim0 = time.monotonic(), -1.0
        last_status = time.monotonic()
        k = 0
        waited, periods = 0.0, 0
        published = False  # a state went out that a pipelined command answers
        while rclpy.ok():
            sim = self._sim
            if not self._active or sim is None:
                executor.spin_once(timeout_sec=0.1)
                continue
            try:
                k += 1
                lockstep = bool(self._values["lockstep"])
                pipelined = bool(self._values["pipelined"])
                if not lockstep:
                    self._normal_scheduling()
                waiting = bool(self._values["wait_for_plan"]) and self._plan is None
                overlap = lockstep and not pipelined and not waiting
                if not overlap:
                    if k % SERVICE_EVERY == 0 or self._pending_plan is not None:
                        executor.spin_once(timeout_sec=0.0)
                self._take_plan()
                sim = self._sim
                if sim is None or not self._active:
                    continue
                if not overlap and k % DIAG_EVERY == 0:
                    self._publish_diagnostics(sim)
                if self._values["wait_for_plan"] and self._plan is None:
                    self._publish(sim)
                    self._sleep_until(executor, time.monotonic() + PAUSED_REPUBLISH_S)
                    sim0 = -1.0
                    published = False
                    continue
                if lockstep and pipelined and published:
                    # the answer to the state published last period (computed while we stepped)
                    w0 = time.monotonic()
                    self._wait_command(w0 + float(self._values["lockstep_timeout_s"]))
                    waited += time.monotonic() - w0
                self._cmd_new = False
                if pipelined:
                    cmd = self._command_now(sim)
                self._publish(sim)
                published = True
                if lockstep and not pipelined:
                    if overlap and self._housekeeping(executor, k, sim):
                        continue  # placed or new plan: publish the new state, do not step
                    w0 = time.monotonic()
                    self._wait_command(w0 + float(self._values["lockstep_timeout_s"]))
                    waited += time.monotonic() - w0
                elif not lockstep:
                    self._poll_commands()
                if not pipelined:
                    cmd = self._command_now(sim)
                sim.step(cmd, 1.0 / float(self._values["publish_rate_hz"]))
                periods += 1
            except SimError as err:
                what = "unstable" if isinstance(err, SimInstabilityError) else "error"
                log.fatal(f"simulation {what}: {err}")
                self.exit_code = EXIT_UNSTABLE
                return
            except Exception:
                if shutting_down(self.context):
                    return  # shut down (SIGINT) while publishing or waiting
                raise
            t = sim.time
            now = time.monotonic()
            if sim0 < 0.0:
                wall0, sim0 = now, t
            rtf = float(self._values["real_time_factor"])
            if rtf > 0.0:
                self._sleep_until(executor, wall0 + (t - sim0) / rtf)
            sp = float(self._values["status_period_s"])
            if sp > 0.0 and now - last_status >= sp:
                el = max(now - wall0, 1e-9)
                log.info(
                    f"t={t:.2f} s, real-time factor {(t - sim0) / el:.1f}; waiting for "
                    f"commands {100.0 * waited / (now - last_status):.0f} % of the wall "
                    f"time, {1e3 * waited / max(periods, 1):.2f} ms per period"
                )
                last_status, waited, periods = now, 0.0, 0


def requested_priority(argv: list[str]) -> int:
    """``sched_priority`` of this node from its ``--ros-args``, before ``rclpy.init``."""
    from geotruss_core.param_schema import requested_sched_priority

    return requested_sched_priority(argv, "sim")


def main(args: list[str] | None = None) -> int:
    apply_for_node()
    prio = requested_priority(list(sys.argv if args is None else args))
    if prio > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
        except (PermissionError, OSError) as err:
            print(
                f"geotruss-sim-node: SCHED_FIFO {prio} not permitted ({err}); normal scheduling",
                flush=True,
            )
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = SimNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        node.spin(executor)
    except (ParamError, SimError) as err:
        print(f"geotruss-sim-node: {err}", flush=True)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            code = code or node.exit_code
            try:
                node.destroy_node()
            except Exception:  # noqa: BLE001 - context may already be shut down
                pass
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    raise SystemExit(main())
