"""Planner node: serves /plan_step and publishes each new plan once on /step_plan (latched:
transient-local durability hands the latest plan to late subscribers, so it is never re-sent).

The node declares its parameters (config/planner.yaml) and, at start-up in a worker thread,
solves its source library (the source plan and its alternates) and, with ``precompile``,
builds and runs once every NLP a projection uses (planning/warmup.py), so that no request pays
for either; that cost is logged as start-up cost and each response reports the library's cost
as amortised over the transfers it served.  Requests are answered from a reentrant callback
group on a multi-threaded executor: a malformed request is answered at once even while a plan
is being computed.
"""

from __future__ import annotations

import threading
import time

import rclpy
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from geotruss_core.param_schema import ParamError
from geotruss_core.ros_environment import apply_for_node
from geotruss_msgs.msg import StepPlan as StepPlanMsg
from geotruss_msgs.srv import PlanStep
from geotruss_rclpy.msg_conversions import plan_to_msg
from geotruss_rclpy.node_parameters import declare_parameters, set_parameters_callback

from .planner_params import SCHEMA, options_from
from .planning import PlanCache, PlanRequest, plan_step
from .planning.warmup import warm_up

LATCHED = QoSProfile(
    depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
)


class PlannerNode(Node):
    def __init__(self) -> None:
        super().__init__("planner")
        self._values = declare_parameters(self, SCHEMA)
        self.add_on_set_parameters_callback(set_parameters_callback(SCHEMA, self._apply))
        self._cache = PlanCache()
        self._pub = self.create_publisher(StepPlanMsg, "step_plan", LATCHED)
        self.create_service(
            PlanStep, "plan_step", self._on_request, callback_group=ReentrantCallbackGroup()
        )
        self._ready = threading.Event()
        threading.Thread(target=self._solve_source, daemon=True).start()

    def _apply(self, changes: dict[str, object]) -> None:
        self._values.update(changes)

    def _solve_source(self) -> None:
        """Start-up: the source library ahead of time, then the warm-up projections."""
        h = float(self._values["source_height"])
        opt = options_from(self._values)
        self.get_logger().info(f"solving the source library at {h:.3f} m ...")
        t0 = time.perf_counter()
        try:
            with self._cache.lock:
                source = self._cache.prepare(h, opt)
                precompile = source.feasible and bool(self._values["precompile"])
                warm = warm_up(source, opt) if precompile else None
        except Exception as err:  # noqa: BLE001 - start-up must not kill the node
            self.get_logger().error(f"source library failed: {err!r}")
            self._ready.set()
            return
        state = "feasible" if source.feasible else "INFEASIBLE"
        alt = source.alternate_stats.objective_evaluations
        pre = (
            f"; precompiled by projecting to {', '.join(f'{x:.3f}' for x in warm.heights)} m "
            f"({warm.objective_evaluations} evaluations, {warm.time_s:.2f} s)"
            if warm is not None
            else ""
        )
        self.get_logger().info(
            f"planner ready in {time.perf_counter() - t0:.2f} s: source library at {h:.3f} m "
            f"{state} ({source.stats.objective_evaluations} + {alt} alternate evaluations, "
            f"{source.time_s:.2f} s){pre}"
        )
        self._ready.set()

    def _on_request(self, req: PlanStep.Request, resp: PlanStep.Response) -> PlanStep.Response:
        try:
            preq = PlanRequest(
                target_height=float(req.target_height),
                source_height=float(req.source_height),
                compare_full=bool(req.compare_full) or bool(self._values["compare_full"]),
                recompute_policy=str(req.recompute_policy),
                member_force_limit=float(req.member_force_limit),
                friction=float(req.friction),
            )
            res = plan_step(
                preq,
                self._cache,
                default_source=float(self._values["source_height"]),
                max_height=float(self._values["max_height"]),
                base=options_from(self._values),
            )
        except Exception as err:  # noqa: BLE001 - a request must never kill the node
            self.get_logger().error(f"plan_step failed: {err!r}")
            resp.success, resp.message = False, f"internal error: {err}"
            return resp
        resp.success, resp.message = res.success, res.message
        c = res.cost
        resp.request_objective_evaluations = c.request.objective_evaluations
        resp.request_solve_time_s = c.request.time_s
        resp.request_paid = list(c.paid)
        resp.request_time_s = res.time_s
        resp.library_objective_evaluations = c.library.objective_evaluations
        resp.library_solve_time_s = c.library.time_s
        resp.library_uses = c.library_uses
        resp.library_amortised_objective_evaluations = float(c.amortised.objective_evaluations)
        resp.library_amortised_solve_time_s = c.amortised.time_s
        if res.plan is not None:
            msg = plan_to_msg(res.plan)
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.header.frame_id = "world"
            resp.plan = msg
            if res.success:
                self._pub.publish(msg)
        text = f"plan_step(target={req.target_height!r}): {res.message} ({res.time_s:.2f} s)"
        if res.success:  # rclpy forbids one call site logging at two severities
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)
        return resp


def main(args: list[str] | None = None) -> int:
    apply_for_node()
    rclpy.init(args=args)
    node = None
    try:
        node = PlannerNode()
        executor = MultiThreadedExecutor(num_threads=4)
        executor.add_node(node)
        executor.spin()
    except ParamError as err:
        print(f"geotruss-planner-node: {err}", flush=True)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
