#!/usr/bin/env python3
"""Infra test node: answers geotruss_msgs/srv/PlanStep on /plan_step with a synthetic plan.

It is not the planner: it checks the request the way the planner documents it and fills every
part of the response, so the test proves the service types and the cross-process call.
"""

import sys

PHASES = [
    "P1_front_right_seating",
    "P2_front_left_seating",
    "P3_edge_clearance",
    "P4_rear_recovery",
    "restoration",
]
MAX_HEIGHT = 0.5


def main() -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from geotruss_msgs.msg import PhasePlan, TrussConfiguration
    from geotruss_msgs.srv import PlanStep

    nonce = sys.argv[1] if len(sys.argv) > 1 and not sys.argv[1].startswith("--") else ""
    rclpy.init()
    node = None
    try:
        node = rclpy.create_node("plan_step_test_server")

        def handle(req, res):
            h = req.target_height
            if not 0.0 < h <= MAX_HEIGHT:
                res.success = False
                res.message = f"target_height {h} m is outside (0, {MAX_HEIGHT}] m"
                return res
            plan = res.plan
            plan.header.stamp = node.get_clock().now().to_msg()
            plan.source_height = req.source_height or 0.1
            plan.target_height = h
            plan.primitives = [0.01 * k for k in range(84)]
            plan.primitive_stats.computed = True
            plan.primitive_stats.objective_evaluations = 42
            plan.full_stats.computed = req.compare_full
            plan.cache_key = f"{nonce}:{h:.3f}"
            for i, name in enumerate(PHASES):
                ph = PhasePlan(name=name, contact_phase=i, method="projected")
                ph.knots = [TrussConfiguration() for _ in range(3)]
                ph.knot_progress = [1 / 3, 2 / 3, 1.0]
                plan.phases.append(ph)
            res.success = True
            res.message = f"{nonce}: synthetic plan for {h:.3f} m"
            return res

        node.create_service(PlanStep, "plan_step", handle)
        print("server: ready", flush=True)
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    print("server: clean shutdown", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
