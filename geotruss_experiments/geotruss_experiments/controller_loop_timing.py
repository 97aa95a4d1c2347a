"""The controller node's 50 Hz loop, timed as its own process against a kinematic rig.

The node (``geotruss-controller-node``) runs on a reserved ROS domain (discovery LOCALHOST),
closed over :class:`~geotruss_control.kinematic_robot.KinematicStepTruss` by an in-process rig
that publishes /truss_state at 50 Hz and sends the ExecuteStep goal for the plan (a stored
plan only holds); periods are the differences of the command header stamps (ROS time at each
callback of the node's steady-clock timer).  rclpy and the messages are imported when the loop is
timed, so that the solve-time benchmark runs where ROS is not installed.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from geotruss_control.config import load_config
from geotruss_control.kinematic_robot import KinematicStepTruss
from geotruss_core.step_plan import StepPlan

from .benchmark_traversal import FREE

__all__ = ["loop_timing"]


def _pct(a: list[float] | np.ndarray, q: float) -> float:
    arr = np.asarray(a, dtype=float)
    return float(np.percentile(arr, q)) if arr.size else float("nan")


def loop_timing(
    plan: StepPlan, duration: float, config_path: Path, sched_priority: int | None = None
) -> dict[str, Any]:
    """Run the controller node for ``duration`` s against a 50 Hz kinematic rig."""
    try:
        import rclpy
        from rclpy.action import ActionClient
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        from geotruss_core import ros_environment as rosenv
        from geotruss_msgs.action import ExecuteStep
        from geotruss_msgs.msg import ActuatorCommand, ControllerStatus, TrussState
        from geotruss_msgs.msg import StepPlan as StepPlanMsg
        from geotruss_rclpy.msg_conversions import plan_to_msg, stamp_to_seconds, state_to_msg
    except ImportError as err:
        return {"skipped": f"ROS not available: {err}"}
    latched = QoSProfile(
        depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
    )
    exe = Path(sys.executable).with_name("geotruss-controller-node")
    if not exe.is_file():
        return {"skipped": f"{exe} not found (run scripts/setup.sh)"}
    cfg = load_config(config_path)
    with rosenv.reserve_domain_id() as dom, tempfile.TemporaryDirectory() as logdir:
        env = {**os.environ, **rosenv.ros_env(domain_id=dom), "ROS_LOG_DIR": logdir}
        cmd = [str(exe), "--ros-args", "--params-file", str(config_path)]
        if sched_priority is not None:
            cmd += ["-p", f"sched_priority:={sched_priority}"]
        proc = subprocess.Popen(
            cmd,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=dom)
        node = rclpy.create_node("control_benchmark_rig", context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        robot = KinematicStepTruss(plan.nominal.nodes, plan.target_height, plan.step_distance)
        stamps: list[float] = []
        arrivals: list[float] = []
        solve_ms: list[float] = []
        faults: dict[int, int] = {}
        last: dict[str, Any] = {"cmd": None, "status": None}

        def on_cmd(m: ActuatorCommand) -> None:
            stamps.append(stamp_to_seconds(m.header.stamp))
            arrivals.append(time.monotonic())
            last["cmd"] = m

        def on_status(m: ControllerStatus) -> None:
            last["status"] = m
            faults[int(m.fault_code)] = faults.get(int(m.fault_code), 0) + 1
            if m.fault_code == 0 and m.qp_solve_ms > 0.0:
                solve_ms.append(float(m.qp_solve_ms))

        node.create_subscription(ActuatorCommand, "actuator_command", on_cmd, 10)
        node.create_subscription(ControllerStatus, "controller_status", on_status, 10)
        plan_pub = node.create_publisher(StepPlanMsg, "step_plan", latched)
        state_pub = node.create_publisher(TrussState, "truss_state", 10)
        period = cfg.dt

        def tick() -> None:
            m = last["cmd"]
            if m is not None and not m.stop:  # unilateral contacts: any wheel may lift off
                robot.step_command(np.r_[m.member_rates, m.wheel_speeds], period, FREE)
            msg = state_to_msg(robot.state())
            msg.header.stamp = node.get_clock().now().to_msg()
            state_pub.publish(msg)

        node.create_timer(period, tick)
        plan_pub.publish(plan_to_msg(plan))
        # a stored plan only holds: the loop is timed while an ExecuteStep goal executes it
        execute = ActionClient(node, ExecuteStep, "execute_step")
        try:
            t_end = time.monotonic() + 30.0
            while time.monotonic() < t_end and not (
                last["status"] is not None and last["status"].fault_code == 0
            ):
                ex.spin_once(timeout_sec=0.01)
            if execute.wait_for_server(timeout_sec=10.0):
                goal = execute.send_goal_async(ExecuteStep.Goal(target_height=plan.target_height))
                t_end = time.monotonic() + 10.0
                while time.monotonic() < t_end and not goal.done():
                    ex.spin_once(timeout_sec=0.01)
            t_end = time.monotonic() + 10.0
            while time.monotonic() < t_end and not (
                last["cmd"] is not None and not last["cmd"].stop
            ):
                ex.spin_once(timeout_sec=0.01)
            ex.spin_once(timeout_sec=0.1)
            stamps.clear()
            arrivals.clear()
            solve_ms.clear()
            faults.clear()
            t_end = time.monotonic() + duration
            while time.monotonic() < t_end:
                ex.spin_once(timeout_sec=0.005)
        finally:
            execute.destroy()
            node.destroy_node()
            rclpy.try_shutdown(context=ctx)
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
                try:
                    proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
    if len(stamps) < 10:
        return {"skipped": "the node published no commands"}
    p = np.diff(np.asarray(stamps)) * 1e3
    dev = np.abs(p - period * 1e3)
    a = np.diff(np.asarray(arrivals)) * 1e3
    st = last["status"]
    return {
        "duration_s": duration,
        "periods": int(p.size),
        "mean_ms": float(p.mean()),
        "sd_ms": float(p.std()),
        "min_ms": float(p.min()),
        "max_ms": float(p.max()),
        "p99_abs_dev_ms": _pct(dev, 99),
        "p999_abs_dev_ms": _pct(dev, 99.9),
        "over_5ms": int(np.sum(dev > 5.0)),
        "arrival_sd_ms": float(a.std()),
        "arrival_p99_abs_dev_ms": _pct(np.abs(a - period * 1e3), 99),
        "node_solve_ms_median": _pct(solve_ms, 50),
        "node_solve_ms_p99": _pct(solve_ms, 99),
        "fault_counts": {str(k): v for k, v in sorted(faults.items())},
        "final_plan_phase": int(st.plan_phase) if st is not None else -1,
        "final_progress": float(st.progress) if st is not None else float("nan"),
    }
