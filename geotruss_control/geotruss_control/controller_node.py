"""Controller node: /truss_state + /step_plan in, /actuator_command + /controller_status out.

A thin rclpy wrapper around :class:`geotruss_control.controller_core.ControllerCore`:

- a timer at ``rate_hz`` on the node clock (ROS time: it follows /clock under use_sim_time)
  runs one control cycle and publishes one ActuatorCommand and one ControllerStatus;
- ``truss_state`` (TrussState, reliable, depth 10) feeds the watchdog with its receive time on
  the node clock; a state older than ``watchdog_periods`` periods stops every actuator
  (``stop`` = true, FAULT_STALE_STATE) until fresh state arrives;
- ``step_plan`` (StepPlan, transient-local, reliable, depth 1, as the planner publishes it):
  a plan that does not convert or validate is rejected with the reason logged; the last good
  plan stays in use and the status reports FAULT_BAD_PLAN;
- parameters from ``config/controller.yaml`` (:data:`geotruss_control.config.SCHEMA`), checked at
  start-up and on every set (wrong type or range rejected with the reason); ``controller``
  (pg | ps | rf) switches the formulation at run time.

Message <-> core conversions are :mod:`geotruss_rclpy.msg_conversions`.  The node is spun by
:func:`geotruss_rclpy.spin_wait.spin`: state, /clock and the control timer from a direct
wait (:meth:`ControllerNode.busy_entities`), parameters, services and plans through the executor
every 50 ms of wall time.

BLAS runs single-threaded (``OMP_NUM_THREADS`` = ``OPENBLAS_NUM_THREADS`` = 1, the process
defaults of the venv's start-up hook, :func:`geotruss_core.ros_environment.pth_line`; they must
be set before numpy loads): the cycle's matrices are at most 41 x 41, and an OpenBLAS worker
thread only spins, measured at 2 ms of CPU per cycle on the 2-core machine, taken from the
simulation it runs in lockstep with.
"""

from __future__ import annotations

import gc
import os
import sys
import time
from collections import deque
from typing import Any

import numpy as np
import rclpy
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from geotruss_core import ros_environment as rosenv
from geotruss_core.param_schema import ParamError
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

from .config import SCHEMA, ControllerConfig
from .controller_core import ControllerCore, CycleOutput, Fault, StatusSample
from .errors import ConfigError, ControlError, PlanError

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


class ControllerNode(Node):
    """The 50 Hz controller (see the module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("controller", **kwargs)
        values = declare_parameters(
            self, SCHEMA
        )  # raises ParamError with file, key and valid range
        try:
            self.config = ControllerConfig.from_values(values)
        except ConfigError as err:
            raise ParamError(str(err)) from err
        self.core = ControllerCore(self.config)
        self.add_on_set_parameters_callback(set_parameters_callback(SCHEMA, self._apply))
        self._cmd_pub = self.create_publisher(
            ActuatorCommand, "actuator_command", STREAM, event_callbacks=NO_EVENTS_PUB
        )
        self._status_pub = self.create_publisher(
            ControllerStatus, "controller_status", STREAM, event_callbacks=NO_EVENTS_PUB
        )
        # raw: the CDR bytes are read straight into a TrussStateSample (conversions.state_from_cdr)
        self._state_sub = self.create_subscription(
            TrussState,
            "truss_state",
            self._on_state,
            STREAM,
            event_callbacks=NO_EVENTS_SUB,
            raw=True,
        )
        self.create_subscription(StepPlanMsg, "step_plan", self._on_plan, LATCHED)
        self._timer = self.create_timer(self.config.dt, self._on_timer)  # node clock
        self._set_priority(self.config.sched_priority)
        self._last_fault = -1
        self._last_note = ""
        #: steady-clock time of every timer callback (period statistics), last 10 min at 50 Hz
        self.tick_times: deque[float] = deque(maxlen=30000)
        self.cycle_ms: deque[float] = deque(maxlen=30000)
        self.get_logger().info(
            f"controller '{self.config.controller}' at {self.config.rate_hz:g} Hz "
            f"({rosenv.describe()})"
        )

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

    # -- inputs -------------------------------------------------------------------------------

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_state(self, msg: TrussState | bytes) -> None:
        now = self._now()
        try:
            state = state_from_cdr(msg) if isinstance(msg, bytes) else state_from_msg(msg)
        except ConversionError as err:
            self.core.feed_bad_state(str(err), now)
            return
        self.core.feed_state(state, now)

    def _on_plan(self, msg: StepPlanMsg) -> None:
        try:
            plan = plan_from_msg(msg)
            self.core.set_plan(plan)
        except (ConversionError, PlanError) as err:
            self.core.reject_plan(f"plan rejected: {err}")
            kept = "keeping the previous plan" if self.core.plan is not None else "no plan"
            self.get_logger().error(f"plan rejected ({kept}): {err}")
            return
        self.get_logger().info(
            f"plan accepted: {plan.source_height:.3f} -> {plan.target_height:.3f} m, "
            f"{sum(len(p.knots) for p in plan.phases)} knots"
        )

    # -- the cycle ------------------------------------------------------------------------------

    def _on_timer(self) -> None:
        t0 = time.perf_counter()
        self.tick_times.append(time.monotonic())
        now = self._now()
        try:
            out = self.core.tick(now)
        except Exception as err:  # noqa: BLE001 - never leave the actuators running on a bug
            self.get_logger().error(f"control cycle failed: {err!r}")
            self._publish_stop(now)
            return
        self._publish(out)
        self.cycle_ms.append((time.perf_counter() - t0) * 1e3)
        self._log(out)

    def _publish(self, out: CycleOutput) -> None:
        cmd = command_to_msg(out.command)
        self._cmd_pub.publish(cmd)
        self._status_pub.publish(status_to_msg(out.status))

    def _publish_stop(self, now: float) -> None:
        msg = ActuatorCommand()
        msg.header.stamp = seconds_to_stamp(max(now, 0.0))
        msg.member_rates = np.zeros(21)
        msg.wheel_speeds = np.zeros(4)
        msg.stop = True
        self._cmd_pub.publish(msg)

    def _log(self, out: CycleOutput) -> None:
        code = out.status.fault_code
        if code != self._last_fault:
            text = out.status.fault_text
            if code == Fault.NONE:
                self.get_logger().info("controller running")
            else:
                self.get_logger().warning(f"{Fault(code).name}: {text}")
            self._last_fault = code
        note = out.reference.note if out.reference is not None else ""
        if note != self._last_note and not note.startswith(("settling", "reference waiting")):
            if note:
                self.get_logger().info(note)
            self._last_note = note

    def busy_entities(self) -> tuple[list[Any], list[Any]]:
        """The control path for :func:`geotruss_rclpy.spin_wait.spin`: /clock (under
        use_sim_time) and the state subscription, in the node's order, and the control timer.

        With rclpy's executor a cycle costs three wake-ups (state, /clock, then the timer the
        clock made ready), each rebuilding the wait set from the node's 20-odd entities: about
        half a millisecond of Python per cycle.  Waited on directly, the timer is checked right
        after the clock callback, and a cycle normally costs one wait.
        """
        hot = ("/clock", self._state_sub.topic_name)
        return [s for s in self.subscriptions if s.topic_name in hot], [self._timer]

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
    rclpy.init(args=args)
    node = None
    try:
        node = ControllerNode()
        gc.collect()
        gc.freeze()  # start-up objects (rclpy, numpy, proxsuite) never rescanned by the GC
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        spin_wait.spin(node, executor, node.busy_entities)
    except ParamError as err:
        print(f"geotruss-controller-node: {err}", flush=True)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            try:
                if rclpy.ok():
                    node._publish_stop(node._now())
            except Exception:  # noqa: BLE001 - best effort on the way out
                pass
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
