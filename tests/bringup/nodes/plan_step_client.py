#!/usr/bin/env python3
"""Infra test client: calls /plan_step the way the README shows, checks both answers.

Usage: plan_step_client.py NONCE  -> exit 0 when a valid and an out-of-range request are answered
as expected by the server started with the same NONCE.
"""

import sys


def call(node, client, **fields):
    import rclpy

    from geotruss_msgs.srv import PlanStep

    req = PlanStep.Request(**fields)
    future = client.call_async(req)
    rclpy.spin_until_future_complete(node, future, timeout_sec=10.0)
    if not future.done():
        raise RuntimeError(f"no answer to {fields} within 10 s")
    return future.result()


def main() -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from geotruss_msgs.srv import PlanStep

    nonce = sys.argv[1]
    rclpy.init()
    node = None
    try:
        node = rclpy.create_node("plan_step_test_client")
        client = node.create_client(PlanStep, "plan_step")
        if not client.wait_for_service(timeout_sec=20.0):
            print("client: /plan_step not available", flush=True)
            return 1
        ok = call(node, client, target_height=0.2, compare_full=True)
        names = [p.name for p in ok.plan.phases]
        assert ok.success, ok.message
        assert ok.message.startswith(nonce + ":"), f"answered by another server: {ok.message!r}"
        assert abs(ok.plan.target_height - 0.2) < 1e-12
        assert names[0] == "P1_front_right_seating" and names[-1] == "restoration", names
        assert len(ok.plan.primitives) == 84 and ok.plan.full_stats.computed
        assert list(ok.plan.phases[0].knot_progress)[-1] == 1.0
        bad = call(node, client, target_height=-1.0)
        assert not bad.success and "outside" in bad.message, bad.message
        print(
            f"client: plan with {len(names)} phases for 0.2 m; refusal: {bad.message}", flush=True
        )
        return 0
    except AssertionError as exc:
        print(f"client: unexpected answer: {exc}", flush=True)
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        return 1
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
