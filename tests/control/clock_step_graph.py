"""Run under the clock-step shim (``clock_step_shim.c``): the controller node, the hw_bridge node
(emulated modules) and a reference timer on ROS time in one process, while the process's system
clock steps forward one hour, then back two hours.  Prints one JSON line: per window (before,
after the forward step, after the backward step; each at least WINDOW_S and until both loops
ran MIN_CALLS callbacks), its wall duration and the callbacks of the controller's control
timer, the bridge's cycle timer and the ROS-time reference timer, and how far ROS time jumped.

    CLOCK_STEP_FILE=F LD_PRELOAD=shim.so python clock_step_graph.py DOMAIN_ID WINDOW_S
"""

from __future__ import annotations

import json
import os
import struct
import sys
import time
import uuid

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from geotruss_control.controller_node import ControllerNode
from geotruss_hw.bridge_node import HwBridgeNode

STEP_NS = 3600 * 10**9
MIN_CALLS = 25  # callbacks of each loop per window


def set_offset(path: str, ns: int) -> None:
    with open(path, "r+b") as f:
        f.write(struct.pack("<q", ns))


def main() -> None:
    step_file = os.environ["CLOCK_STEP_FILE"]
    domain_id, window = int(sys.argv[1]), float(sys.argv[2])
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    controller = ControllerNode(context=ctx)
    bridge = HwBridgeNode(
        context=ctx,
        parameter_overrides=[
            Parameter("interface", value="virtual"),
            Parameter("channel", value=f"clk-{uuid.uuid4().hex}"),
            Parameter("emulate", value=True),
            Parameter("heartbeat_timeout_periods", value=25),
            Parameter("feedback_timeout_periods", value=25),
        ],
    )
    ref = Node("ros_time_reference", context=ctx)
    ref_calls: list[float] = []
    ref.create_timer(0.02, lambda: ref_calls.append(time.monotonic()))  # node clock: ROS time
    ex = SingleThreadedExecutor(context=ctx)
    for n in (controller, bridge, ref):
        ex.add_node(n)

    def spin(seconds: float) -> dict[str, float]:
        """At least ``seconds`` of wall time, longer (up to 10x) until the controller and the
        bridge each ran MIN_CALLS callbacks: on a starved machine a fixed window can be empty."""
        c0, b0, r0 = len(controller.tick_times), bridge.cycles, len(ref_calls)
        ros0 = ref.get_clock().now().nanoseconds * 1e-9
        t0 = time.monotonic()
        while True:
            ex.spin_once(timeout_sec=0.005)
            el = time.monotonic() - t0
            done = min(len(controller.tick_times) - c0, bridge.cycles - b0) >= MIN_CALLS
            if el >= 10 * seconds or (el >= seconds and done):
                break
        return {
            "controller": len(controller.tick_times) - c0,
            "bridge": bridge.cycles - b0,
            "ros_timer": len(ref_calls) - r0,
            "ros_time_start": ros0,
            "elapsed_s": time.monotonic() - t0,
        }

    spin(1.0)  # start-up
    out = {
        "controller_timer_clock": controller._timer.clock.clock_type.name,
        "bridge_timer_clock": bridge._timer.clock.clock_type.name,
        "window_s": window,
    }
    out["before"] = spin(window)
    set_offset(step_file, STEP_NS)
    out["forward"] = spin(window)
    set_offset(step_file, -STEP_NS)
    out["back"] = spin(window)
    set_offset(step_file, 0)
    print(json.dumps(out), flush=True)
    bridge.shutdown_hardware()
    ex.shutdown()
    for n in (controller, bridge, ref):
        n.destroy_node()
    rclpy.try_shutdown(context=ctx)


if __name__ == "__main__":
    main()
