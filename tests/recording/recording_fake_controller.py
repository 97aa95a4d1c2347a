"""Fake controller (subprocess helper): one ActuatorCommand per received TrussState.

The command carries the state's stamp and ``recording_publisher.command_for_stamp`` of it, so it
equals what the test publisher recorded for that cycle (replay comparison test).
"""

from __future__ import annotations

import os
import signal
import sys

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from recording_publisher import command_for_stamp

from geotruss_msgs.msg import ActuatorCommand, TrussState


def main() -> int:
    # Our own SIGINT/SIGTERM handling instead of rclpy's: a flag polled between short spins.
    # With rclpy.spin and rclpy's handler, a SIGINT during the replay's burst of messages was,
    # rarely, never acted on (the process printed nothing more and had to be killed).
    stop = False

    def on_signal(_sig: int, _frame: object) -> None:
        nonlocal stop
        stop = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("fake_controller")
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(ActuatorCommand, "actuator_command", qos)
    received = 0

    def on_state(msg: TrussState) -> None:
        nonlocal received
        received += 1
        cmd = ActuatorCommand()
        cmd.header.stamp = msg.header.stamp
        t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        cmd.member_rates, cmd.wheel_speeds = command_for_stamp(t)
        pub.publish(cmd)

    node.create_subscription(TrussState, "truss_state", on_state, qos)
    print("ready", flush=True)
    try:
        while not stop:
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        print(f"received {received}", flush=True)
    # A test helper: its count is out, so leave without the middleware teardown (destroy_node /
    # shutdown), which is not what the test is about and only adds time on a loaded machine.
    os._exit(0)


if __name__ == "__main__":
    sys.exit(main())  # main() leaves through os._exit
