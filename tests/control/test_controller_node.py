"""The controller node across processes: a stored plan holds until an ExecuteStep goal, then
commands, watchdog stop/resume, bad plan, parameters.

The node runs as its console script (a separate process); this test drives it from an rclpy
context of its own on a reserved ROS domain id, closing the loop with a kinematic robot.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from geotruss_control.config import default_config_path
from geotruss_control.kinematic_robot import (
    KinematicTruss,
    planner_knot_counts,
    synthetic_plan,
)
from geotruss_core import ros_environment as rosenv
from geotruss_msgs.action import ExecuteStep
from geotruss_msgs.msg import ActuatorCommand, ControllerStatus, TrussState
from geotruss_msgs.msg import StepPlan as StepPlanMsg
from geotruss_rclpy.msg_conversions import plan_to_msg, stamp_to_seconds, state_to_msg

LATCHED = QoSProfile(
    depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
)
PERIOD = 0.02


class Rig:
    """Test-side node: publishes plan and state, records commands and statuses."""

    def __init__(self, ctx, plan) -> None:
        self.node = rclpy.create_node("controller_test_rig", context=ctx)
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.node)
        self.plan_pub = self.node.create_publisher(StepPlanMsg, "step_plan", LATCHED)
        self.state_pub = self.node.create_publisher(TrussState, "truss_state", 10)
        self.cmds: list[tuple[float, ActuatorCommand]] = []
        self.status: list[ControllerStatus] = []
        self.node.create_subscription(
            ActuatorCommand,
            "actuator_command",
            lambda m: self.cmds.append((time.monotonic(), m)),
            10,
        )
        self.node.create_subscription(ControllerStatus, "controller_status", self.status.append, 10)
        self.robot = KinematicTruss(plan.nominal.nodes, plan.nominal.lengths)
        self.publishing = True
        self.last_state_stamp = 0.0
        self.node.create_timer(PERIOD, self._tick)
        self.param_cli = self.node.create_client(SetParameters, "controller/set_parameters")
        self.execute = ActionClient(self.node, ExecuteStep, "execute_step")

    def send_goal(self, target_height: float = 0.0):
        """Send an ExecuteStep goal; returns the accepted goal handle."""
        assert self.execute.wait_for_server(timeout_sec=10.0), "no execute_step action server"
        fut = self.execute.send_goal_async(ExecuteStep.Goal(target_height=target_height))
        assert self.wait_for(fut.done, 10.0), "goal not answered"
        handle = fut.result()
        assert handle.accepted
        return handle

    def _tick(self) -> None:
        if self.cmds and not self.cmds[-1][1].stop:
            m = self.cmds[-1][1]
            self.robot.step(np.r_[m.member_rates, m.wheel_speeds], PERIOD)
        if not self.publishing:
            return
        now = self.node.get_clock().now()
        msg = state_to_msg(self.robot.state())
        msg.header.stamp = now.to_msg()
        self.state_pub.publish(msg)
        self.last_state_stamp = now.nanoseconds * 1e-9

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.005)

    def wait_for(self, cond, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.005)
            if cond():
                return True
        return False

    def set_param(self, name: str, value: ParameterValue):
        assert self.param_cli.wait_for_service(timeout_sec=10.0)
        fut = self.param_cli.call_async(
            SetParameters.Request(parameters=[Parameter(name=name, value=value)])
        )
        assert self.wait_for(fut.done, 10.0)
        return fut.result().results[0]


@pytest.mark.timeout(120)
def test_controller_node(tmp_path: Path) -> None:
    plan = synthetic_plan(seed=0, knots_per_phase=planner_knot_counts(), planner_surfaces=True)
    with rosenv.reserve_domain_id() as dom:
        env = {
            **os.environ,
            **rosenv.ros_env(domain_id=dom),
            "OMP_NUM_THREADS": "1",
            "ROS_LOG_DIR": str(tmp_path / "log"),
        }
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        exe = Path(sys.executable).with_name("geotruss-controller-node")
        proc = subprocess.Popen(
            [str(exe), "--ros-args", "--params-file", str(default_config_path())],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=dom)
        rig = None
        try:
            rig = Rig(ctx, plan)
            # before any plan: actuators stopped, NO_PLAN (or STALE until state arrives)
            assert rig.wait_for(lambda: len(rig.status) > 3, 30.0), "controller never spoke"
            assert rig.cmds[-1][1].stop and rig.status[-1].fault_code in (1, 2)
            rig.plan_pub.publish(plan_to_msg(plan))
            # a stored plan holds: FAULT_NONE, "holding: plan stored ...", stop every cycle
            assert rig.wait_for(lambda: rig.status and rig.status[-1].fault_code == 0, 10.0), (
                rig.status[-1].fault_text
            )
            n0 = len(rig.cmds)
            rig.spin(0.5)
            assert "plan stored" in rig.status[-1].note, rig.status[-1].note
            assert all(m.stop and not np.any(m.member_rates) for _, m in rig.cmds[n0:])
            # a goal for another height is aborted with the reason; the robot keeps holding
            bad_goal = rig.send_goal(target_height=plan.target_height + 0.05)
            res = bad_goal.get_result_async()
            assert rig.wait_for(res.done, 10.0)
            assert res.result().result.outcome == ExecuteStep.Result.OUTCOME_ABORTED
            assert "the stored plan is for H" in res.result().result.message
            assert rig.cmds[-1][1].stop
            goal = rig.send_goal(target_height=plan.target_height)
            assert goal.accepted
            assert rig.wait_for(lambda: not rig.cmds[-1][1].stop, 10.0)
            rig.spin(1.5)
            running = [m for _, m in rig.cmds[-40:]]
            faults = {(st.fault_code, st.fault_text) for st in rig.status[-40:]}
            # a stop here can only be the watchdog (the rig starved of CPU on a loaded machine)
            assert all(code in (0, 1) for code, _ in faults), faults
            # hold/wait reasons travel in note; fault_text stays empty without a fault
            assert all(st.fault_text == "" for st in rig.status[-40:] if st.fault_code == 0)
            assert all(isinstance(st.note, str) for st in rig.status[-40:])
            assert sum(m.stop for m in running) <= 10, faults
            assert any(np.any(np.asarray(m.member_rates) != 0.0) for m in running)
            assert all(np.max(np.abs(m.member_rates)) <= 0.0065 + 1e-12 for m in running)
            assert rig.status[-1].controller == "pg" and rig.status[-1].plan_phase <= 5

            # watchdog: stop publishing state
            rig.publishing = False
            last = rig.last_state_stamp
            n0 = len(rig.cmds)
            assert rig.wait_for(lambda: any(m.stop for _, m in rig.cmds[n0:]), 2.0)
            first_stop = next(m for _, m in rig.cmds[n0:] if m.stop)
            delay = stamp_to_seconds(first_stop.header.stamp) - last
            assert not np.any(np.asarray(first_stop.member_rates))
            t_stop = stamp_to_seconds(first_stop.header.stamp)

            def same_cycle() -> list[ControllerStatus]:
                return [st for st in rig.status if stamp_to_seconds(st.header.stamp) == t_stop]

            assert rig.wait_for(lambda: bool(same_cycle()), 2.0)
            st = same_cycle()[0]
            assert st.fault_code == 1, st.fault_text
            assert st.note == ""  # no reference while stopped by the watchdog
            # in the node's own clock: the stopping cycle sees the state just over 3 periods old,
            # i.e. it stopped within one period of the input becoming stale (the delay from the
            # rig's publish time adds DDS latency, large only on a loaded machine)
            # (the message rounds the age to whole milliseconds: 60.3 ms reads "60 ms")
            age_ms = float(st.fault_text.split("truss state is ")[1].split(" ms")[0])
            assert 3 * PERIOD * 1e3 - 0.5 <= age_ms <= 4 * PERIOD * 1e3 + 5.0, st.fault_text
            assert delay < 0.5, f"stopped {delay * 1e3:.0f} ms after the last published state"
            # resume on fresh state
            rig.publishing = True
            assert rig.wait_for(
                lambda: rig.status[-1].fault_code == 0 and not rig.cmds[-1][1].stop, 2.0
            )

            # a plan of the wrong shape is rejected, the previous one kept
            bad = plan_to_msg(plan)
            bad.phases[2].knot_progress = [0.5]  # 2 knots, 1 progress value
            rig.plan_pub.publish(bad)
            assert rig.wait_for(lambda: rig.status[-1].fault_code == 3, 3.0)
            assert "knot_progress" in rig.status[-1].fault_text
            rig.spin(0.3)
            assert not rig.cmds[-1][1].stop  # still tracking the previous plan

            # parameters: wrong type and out of range rejected with a reason, valid ones applied
            r = rig.set_param(
                "primitive_weight",
                ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=1),
            )
            assert not r.successful and r.reason
            r = rig.set_param(
                "member_rate_limit",
                ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=0.02),
            )
            assert not r.successful and "range" in r.reason
            r = rig.set_param(
                "controller", ParameterValue(type=ParameterType.PARAMETER_STRING, string_value="rf")
            )
            assert r.successful, r.reason
            assert rig.wait_for(lambda: rig.status[-1].controller == "rf", 2.0)
            assert proc.poll() is None, "controller node died"
        finally:
            if rig is not None:
                rig.node.destroy_node()
            rclpy.try_shutdown(context=ctx)
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
                try:
                    proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
            out = proc.stdout.read() if proc.stdout else ""
        assert proc.returncode in (0, -signal.SIGINT), out[-3000:]
        assert "plan rejected" in out


@pytest.mark.timeout(60)
def test_node_rejects_bad_parameter_file(tmp_path: Path) -> None:
    bad = tmp_path / "controller.yaml"
    bad.write_text("controller:\n  ros__parameters:\n    controller: mpc\n")
    with rosenv.reserve_domain_id() as dom:
        env = {**os.environ, **rosenv.ros_env(domain_id=dom), "ROS_LOG_DIR": str(tmp_path)}
        exe = Path(sys.executable).with_name("geotruss-controller-node")
        res = subprocess.run(
            [str(exe), "--ros-args", "--params-file", str(bad)],
            env=env,
            capture_output=True,
            text=True,
            timeout=50,
        )
    assert res.returncode == 2, res.stdout + res.stderr
    assert "'mpc' is not valid" in res.stdout and "controller.yaml" in res.stdout


@pytest.mark.timeout(90)
def test_node_follows_sim_time(tmp_path: Path) -> None:
    """With use_sim_time the 50 Hz timer runs on /clock: commands carry sim-time stamps 20 ms
    apart, none come while /clock is paused (and no stale fault fires meanwhile)."""
    from rosgraph_msgs.msg import Clock

    plan = synthetic_plan(seed=0, knots_per_phase=planner_knot_counts(), planner_surfaces=True)
    with rosenv.reserve_domain_id() as dom:
        env = {
            **os.environ,
            **rosenv.ros_env(domain_id=dom),
            "OMP_NUM_THREADS": "1",
            "ROS_LOG_DIR": str(tmp_path / "log"),
        }
        exe = Path(sys.executable).with_name("geotruss-controller-node")
        proc = subprocess.Popen(
            [
                str(exe),
                "--ros-args",
                "--params-file",
                str(default_config_path()),
                "-p",
                "use_sim_time:=true",
            ],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=dom)
        node = rclpy.create_node("sim_time_rig", context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        clock_pub = node.create_publisher(Clock, "/clock", 10)
        state_pub = node.create_publisher(TrussState, "truss_state", 10)
        plan_pub = node.create_publisher(StepPlanMsg, "step_plan", LATCHED)
        cmds: list[ActuatorCommand] = []
        stats: list[ControllerStatus] = []
        node.create_subscription(ActuatorCommand, "actuator_command", cmds.append, 10)
        node.create_subscription(ControllerStatus, "controller_status", stats.append, 10)
        robot = KinematicTruss(plan.nominal.nodes, plan.nominal.lengths)
        sim = {"t": 1000.0, "run": True}

        def step() -> None:  # 5 ms of sim time per 5 ms of wall time, state every 20 ms
            if not sim["run"]:
                return
            sim["t"] += 0.005
            sec = int(sim["t"])
            clock_pub.publish(
                Clock(
                    clock=rclpy.time.Time(
                        seconds=sec, nanoseconds=int(round((sim["t"] - sec) * 1e9))
                    ).to_msg()
                )
            )
            if int(round(sim["t"] * 1000)) % 20 == 0:
                msg = state_to_msg(robot.state())
                msg.header.stamp = rclpy.time.Time(
                    seconds=sec, nanoseconds=int(round((sim["t"] - sec) * 1e9))
                ).to_msg()
                state_pub.publish(msg)

        node.create_timer(0.005, step)

        def spin(seconds: float) -> None:
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                ex.spin_once(timeout_sec=0.002)

        try:
            plan_pub.publish(plan_to_msg(plan))
            end = time.monotonic() + 30.0
            while time.monotonic() < end and not any(s.fault_code == 0 for s in stats):
                ex.spin_once(timeout_sec=0.01)
            assert any(s.fault_code == 0 for s in stats), [s.fault_text for s in stats[-3:]]
            spin(1.0)
            stamps = np.array([stamp_to_seconds(c.header.stamp) for c in cmds[-30:]])
            assert np.all(stamps > 999.0)  # sim time, not wall time
            assert abs(float(np.median(np.diff(stamps))) - PERIOD) < 1e-6
            sim["run"] = False  # pause /clock for 0.5 s of wall time
            spin(0.1)
            n = len(cmds)
            spin(0.5)
            assert len(cmds) == n, "commands while /clock was paused"
            sim["run"] = True
            spin(0.5)
            assert len(cmds) > n
            assert all(s.fault_code == 0 for s in stats[-5:]), [s.fault_text for s in stats[-5:]]
        finally:
            node.destroy_node()
            rclpy.try_shutdown(context=ctx)
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
                try:
                    proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
