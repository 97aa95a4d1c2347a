"""Test publisher process: TrussState, ActuatorCommand, ControllerStatus at a fixed rate.

Run as ``python recording_publisher.py --rate 50 --duration 20``.  It waits until every publisher
has a subscriber (the recorder), publishes a latched StepPlan, then the three streams from one
timer, and prints one JSON line with the number of messages published per topic.  The command
of each cycle is :func:`command_for_stamp` of the state's stamp, so a fake controller can
reproduce it exactly (replay comparison test).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from geotruss_core.truss.geometry import nominal_nodes
from geotruss_msgs.msg import ActuatorCommand, ControllerStatus, StepPlan, TrussState


def command_for_stamp(t: float) -> tuple[list[float], list[float]]:
    rates = [0.004 * math.sin(0.7 * t + j) for j in range(21)]
    wheels = [2.0 + math.cos(t + w) for w in range(4)]
    return rates, wheels


def fill_state(msg: Any, t: float) -> None:
    p = nominal_nodes()
    for k, node in enumerate(msg.nodes):
        node.x, node.y, node.z = float(p[k, 0] + 0.05 * t), float(p[k, 1]), float(p[k, 2])
    msg.lengths = [0.54 + 0.01 * math.sin(t + j) for j in range(21)]
    msg.forces = [20.0 * math.sin(t + j) for j in range(21)]
    msg.wheel_contact = [True] * 4
    msg.wheel_surface = [1, 1, 1, 1]
    msg.axle_loads = [60.0, 60.0]


class Publisher(Node):
    def __init__(self, rate: float, duration: float, depth: int = 1000) -> None:
        super().__init__("recording_test_publisher")
        qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)
        self.pubs = {
            "/truss_state": self.create_publisher(TrussState, "truss_state", qos),
            "/actuator_command": self.create_publisher(ActuatorCommand, "actuator_command", qos),
            "/controller_status": self.create_publisher(ControllerStatus, "controller_status", qos),
        }
        latched = QoSProfile(
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self.plan_pub = self.create_publisher(StepPlan, "step_plan", latched)
        self.counts = {k: 0 for k in [*self.pubs, "/step_plan"]}
        self.n_cycles = int(round(rate * duration))
        self.period = 1.0 / rate
        self.cycle = 0
        self.t0 = 1000.0
        self.timer: Any = None

    def wait_for_subscribers(self, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if all(p.get_subscription_count() > 0 for p in self.pubs.values()):
                return True
            rclpy.spin_once(self, timeout_sec=0.05)
        return False

    def start(self) -> None:
        plan = StepPlan()
        plan.source_height, plan.target_height, plan.step_distance = 0.1, 0.1, 0.9
        plan.member_force_limit, plan.friction, plan.cache_key = 54.0, 0.8, "test"
        plan.nominal.lengths = [0.54] * 21
        self.plan_pub.publish(plan)
        self.counts["/step_plan"] += 1
        self.timer = self.create_timer(self.period, self.tick)

    def tick(self) -> None:
        if self.cycle >= self.n_cycles:
            return
        t = self.t0 + self.cycle * self.period
        sec = int(t)
        nsec = int(round((t - sec) * 1e9))
        st = TrussState()
        st.header.stamp.sec, st.header.stamp.nanosec = sec, nsec
        st.header.frame_id = "world"
        fill_state(st, t - self.t0)
        cmd = ActuatorCommand()
        cmd.header.stamp = st.header.stamp
        t_stamp = sec + 1e-9 * nsec
        cmd.member_rates, cmd.wheel_speeds = command_for_stamp(t_stamp)
        status = ControllerStatus()
        status.header.stamp = st.header.stamp
        status.controller = "pg"
        status.qp_solve_ms = 0.05
        status.e_perp_ratio = 0.01
        for topic, msg in (
            ("/truss_state", st),
            ("/actuator_command", cmd),
            ("/controller_status", status),
        ):
            self.pubs[topic].publish(msg)
            self.counts[topic] += 1
        self.cycle += 1

    @property
    def done(self) -> bool:
        return self.cycle >= self.n_cycles


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rate", type=float, default=50.0)
    ap.add_argument("--duration", type=float, default=5.0)
    ap.add_argument("--wait", type=float, default=15.0)
    ap.add_argument("--depth", type=int, default=1000, help="keep-last depth of the streams")
    args = ap.parse_args()
    rclpy.init()
    node = Publisher(args.rate, args.duration, args.depth)
    code = 0
    try:
        if not node.wait_for_subscribers(args.wait):
            print("publisher: no subscriber", file=sys.stderr)
            code = 3
        else:
            node.start()
            t_start = time.monotonic()
            while not node.done:
                rclpy.spin_once(node, timeout_sec=0.1)
            node.get_logger().info(f"published in {time.monotonic() - t_start:.2f} s")
            # let reliable delivery finish before the publishers go away
            end = time.monotonic() + 1.0
            while time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 1
    finally:
        print(json.dumps(node.counts), flush=True)
        node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
