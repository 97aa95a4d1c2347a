"""Fake controller (subprocess helper): one ActuatorCommand per received TrussState.

The command carries the state's stamp and ``recording_publisher.command_for_stamp`` of it, so it
equals what the test publisher recorded for that cycle (replay comparison test).
"""

from __future__ import annotations

import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import QoSProfile, ReliabilityPolicy
from recording_publisher import command_for_stamp

from geotruss_msgs.msg import ActuatorCommand, TrussState


def main() -> int:
    rclpy.init()
    node = rclpy.create_node("fake_controller")
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(ActuatorCommand, "/actuator_command", qos)
    received = 0

    def on_state(msg: TrussState) -> None:
        nonlocal received
        received += 1
        cmd = ActuatorCommand()
        cmd.header.stamp = msg.header.stamp
        t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        cmd.member_rates, cmd.wheel_speeds = command_for_stamp(t)
        pub.publish(cmd)

    node.create_subscription(TrussState, "/truss_state", on_state, qos)
    print("ready", flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        print(f"received {received}", flush=True)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
