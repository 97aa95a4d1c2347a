"""Test node: answers every TrussState with one command (all wheels at ``--wheel-speed`` rad/s,
one member extending at ``--member-rate`` m/s) until it has answered ``--states`` states (or 90 s
of wall time passed), then prints one RESULT json line (states answered, their stamps in ns)
and exits."""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import rclpy

from geotruss_core.step_plan import ActuatorCommandSample
from geotruss_msgs.msg import ActuatorCommand, TrussState
from geotruss_rclpy.msg_conversions import command_to_msg, state_from_msg


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--states", type=int, default=150)
    ap.add_argument("--wheel-speed", type=float, default=1.0)
    ap.add_argument("--member-rate", type=float, default=0.005)
    args = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node("wheel_driver")
    pub = node.create_publisher(ActuatorCommand, "actuator_command", 10)
    rates = np.zeros(21)
    rates[13] = args.member_rate  # FT-ML
    answered = 0
    stamps_ns: list[int] = []

    def on_state(msg: TrussState) -> None:
        nonlocal answered
        s = state_from_msg(msg)
        wheels = np.full(4, args.wheel_speed)
        pub.publish(command_to_msg(ActuatorCommandSample(s.stamp, rates, wheels)))
        answered += 1
        stamps_ns.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)

    node.create_subscription(TrussState, "truss_state", on_state, 50)
    end = time.monotonic() + 90.0
    while time.monotonic() < end and answered < args.states:
        rclpy.spin_once(node, timeout_sec=0.05)
    print("RESULT " + json.dumps({"answered": answered, "stamps_ns": stamps_ns}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
