"""Test client of two sim nodes in namespaces /robot_a and /robot_b: answers every robot_a state
with a wheel command on /robot_a/actuator_command (robot_b gets none), for ``DRIVE_S`` seconds
of wall time, and prints one RESULT json line of what each robot's truss_state stream showed.

    namespace_client.py [DRIVE_S]
"""

from __future__ import annotations

import json
import sys
import time
from typing import Any

import numpy as np
import rclpy

from geotruss_core.step_plan import ActuatorCommandSample
from geotruss_msgs.msg import ActuatorCommand, TrussState
from geotruss_rclpy.msg_conversions import command_to_msg, state_from_msg

ROBOTS = ("robot_a", "robot_b")
WHEEL_SPEED = -1.5  # rad/s, robot_a only


def main() -> int:
    drive_s = float(sys.argv[1]) if len(sys.argv) > 1 else 4.0
    rclpy.init()
    node = rclpy.create_node("namespace_test_client")
    states: dict[str, list[Any]] = {r: [] for r in ROBOTS}
    pub = node.create_publisher(ActuatorCommand, "/robot_a/actuator_command", 10)
    command = np.full(4, WHEEL_SPEED)

    def on_state(robot: str, msg: TrussState) -> None:
        s = state_from_msg(msg)
        states[robot].append(s)
        if robot == "robot_a":
            pub.publish(command_to_msg(ActuatorCommandSample(s.stamp, np.zeros(21), command)))

    for r in ROBOTS:
        node.create_subscription(TrussState, f"/{r}/truss_state", lambda m, r=r: on_state(r, m), 50)
    end = time.monotonic() + 30.0  # both sims up and publishing
    while time.monotonic() < end and not all(states[r] for r in ROBOTS):
        rclpy.spin_once(node, timeout_sec=0.05)
    first = {r: len(states[r]) for r in ROBOTS}
    end = time.monotonic() + drive_s
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    graph = {
        "publishers": {
            t: node.count_publishers(t)
            for t in ("/truss_state", "/robot_a/truss_state", "/robot_b/truss_state")
        },
        "subscribers": {
            t: node.count_subscribers(t)
            for t in ("/actuator_command", "/robot_a/actuator_command", "/robot_b/actuator_command")
        },
        "services": sorted(
            name for name, _ in node.get_service_names_and_types() if name.endswith("/reset")
        ),
    }
    out: dict[str, Any] = {"graph": graph, "ready": first}
    for r in ROBOTS:
        got = states[r]
        if not got:
            out[r] = {"n": 0}
            continue
        late = got[len(got) // 2 :]
        out[r] = {
            "n": len(got),
            "moved_x": float(np.mean(got[-1].nodes[:, 0]) - np.mean(got[0].nodes[:, 0])),
            "late_wheel_speeds": np.mean([s.wheel_speeds for s in late], axis=0).tolist(),
            "t_first": float(got[0].stamp),
            "t_last": float(got[-1].stamp),
        }
    print("RESULT " + json.dumps(out), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
