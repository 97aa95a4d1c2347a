#!/usr/bin/env python3
"""Infra test node: subscribes to geotruss_msgs/TrussState and checks what arrives."""

import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from schemas import LISTENER

from geotruss_core.param_schema import ParamError
from geotruss_rclpy.node_parameters import declare_parameters


def check(msg) -> str | None:
    """Return what is wrong with a message from truss_talker.py, or None."""
    if len(msg.nodes) != 9 or len(msg.lengths) != 21 or len(msg.wheel_speeds) != 4:
        return "wrong array sizes"
    if not math.isclose(msg.lengths[20], 0.52) or not math.isclose(msg.forces[3], -30.0):
        return f"wrong lengths/forces {msg.lengths[20]} {msg.forces[3]}"
    if list(msg.wheel_contact) != [True, True, False, True] or msg.phase != msg.PHASE_FRONT_WALL:
        return "wrong contact flags or phase"
    if not math.isclose(msg.nodes[8].x, 0.8) or list(msg.wheel_surface) != [1, 1, 0, 2]:
        return "wrong node positions or surfaces"
    return None


def main() -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from geotruss_msgs.msg import TrussState

    rclpy.init()
    node = None
    rc = 0
    try:
        node = rclpy.create_node("listener")
        p = declare_parameters(node, LISTENER)
        got = {"ok": 0, "bad": 0, "other": 0}

        def on_msg(msg) -> None:
            if msg.header.frame_id != p["nonce"]:
                got["other"] += 1
                return
            problem = check(msg)
            if problem:
                got["bad"] += 1
                print(f"listener: bad message: {problem}", flush=True)
            else:
                got["ok"] += 1

        node.create_subscription(TrussState, p["topic"], on_msg, 10)
        print("listener: ready", flush=True)
        start = time.monotonic()
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.1)
            if p["count"] and got["ok"] >= p["count"]:
                print(
                    f"listener: received {got['ok']} TrussState from nonce {p['nonce']!r} "
                    f"(bad {got['bad']}, other {got['other']})",
                    flush=True,
                )
                rc = 0 if got["bad"] == 0 else 1
                break
            if p["timeout_s"] and time.monotonic() - start > p["timeout_s"]:
                print(f"listener: timeout, received {got}", flush=True)
                rc = 1
                break
    except ParamError as exc:
        print(f"listener: parameter error: {exc}", file=sys.stderr, flush=True)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        print("listener: clean shutdown", flush=True)
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return rc


if __name__ == "__main__":
    sys.exit(main())
