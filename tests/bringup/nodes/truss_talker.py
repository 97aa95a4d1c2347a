#!/usr/bin/env python3
"""Infra test node: publishes geotruss_msgs/TrussState; can crash, spawn a child or be stubborn."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from schemas import TALKER

from geotruss_core.param_schema import ParamError
from geotruss_rclpy.node_parameters import declare_parameters


def fill(msg, nonce: str, seq: int) -> None:
    msg.header.frame_id = nonce
    for i, p in enumerate(msg.nodes):
        p.x, p.y, p.z = 0.1 * i, -0.1 * i, 0.25 + 0.01 * seq
    msg.lengths = [0.5 + 0.001 * i for i in range(21)]
    msg.rates = [0.0] * 21
    msg.forces = [-10.0 * i for i in range(21)]
    msg.wheel_speeds = [1.0, 1.0, 2.0, 2.0]
    msg.wheel_contact = [True, True, False, True]
    msg.wheel_surface = [1, 1, 0, 2]
    msg.wheel_normal_forces = [30.0, 31.0, 0.0, 29.0]
    msg.axle_loads = [61.0, 29.0]
    msg.phase = msg.PHASE_FRONT_WALL


def main() -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from geotruss_msgs.msg import TrussState

    rclpy.init()
    node = None
    child = None
    try:
        node = rclpy.create_node("talker")
        p = declare_parameters(node, TALKER)
        if p["stubborn"]:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
        if p["spawn_child"]:
            child = subprocess.Popen(["sleep", "300"])
            print(f"talker: child pid {child.pid}", flush=True)
        pub = node.create_publisher(TrussState, p["topic"], 10)
        start = time.monotonic()
        seq = 0

        def tick() -> None:
            nonlocal seq
            if p["die_after_s"] > 0 and time.monotonic() - start > p["die_after_s"]:
                print(f"talker: crashing with exit code {p['exit_code']}", flush=True)
                os._exit(p["exit_code"])
            msg = TrussState()
            fill(msg, p["nonce"], seq)
            msg.header.stamp = node.get_clock().now().to_msg()
            pub.publish(msg)
            seq += 1

        node.create_timer(1.0 / p["rate_hz"], tick)
        print(f"talker: ready pid {os.getpid()}", flush=True)
        rclpy.spin(node)
    except ParamError as exc:
        print(f"talker: parameter error: {exc}", file=sys.stderr, flush=True)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    print("talker: clean shutdown", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
