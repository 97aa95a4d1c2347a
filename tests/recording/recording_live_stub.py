"""Stand-in robot for the live-view test: publishes TrussState at 50 Hz (the nominal truss, member
j carrying a force of 2 j - 20 N, wheel loads 10/20/30/40 N, phase FRONT_WALL), a latched
StepPlan (a 0.12 m step at x = 0.9 m) and a ControllerStatus, on relative names, until SIGINT.

    python recording_live_stub.py --ros-args -r __ns:=/robot_live
"""

from __future__ import annotations

import sys

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from geotruss_core.step_plan import TrussStateSample
from geotruss_core.truss.geometry import MEMBERS, nominal_nodes
from geotruss_msgs.msg import ControllerStatus, StepPlan, TrussState
from geotruss_rclpy.msg_conversions import state_to_msg

FORCES = 2.0 * np.arange(21) - 20.0
WHEEL_LOADS = np.array([10.0, 20.0, 30.0, 40.0])
STEP_HEIGHT, STEP_X = 0.12, 0.9


def main() -> int:
    rclpy.init(args=sys.argv)
    node = rclpy.create_node("live_stub")
    p = nominal_nodes()
    lengths = np.linalg.norm(p[MEMBERS[:, 0]] - p[MEMBERS[:, 1]], axis=1)
    state_pub = node.create_publisher(TrussState, "truss_state", 10)
    status_pub = node.create_publisher(ControllerStatus, "controller_status", 10)
    latched = QoSProfile(
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    plan_pub = node.create_publisher(StepPlan, "step_plan", latched)
    plan = StepPlan()
    plan.target_height, plan.step_distance = STEP_HEIGHT, STEP_X
    plan_pub.publish(plan)
    tick = [0]

    def publish() -> None:
        tick[0] += 1
        t = 0.02 * tick[0]
        s = TrussStateSample(
            stamp=t,
            nodes=p,
            lengths=lengths,
            forces=FORCES,
            wheel_contact=np.ones(4, dtype=bool),
            wheel_surface=np.array([2, 2, 1, 1], dtype=np.uint8),
            wheel_normal_forces=WHEEL_LOADS,
            axle_loads=np.array([WHEEL_LOADS[:2].sum(), WHEEL_LOADS[2:].sum()]),
            phase=1,
        )
        state_pub.publish(state_to_msg(s))
        status = ControllerStatus(controller="pg", contact_phase=1, plan_phase=1, progress=0.5)
        status.header.stamp = state_to_msg(s).header.stamp
        status_pub.publish(status)

    node.create_timer(0.02, publish)
    print("stub publishing", flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
