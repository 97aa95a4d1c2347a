"""Execute, don't auto-run: the controller process against the real hardware bridge node.

The controller runs as its console script (its own process); the test process hosts the
hw_bridge lifecycle node (``emulate: true``: 25 emulated modules on a virtual CAN bus), a
kinematic robot that publishes ``truss_state`` and integrates the commands that reached the
bridge, and the plan publisher (transient-local, reliable, depth 1: what the planner publishes).
The bridge's own state goes to ``bridge_truss_state`` so that the controller tracks the
kinematic robot.  What "reaches the bridge" is every command the bridge's
:meth:`~geotruss_hw.bridge.HardwareBridge.set_command` received, with its receive time.

In order (one controller process, restarted once):
1. with a plan stored and no goal, only stop commands reach the bridge for 10 s; after a
   controller restart (the latched plan arrives again), the same for 10 s;
2. a goal moves the robot; a cancel mid-climb: member rates and wheel speeds are zero within
   one control period, and the robot holds;
3. SIGTERM to the controller while it executes: the bridge receives an explicit stop before its
   command watchdog (command_timeout_periods = 3 periods) would fire.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rclpy
from rclpy.action import ActionClient
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from geotruss_control.config import default_config_path
from geotruss_control.kinematic_robot import KinematicTruss, planner_knot_counts, synthetic_plan
from geotruss_core import ros_environment as rosenv
from geotruss_hw.bridge_node import HwBridgeNode
from geotruss_hw.bridge_values import ModuleSetpoints
from geotruss_hw.protocol import MODULE_NODE_IDS
from geotruss_msgs.action import ExecuteStep
from geotruss_msgs.msg import ActuatorCommand, ControllerStatus, TrussState
from geotruss_msgs.msg import StepPlan as StepPlanMsg
from geotruss_rclpy.msg_conversions import plan_to_msg, stamp_to_seconds, state_to_msg

PERIOD = 0.02
HOLD_S = 10.0
#: Commands that must reach the bridge in HOLD_S (50 per second unloaded; on the shared 2-core
#: machine, under a load of 10+, the controller and this process manage a few per second).
MIN_COMMANDS = 25
HOLD_MAX_S = 60.0
LATCHED = QoSProfile(
    depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
)


def record(name: str, values: dict[str, Any]) -> None:
    """Add measured values to the JSON file named by GEOTRUSS_MEASURE_OUT (if set)."""
    out = os.environ.get("GEOTRUSS_MEASURE_OUT")
    if not out:
        return
    path = Path(out)
    data = json.loads(path.read_text()) if path.is_file() else {}
    data[name] = {**values, "loadavg_1min": os.getloadavg()[0]}
    path.write_text(json.dumps(data, indent=2) + "\n")


def is_hold(cmd: ModuleSetpoints) -> bool:
    return bool(cmd.stop) and not np.any(cmd.member_rates) and not np.any(cmd.wheel_speeds)


def is_zero(cmd: ModuleSetpoints) -> bool:
    return not np.any(cmd.member_rates) and not np.any(cmd.wheel_speeds)


class Rig:
    """Bridge node + kinematic robot + plan publisher in one Context; the controller process."""

    def __init__(self, domain_id: int, tmp: Path) -> None:
        self.domain_id, self.tmp = domain_id, tmp
        self.plan = synthetic_plan(
            seed=0, knots_per_phase=planner_knot_counts(), planner_surfaces=True
        )
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        params = {
            "interface": "virtual",
            "channel": f"exec-{uuid.uuid4().hex}",
            "emulate": True,
            "heartbeat_timeout_periods": 25,
            "feedback_timeout_periods": 25,
        }
        self.bridge = HwBridgeNode(
            context=self.ctx,
            parameter_overrides=[Parameter(k, value=v) for k, v in params.items()],
            cli_args=["--ros-args", "-r", "/truss_state:=/bridge_truss_state"],
        )
        assert self.bridge.bridge is not None, self.bridge.start_error
        #: (monotonic receive time, command) of everything that reached the bridge
        self.received: list[tuple[float, ModuleSetpoints]] = []
        hw = self.bridge.bridge
        set_command = hw.set_command

        def recording_set_command(cmd: ModuleSetpoints, now: float) -> ModuleSetpoints:
            self.received.append((time.monotonic(), cmd))
            return set_command(cmd, now)

        hw.set_command = recording_set_command  # type: ignore[method-assign]
        self.node = Node("execute_test", context=self.ctx)
        self.plan_pub = self.node.create_publisher(StepPlanMsg, "step_plan", LATCHED)
        self.state_pub = self.node.create_publisher(TrussState, "truss_state", 10)
        self.status: list[ControllerStatus] = []
        self.node.create_subscription(ControllerStatus, "controller_status", self.status.append, 50)
        #: (controller's stamp [s, ROS time], command) of every command the controller published
        self.stamped: list[tuple[float, ActuatorCommand]] = []
        self.node.create_subscription(
            ActuatorCommand,
            "actuator_command",
            lambda m: self.stamped.append((stamp_to_seconds(m.header.stamp), m)),
            500,
        )
        self.execute = ActionClient(self.node, ExecuteStep, "execute_step")
        self.robot = KinematicTruss(self.plan.nominal.nodes, self.plan.nominal.lengths)
        self.node.create_timer(PERIOD, self._tick)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.bridge)
        self.executor.add_node(self.node)
        self.proc: subprocess.Popen[str] | None = None
        self.logs: list[str] = []

    def _tick(self) -> None:
        if self.received and not self.received[-1][1].stop:
            c = self.received[-1][1]
            self.robot.step(np.r_[c.member_rates, c.wheel_speeds], PERIOD)
        msg = state_to_msg(self.robot.state())
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.state_pub.publish(msg)

    # -- the controller process -----------------------------------------------------------------

    def start_controller(self) -> None:
        env = {
            **os.environ,
            **rosenv.ros_env(domain_id=self.domain_id),
            "ROS_LOG_DIR": str(self.tmp / "log"),
        }
        exe = Path(sys.executable).with_name("geotruss-controller-node")
        self.proc = subprocess.Popen(
            [str(exe), "--ros-args", "--params-file", str(default_config_path())],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )

    def stop_controller(self, sig: int = signal.SIGTERM) -> int:
        assert self.proc is not None
        self.proc.send_signal(sig)
        try:
            out, _ = self.proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out, _ = self.proc.communicate()
        self.logs.append(out)
        return int(self.proc.returncode)

    # -- spinning -------------------------------------------------------------------------------

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.002)

    def wait_for(self, cond: Any, timeout: float, what: str) -> None:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.002)
            if cond():
                return
        raise AssertionError(f"{what}: not within {timeout} s")

    def wait_plan_stored(self) -> None:
        """The controller speaks, and its status says the plan is stored (it holds)."""
        n = len(self.status)
        self.wait_for(
            lambda: any("plan stored" in s.note for s in self.status[n:]),
            60.0,
            "controller status 'holding: plan stored'",
        )

    def send_goal(self) -> Any:
        assert self.execute.wait_for_server(timeout_sec=20.0), "no execute_step action server"
        fut = self.execute.send_goal_async(ExecuteStep.Goal(target_height=0.0))
        self.wait_for(fut.done, 10.0, "goal response")
        handle = fut.result()
        assert handle.accepted
        return handle

    def wait_moving(self) -> None:
        self.wait_for(
            lambda: bool(self.received) and not is_zero(self.received[-1][1]),
            20.0,
            "a non-zero command at the bridge after the goal",
        )
        self.spin(1.0)  # mid-climb: a second of tracking
        recent = [c for t, c in self.received if t > time.monotonic() - 0.5]
        assert sum(not c.stop for c in recent) >= len(recent) // 2, "not tracking the plan"

    def close(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.stop_controller(signal.SIGKILL)
        self.bridge.shutdown_hardware()
        self.executor.shutdown()
        self.execute.destroy()
        self.bridge.destroy_node()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)


@pytest.fixture(scope="module")
def rig(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Rig]:
    with rosenv.reserve_domain_id() as dom:
        r = Rig(dom, tmp_path_factory.mktemp("execute"))
        r.plan_pub.publish(plan_to_msg(r.plan))
        r.start_controller()
        try:
            yield r
        finally:
            r.close()


def _hold_window(rig: Rig, seconds: float) -> list[tuple[float, ModuleSetpoints]]:
    """Every command that reached the bridge in ``seconds`` of wall time, extended (to at most
    HOLD_MAX_S) until MIN_COMMANDS arrived: a CPU-starved window proves nothing."""
    t0 = time.monotonic()
    rig.spin(seconds)
    window = [(t, c) for t, c in rig.received if t >= t0]
    while len(window) < MIN_COMMANDS and time.monotonic() - t0 < HOLD_MAX_S:
        rig.spin(1.0)
        window = [(t, c) for t, c in rig.received if t >= t0]
    return window


@pytest.mark.timeout(300)
def test_stored_plan_holds_without_goal_and_after_restart(rig: Rig) -> None:
    rig.wait_plan_stored()
    window = _hold_window(rig, HOLD_S)
    # commands kept coming (the bridge's watchdog is not what holds the robot)
    assert len(window) >= MIN_COMMANDS, len(window)
    moving = [c for _, c in window if not is_hold(c)]
    assert not moving, f"{len(moving)} commands other than hold reached the bridge"
    emu = rig.bridge.emulator
    assert emu is not None and not any(emu.moving(n) for n in MODULE_NODE_IDS)

    # a controller restart: the latched plan arrives again, and is only stored
    assert rig.stop_controller(signal.SIGTERM) == 0, rig.logs[-1][-3000:]
    rig.start_controller()
    rig.wait_plan_stored()
    window = _hold_window(rig, HOLD_S)
    assert len(window) >= MIN_COMMANDS, len(window)
    moving = [c for _, c in window if not is_hold(c)]
    assert not moving, f"after the restart, {len(moving)} commands other than hold"
    print(f"hold: {len(window)} commands in {HOLD_S:.0f} s after the restart, all stop")
    record("hold", {"commands_after_restart": len(window), "non_hold": len(moving)})


@pytest.mark.timeout(120)
def test_cancel_mid_climb_stops_within_one_period(rig: Rig) -> None:
    rig.wait_plan_stored()
    goal = rig.send_goal()
    rig.wait_moving()
    rig.wait_for(lambda: not is_zero(rig.received[-1][1]), 10.0, "moving just before the cancel")
    t_cancel = time.monotonic()
    t_cancel_ros = rig.node.get_clock().now().nanoseconds * 1e-9
    cancel = goal.cancel_goal_async()
    rig.wait_for(
        lambda: any(t > t_cancel_ros and is_zero(c) for t, c in rig.stamped),
        30.0,  # generous: on the loaded machine this process can be starved for seconds
        "a zero command stamped after the cancel",
    )
    rig.wait_for(cancel.done, 30.0, "cancel response")
    result = goal.get_result_async()
    rig.wait_for(result.done, 30.0, "goal result")
    res = result.result().result
    assert res.outcome == ExecuteStep.Result.OUTCOME_CANCELED, res.message
    assert not res.success and res.cycles > 0
    t_hold = time.monotonic()
    rig.spin(1.0)
    # in the controller's stamps (ROS time, the same system clock as t_cancel_ros): the first
    # zero command after the cancel, the moving ones before it, none after it
    t_zero = min(t for t, c in rig.stamped if t > t_cancel_ros and is_zero(c))
    moving_between = sum(not is_zero(c) for t, c in rig.stamped if t_cancel_ros < t < t_zero)
    assert all(is_zero(c) and c.stop for t, c in rig.stamped if t >= t_zero)
    # at the bridge: holds only, and the modules stopped
    assert all(is_hold(c) for t, c in rig.received if t >= t_hold)
    emu = rig.bridge.emulator
    assert emu is not None and not any(emu.moving(n) for n in MODULE_NODE_IDS)
    t_zero_rx = next(t for t, c in rig.received if t > t_cancel and is_zero(c))
    print(
        f"cancel -> first zero command: stamped {(t_zero - t_cancel_ros) * 1e3:.1f} ms after "
        f"the cancel was sent, {moving_between} moving command(s) stamped in between; taken by "
        f"the bridge {(t_zero_rx - t_cancel) * 1e3:.1f} ms after the cancel"
    )
    record(
        "cancel",
        {
            "first_zero_stamp_after_cancel_ms": (t_zero - t_cancel_ros) * 1e3,
            "moving_commands_stamped_after_cancel": moving_between,
            "zero_taken_by_bridge_after_cancel_ms": (t_zero_rx - t_cancel) * 1e3,
        },
    )
    # within one control period: at most the one cycle that ran before the controller took the
    # cancel moves (its executor serves the action every 10 ms and first after a stall)
    assert moving_between <= 1, f"{moving_between} moving commands after the cancel"


@pytest.mark.timeout(120)
def test_sigterm_sends_explicit_stop_before_bridge_watchdog(rig: Rig) -> None:
    rig.wait_plan_stored()
    rig.send_goal()
    rig.wait_moving()
    hw = rig.bridge.bridge
    assert hw is not None
    t_sig = time.monotonic()
    t_sig_ros = rig.node.get_clock().now().nanoseconds * 1e-9
    assert rig.proc is not None
    rig.proc.send_signal(signal.SIGTERM)
    rig.wait_for(lambda: rig.proc.poll() is not None, 20.0, "controller exit")
    rig.spin(0.3)  # the bridge's watchdog fires after the last command
    out = rig.proc.stdout.read() if rig.proc.stdout else ""
    assert rig.proc.returncode == 0, out[-3000:]
    assert "explicit stop sent" in out
    after = [(t, c) for t, c in rig.received if t >= t_sig]
    assert after, "nothing reached the bridge after SIGTERM"
    t_last, last = after[-1]
    assert last.stop and is_zero(last), "the last command to reach the bridge is not a stop"
    # in the controller's stamps: at most the one cycle that ran before the signal was taken
    moving = sum(not c.stop for t, c in rig.stamped if t > t_sig_ros)
    assert moving <= 1, f"{moving} moving commands stamped after SIGTERM"
    # the bridge's watchdog: > command_timeout_periods periods between two commands it took
    timeout = hw.config.command_timeout_periods * hw.config.period
    t_prev = max(t for t, c in rig.received if t < t_last)
    margin = t_prev + timeout - t_last
    # the controller's side: its stop and the command before it, in its own stamps
    stamps = [t for t, _ in rig.stamped]
    t_stop = max(stamps)
    prev = max(t for t in stamps if t < t_stop)
    ordinary = np.diff([t for t in stamps if t_sig_ros - 2.0 < t < t_stop])
    worst = float(ordinary.max()) if ordinary.size else 0.0
    print(
        f"SIGTERM -> explicit stop taken by the bridge {(t_last - t_sig) * 1e3:.1f} ms after "
        f"the signal, {margin * 1e3:.1f} ms before its watchdog would fire; the controller "
        f"stamped it {(t_stop - prev) * 1e3:.1f} ms after its previous command (largest gap "
        f"between two commands in the 2 s before: {worst * 1e3:.1f} ms)"
    )
    record(
        "sigterm",
        {
            "stop_taken_by_bridge_after_signal_ms": (t_last - t_sig) * 1e3,
            "margin_to_bridge_watchdog_ms": margin * 1e3,
            "bridge_watchdog_ms": timeout * 1e3,
            "stop_stamp_after_previous_command_ms": (t_stop - prev) * 1e3,
            "largest_ordinary_gap_ms": worst * 1e3,
        },
    )
    assert margin > 0.0, f"stop taken {-margin * 1e3:.1f} ms after the watchdog deadline"
    # the controller sent it no later than its ordinary next command would have gone
    assert t_stop - prev <= max(timeout, worst)
