"""``hw_bridge``: the rclpy lifecycle node around :class:`geotruss_hw.bridge.HardwareBridge`.

Lifecycle: ``on_configure`` opens the CAN bus (and, with ``emulate: true``, starts the 25 emulated
modules in this process on the same virtual channel), ``on_activate`` enables the modules and
starts the cycle timer, ``on_deactivate`` holds and disables them and stops the timer,
``on_cleanup`` closes the bus.  With ``autostart: true`` (the default in config/hw_bridge.yaml)
the node configures and activates itself, since no lifecycle manager runs here.  The cycle and
diagnostics timers run on the steady clock (ROS time only under ``use_sim_time``), so a step of
the system clock neither stalls nor bursts the cycle.

Interfaces::

    sub  /actuator_command   geotruss_msgs/ActuatorCommand  (member rates, wheel speeds, stop)
    sub  step_plan           geotruss_msgs/StepPlan         (latched; a new plan restarts the
                                                           state estimator at its start stance)
    sub  controller_status   geotruss_msgs/ControllerStatus (the knot the controller heads for:
                                                           its surfaces, for the estimator)
    pub  /truss_state        geotruss_msgs/TrussState       (measured shape + the state
                                                           estimator's pose, contacts and loads
                                                           in odom, each with source and
                                                           validity: geotruss_hw.bridge_estimation)
    pub  /diagnostics        diagnostic_msgs/DiagnosticArray (bridge + one status per module;
                                                           at diagnostics_rate_hz and on faults)
    srv  /emergency_stop     std_srvs/Trigger  latch e-stop, broadcast the e-stop frame
    srv  ~/reset             std_srvs/Trigger  clear latched faults / release the e-stop

Parameters: :data:`geotruss_hw.bridge_params.SCHEMA` (checked at start and on every change; a
value of the wrong type or out of range is refused with the reason).  Limits and watchdog
parameters take effect at once; ``interface``, ``channel``, ``bitrate``, ``rate_hz``,
``emulate``, ``diagnostics_rate_hz`` and ``can_log`` at the next configure.  ``can_log`` names
a file that gets every frame on the bus (:mod:`geotruss_hw.can_log`; ``.log`` is candump's
format), from configure to cleanup.

Run: ``geotruss-hw-bridge-node --ros-args --params-file geotruss_hw/config/hw_bridge.yaml``.
"""

from __future__ import annotations

import importlib
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import can
import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from geotruss_core.param_schema import ParamError
from geotruss_hw.bridge import BusFactory, HardwareBridge
from geotruss_hw.bridge_estimation import (
    EstimationOutcome,
    estimator_config_for_plan,
    expected_surfaces,
)
from geotruss_hw.bridge_params import NODE_ONLY_PARAMS, SCHEMA, BridgeConfig
from geotruss_hw.bridge_values import BridgeStatus, ModuleSetpoints, StateSample
from geotruss_hw.can_log import CanTrafficLog
from geotruss_hw.emulator import EmulatorConfig, ModuleEmulator, PhysicsBackend
from geotruss_hw.errors import BusError, ConfigError, HardwareError
from geotruss_hw.fault_events import FaultEvent, Severity
from geotruss_hw.protocol import module_name
from geotruss_hw.sensor_model import SensorFigures
from geotruss_msgs.msg import ActuatorCommand as ActuatorCommandMsg
from geotruss_msgs.msg import ControllerStatus as ControllerStatusMsg
from geotruss_msgs.msg import StepPlan as StepPlanMsg
from geotruss_msgs.msg import TrussState
from geotruss_rclpy.msg_conversions import ConversionError, plan_from_msg, state_to_cdr
from geotruss_rclpy.node_parameters import declare_parameters
from geotruss_rclpy.spin_wait import shutting_down
from geotruss_rclpy.steady_wake import SteadyWake
from geotruss_rclpy.stream_qos import recorded_stream_qos

NODE_NAME = SCHEMA.node_name  # "hw_bridge"
PLAN_QOS = QoSProfile(
    depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
)

#: Parameters applied to a running bridge at once (the others at the next configure).
LIVE_PARAMS = frozenset(
    {
        "member_rate_max",
        "wheel_speed_max",
        "length_margin",
        "heartbeat_timeout_periods",
        "feedback_timeout_periods",
        "command_timeout_periods",
        "stuck_periods",
        "stuck_min_rate",
        "stuck_fraction",
        "overcurrent_force",
        "overcurrent_torque",
        "garbled_limit",
        "enable_grace_periods",
        "reopen_backoff_min",
        "reopen_backoff_max",
        "heartbeat_hz",
        "frame_id",
        "autostart",
    }
)


def load_physics(ref: str) -> PhysicsBackend | None:
    """The emulator physics named by the ``physics`` parameter ('module:factory'), or None."""
    if not ref:
        return None
    module_name_, _, attr = ref.partition(":")
    if not module_name_ or not attr:
        raise HardwareError(f"physics {ref!r}: expected 'module:factory'")
    try:
        factory = getattr(importlib.import_module(module_name_), attr)
        physics: PhysicsBackend = factory()
    except Exception as err:  # noqa: BLE001 - foreign code: report whatever it raised
        raise HardwareError(f"physics {ref!r}: {type(err).__name__}: {err}") from err
    if not callable(physics):
        raise HardwareError(f"physics {ref!r}: the factory did not return a callable")
    return physics


_SUCCESS = TransitionCallbackReturn.SUCCESS
_FAILURE = TransitionCallbackReturn.FAILURE


class HwBridgeNode(LifecycleNode):
    """The hardware bridge lifecycle node (see the module docstring)."""

    def __init__(
        self,
        node_name: str = NODE_NAME,
        *,
        physics: PhysicsBackend | None = None,
        bus_factory: BusFactory | None = None,
        emulator_config: EmulatorConfig | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(node_name, **kwargs)
        self._physics = physics
        self._bus_factory = bus_factory
        self._emulator_config = emulator_config
        self._values: dict[str, Any] = declare_parameters(self, SCHEMA)  # raises ParamError
        BridgeConfig.from_params(self._values)  # cross-field checks; raises ConfigError
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.bridge: HardwareBridge | None = None
        self.emulator: ModuleEmulator | None = None
        self._estop_pending = False
        self._timer: Any = None
        self._wake: SteadyWake | None = None
        self._diag_timer: Any = None
        self._state_pub: Any = None
        self._cmd_sub: Any = None
        self.can_log: CanTrafficLog | None = None
        self.cycles = 0
        self.start_error: str | None = None
        self._diag_pub = self.create_publisher(DiagnosticArray, "diagnostics", QoSProfile(depth=10))
        self.create_service(Trigger, "emergency_stop", self._on_emergency_stop)
        self.create_service(Trigger, "~/reset", self._on_reset)
        self._estimator_plan: Any = None  # (cache_key, stamp, height) of the plan it started on
        self._estimator_config: Any = None
        self.last_estimation: EstimationOutcome | None = None
        self.create_subscription(StepPlanMsg, "step_plan", self._on_plan_for_estimator, PLAN_QOS)
        self._estimator_step_plan: Any = None
        self.create_subscription(
            ControllerStatusMsg, "controller_status", self._on_controller_status, 10
        )
        if self._values["autostart"]:
            self._autostart()

    # -- parameters ---------------------------------------------------------------------------

    def _on_set_parameters(self, parameters: list[Any]) -> SetParametersResult:
        changes: dict[str, Any] = {}
        try:
            for prm in parameters:
                if prm.name in SCHEMA.params:
                    changes[prm.name] = SCHEMA.check_value(prm.name, prm.value)
            candidate = {**self._values, **changes}
            config = BridgeConfig.from_params(candidate)
        except (ParamError, ConfigError) as err:
            return SetParametersResult(successful=False, reason=str(err))
        self._values = candidate
        live = {k: v for k, v in changes.items() if k in LIVE_PARAMS}
        later = sorted(set(changes) - LIVE_PARAMS)
        if self.bridge is not None:
            self.bridge.config = self.bridge.config.with_(
                **{k: getattr(config, k) for k in live if k not in NODE_ONLY_PARAMS}
            )
            if later:
                self.get_logger().info(f"{', '.join(later)}: take effect at the next configure")
        return SetParametersResult(successful=True)

    @property
    def values(self) -> dict[str, Any]:
        return dict(self._values)

    # -- time ---------------------------------------------------------------------------------

    def _now(self) -> float:
        """Bridge time [s]: steady clock, or ROS time under use_sim_time."""
        if self.get_parameter("use_sim_time").value:
            return float(self.get_clock().now().nanoseconds) * 1e-9
        return time.monotonic()

    def _timer_clock(self) -> Clock:
        """The clock of the cycle and diagnostics timers: ROS time under use_sim_time, else the
        steady clock (a system-clock step, e.g. by NTP, must not stall or burst the cycle)."""
        if self.get_parameter("use_sim_time").value:
            return self.get_clock()
        return Clock(clock_type=ClockType.STEADY_TIME)

    # -- lifecycle ------------------------------------------------------------------------------

    def _autostart(self) -> None:
        ret = self.trigger_configure()
        if ret != _SUCCESS:
            self.start_error = self.start_error or "configure failed"
            return
        ret = self.trigger_activate()
        if ret != _SUCCESS:
            self.start_error = self.start_error or "activate failed"

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            config = BridgeConfig.from_params(self._values)
        except ConfigError as err:
            return self._fail(f"configure: {err}")
        if self._values["can_log"] and self.can_log is None:
            try:  # before the modules and the bridge start, so that the log has every frame
                rate = {} if config.interface == "socketcan" else {"bitrate": config.bitrate}
                self.can_log = CanTrafficLog(
                    self._values["can_log"], config.interface, config.channel, **rate
                )
            except BusError as err:
                return self._fail(f"configure: {err}")
        factory = self._bus_factory
        if self._values["emulate"]:
            if config.interface != "virtual" and factory is None:
                return self._fail(
                    f"configure: emulate=true needs interface 'virtual', got '{config.interface}'"
                )
            try:
                physics = self._physics or load_physics(self._values["physics"])
            except HardwareError as err:
                return self._fail(f"configure: {err}")
            emu_config = self._emulator_config or EmulatorConfig(
                rate_hz=config.rate_hz,
                sensors=SensorFigures() if self._values["sensor_model"] else None,
                sensor_seed=int(self._values["sensor_seed"]),
            )
            self.emulator = ModuleEmulator(
                can.Bus(interface="virtual", channel=config.channel),
                config=emu_config,
                physics=physics,
            )
            self.emulator.start()
        self.bridge = HardwareBridge(config, bus_factory=factory)
        try:
            self.bridge.open(self._now())
        except BusError as err:
            self.bridge = None
            self._stop_emulator()
            return self._fail(f"configure: {err}")
        if self._estop_pending:
            self.bridge.emergency_stop(self._now(), "emergency stop requested before configure")
            self._estop_pending = False
        if self._estimator_config is not None:
            self.bridge.start_estimation(self._estimator_config)
        self._state_pub = self.create_publisher(TrussState, "truss_state", recorded_stream_qos())
        self._cmd_sub = self.create_subscription(
            ActuatorCommandMsg, "actuator_command", self._on_command, QoSProfile(depth=10)
        )
        self._diag_timer = self.create_timer(
            1.0 / self._values["diagnostics_rate_hz"],
            self._publish_diagnostics,
            clock=self._timer_clock(),
        )
        where = f"{config.interface}:{config.channel}"
        emu = " with 25 emulated modules in-process" if self.emulator is not None else ""
        self.get_logger().info(f"configured: bus {where} open{emu}")
        self._publish_diagnostics()
        return _SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self.bridge is None:
            return self._fail("activate: not configured")
        self.bridge.enable(self._now())
        clock = self._timer_clock()
        self._timer = self.create_timer(self.bridge.config.period, self._tick, clock=clock)
        if clock.clock_type == ClockType.STEADY_TIME:
            # a system-clock step back must not hold the wait before the next cycle: nothing
            # else wakes it (the controller answers this cycle's state)
            self._wake = SteadyWake(self, self.bridge.config.period)
        self.get_logger().info(f"active: cycling at {self.bridge.config.rate_hz:g} Hz")
        return _SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop_timer()
        if self.bridge is not None:
            self.bridge.disable(self._now())
            self._handle_events(self.bridge.drain_events())
        self.get_logger().info("inactive: modules held and disabled")
        return _SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._teardown()
        self.get_logger().info("cleaned up: bus closed")
        return _SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._teardown()
        return _SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._teardown()
        return _SUCCESS

    def _fail(self, reason: str) -> TransitionCallbackReturn:
        self.start_error = reason
        self.get_logger().error(reason)
        self._publish_status_text(DiagnosticStatus.ERROR, reason)
        return _FAILURE

    def _stop_timer(self) -> None:
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None
        if self._wake is not None:
            self._wake.destroy()
            self._wake = None

    def _stop_emulator(self) -> None:
        if self.emulator is not None:
            self.emulator.shutdown()
            self.emulator = None

    def _teardown(self) -> None:
        """Hold + disable the modules, close the bus, stop the emulator (idempotent)."""
        self._stop_timer()
        if self._diag_timer is not None:
            self.destroy_timer(self._diag_timer)
            self._diag_timer = None
        if self.bridge is not None:
            self.bridge.close(self._now())
            self.bridge = None
        self._stop_emulator()
        if self.can_log is not None:
            self.can_log.close()
            self.can_log = None
        if self._cmd_sub is not None:
            self.destroy_subscription(self._cmd_sub)
            self._cmd_sub = None
        if self._state_pub is not None:
            self.destroy_publisher(self._state_pub)
            self._state_pub = None

    def shutdown_hardware(self) -> None:
        """Called by main() on exit: leave the modules held, disabled and the bus closed."""
        self._teardown()

    # -- callbacks ------------------------------------------------------------------------------

    def _on_command(self, msg: ActuatorCommandMsg) -> None:
        if self.bridge is None:
            return
        cmd = ModuleSetpoints(
            np.asarray(msg.member_rates, dtype=float),
            np.asarray(msg.wheel_speeds, dtype=float),
            bool(msg.stop),
        )
        self.bridge.set_command(cmd, self._now())

    def _tick(self) -> None:
        if self.bridge is None:
            return
        self.cycles += 1
        result = self.bridge.cycle(self._now())
        if result.estimation is not None:
            self.last_estimation = result.estimation
        if result.sample is not None and self._state_pub is not None:
            self._state_pub.publish(self._state_msg(result.sample, result.estimation))
        self._handle_events(result.events)

    def _on_controller_status(self, msg: ControllerStatusMsg) -> None:
        """The surfaces of the knot the controller is heading for, to the estimator (a status
        with a fault carries no progress: the last known knot stays)."""
        plan = self._estimator_step_plan
        if plan is None or self.bridge is None or msg.fault_code not in (0, 3):
            return
        self.bridge.set_expected_surfaces(
            expected_surfaces(plan, int(msg.plan_phase), float(msg.progress))
        )

    def _on_plan_for_estimator(self, msg: StepPlanMsg) -> None:
        """A new plan is a new climb from its start stance: the estimator restarts there (odom =
        the step's frame).  The same plan received again changes nothing."""
        key = (msg.cache_key, msg.header.stamp.sec, msg.header.stamp.nanosec, msg.target_height)
        if key == self._estimator_plan:
            return
        try:
            plan = plan_from_msg(msg)
            config = estimator_config_for_plan(plan)
        except (ConversionError, ValueError) as err:
            self.get_logger().error(f"state estimator: plan rejected: {err}")
            return
        self._estimator_plan = key
        self._estimator_config = config
        self._estimator_step_plan = plan
        if self.bridge is not None:
            self.bridge.start_estimation(config)
        self.get_logger().info(
            f"state estimator started at the plan's start stance (step {plan.target_height:.3f} "
            f"m at x = {plan.step_distance:.3f} m in odom)"
        )

    def _on_emergency_stop(self, request: Any, response: Any) -> Any:
        if self.bridge is None:
            self._estop_pending = True
            response.success = False
            response.message = "bridge not configured (no bus): e-stop latched for when it opens"
            self.get_logger().error(response.message)
            return response
        sent = self.bridge.emergency_stop(self._now(), "emergency stop service called")
        self._handle_events(self.bridge.drain_events())
        response.success = sent
        response.message = (
            "e-stop broadcast; modules latched; call ~/reset to release"
            if sent
            else "e-stop latched, but the frame could not be sent (bus down): modules stop on "
            "their set-point watchdog"
        )
        return response

    def _on_reset(self, request: Any, response: Any) -> Any:
        self._estop_pending = False
        if self.bridge is None:
            response.success, response.message = False, "bridge not configured"
            return response
        ok, why = self.bridge.reset(self._now())
        self._handle_events(self.bridge.drain_events())
        response.success, response.message = ok, why
        return response

    # -- output -----------------------------------------------------------------------------------

    def _state_msg(self, s: StateSample, estimation: EstimationOutcome | None) -> bytes:
        """The serialized TrussState of a cycle: the estimator's state (measured shape, the rest
        estimated, each group with its source and validity), stamped with the node clock."""
        if estimation is None:  # the bridge estimates every sample it builds
            raise HardwareError("a bridge sample without its estimation outcome")
        stamp = self.get_clock().now().nanoseconds * 1e-9
        state = replace(estimation.state, stamp=stamp)
        return state_to_cdr(state, str(self._values["frame_id"]))

    def _handle_events(self, events: Sequence[FaultEvent]) -> None:
        if not events:
            return
        log = self.get_logger()
        for ev in events:
            text = ev.describe() + (" [latched: call ~/reset]" if ev.latched else "")
            if ev.severity >= Severity.ERROR:
                log.error(text)
            elif ev.severity == Severity.WARN:
                log.warning(text)
            else:
                log.info(text)
        self._publish_diagnostics(events)

    def _publish_status_text(self, level: bytes | int, message: str) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        st = DiagnosticStatus(name=f"{self.get_name()}: bridge", hardware_id="can bus")
        st.level = level if isinstance(level, bytes) else bytes([level])
        st.message = message
        arr.status = [st]
        self._diag_pub.publish(arr)

    def _publish_diagnostics(self, events: Sequence[FaultEvent] = ()) -> None:
        if self.bridge is None:
            return
        status = self.bridge.status(self._now())
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [self._bridge_status(status, events)] + self._module_statuses(status)
        self._diag_pub.publish(arr)

    def _bridge_status(
        self, status: BridgeStatus, events: Sequence[FaultEvent]
    ) -> DiagnosticStatus:
        level = Severity.OK
        if status.warnings or any(e.severity == Severity.WARN for e in events):
            level = Severity.WARN
        if status.latched or not status.bus_open:
            level = Severity.ERROR
        if status.latched:
            message = "HOLD: " + "; ".join(e.describe() for e in status.latched[:3])
        elif not status.bus_open:
            message = "HOLD: bus closed (reopening)"
        elif status.motion_allowed and status.command_fresh:
            message = "running"
        elif status.motion_allowed:
            message = "HOLD: no fresh command"
        else:
            message = "HOLD: modules disabled (inactive)"
        if status.warnings:
            message += " | " + "; ".join(e.describe() for e in status.warnings[:3])
        values = [
            KeyValue(key="bus_open", value=str(status.bus_open)),
            KeyValue(key="motion_allowed", value=str(status.motion_allowed)),
            KeyValue(key="estop", value=str(status.estop)),
            KeyValue(key="command_fresh", value=str(status.command_fresh)),
        ]
        values += [KeyValue(key=k, value=str(v)) for k, v in status.counters.items()]
        for i, e in enumerate(status.latched):
            values.append(KeyValue(key=f"latched.{i}", value=f"{e.code}: {e.describe()}"))
        for i, e in enumerate(status.warnings):
            values.append(KeyValue(key=f"warning.{i}", value=f"{e.code}: {e.describe()}"))
        for i, e in enumerate(events):
            values.append(KeyValue(key=f"event.{i}", value=f"{e.code}: {e.describe()}"))
        return DiagnosticStatus(
            level=bytes([int(level)]),
            name=f"{self.get_name()}: bridge",
            message=message,
            hardware_id=f"{self.bridge.config.interface}:{self.bridge.config.channel}"
            if self.bridge is not None
            else "can bus",
            values=values,
        )

    def _module_statuses(self, status: BridgeStatus) -> list[DiagnosticStatus]:
        latched_nodes = {e.node_id for e in status.latched if e.node_id is not None}
        warned_nodes = {e.node_id for e in status.warnings if e.node_id is not None}
        out = []
        for m in status.modules:
            level = (
                Severity.ERROR
                if m.node_id in latched_nodes
                else Severity.WARN
                if m.node_id in warned_nodes
                else Severity.OK
            )
            codes = [
                e.code.value for e in status.latched + status.warnings if e.node_id == m.node_id
            ]
            state = m.state.name if m.state is not None else "UNKNOWN"
            out.append(
                DiagnosticStatus(
                    level=bytes([int(level)]),
                    name=f"{self.get_name()}: {module_name(m.node_id)}",
                    message=state + (": " + ", ".join(codes) if codes else ""),
                    hardware_id=f"can node {m.node_id}",
                    values=[
                        KeyValue(key="state", value=state),
                        KeyValue(key="fault_bits", value=str(int(m.faults))),
                        KeyValue(key="heartbeat_age_s", value=f"{m.heartbeat_age:.3f}"),
                        KeyValue(key="feedback_age_s", value=f"{m.feedback_age:.3f}"),
                        KeyValue(key="garbled", value=str(m.garbled)),
                        KeyValue(key="sequence_errors", value=str(m.sequence_errors)),
                        KeyValue(key="position", value=f"{m.position:.6f}"),
                        KeyValue(key="velocity", value=f"{m.velocity:.6f}"),
                    ],
                )
            )
        return out


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``geotruss-hw-bridge-node``."""
    rclpy.init(args=list(args) if args is not None else None)
    node: HwBridgeNode | None = None
    code = 0
    try:
        node = HwBridgeNode()
        if node.start_error is not None:
            print(f"{NODE_NAME}: {node.start_error}", file=sys.stderr)
            code = 1
        else:
            try:
                rclpy.spin(node)
            except (KeyboardInterrupt, ExternalShutdownException):
                raise
            except Exception:
                # a timer that publishes while SIGINT takes the context down raises
                # ("publisher's context is invalid"): that is the shutdown, not an error
                if not shutting_down(node.context):
                    raise
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ParamError, ConfigError) as err:
        print(f"{NODE_NAME}: bad parameter: {err}", file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            node.shutdown_hardware()
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
