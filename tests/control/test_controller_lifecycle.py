"""The controller as a lifecycle node, in-process: deactivate sends an explicit stop and then
nothing; activate holds again until a goal; shutdown sends the stop; diagnostics say why the
robot holds."""

from __future__ import annotations

import time

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from geotruss_control.controller_node import ControllerNode
from geotruss_control.kinematic_robot import KinematicTruss, planner_knot_counts, synthetic_plan
from geotruss_core import ros_environment as rosenv
from geotruss_msgs.msg import ActuatorCommand, TrussState
from geotruss_msgs.msg import StepPlan as StepPlanMsg
from geotruss_rclpy.msg_conversions import plan_to_msg, state_to_msg

LATCHED = QoSProfile(
    depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
)


@pytest.mark.timeout(120)
def test_deactivate_and_shutdown_send_an_explicit_stop() -> None:
    plan = synthetic_plan(seed=0, knots_per_phase=planner_knot_counts(), planner_surfaces=True)
    with rosenv.reserve_domain_id() as dom:
        ctx = Context()
        rclpy.init(context=ctx, domain_id=dom)
        node = ControllerNode(context=ctx)
        rig = rclpy.create_node("lifecycle_rig", context=ctx)
        cmds: list[ActuatorCommand] = []
        diags: list[DiagnosticArray] = []
        rig.create_subscription(ActuatorCommand, "actuator_command", cmds.append, 100)
        rig.create_subscription(DiagnosticArray, "diagnostics", diags.append, 100)
        plan_pub = rig.create_publisher(StepPlanMsg, "step_plan", LATCHED)
        state_pub = rig.create_publisher(TrussState, "truss_state", 10)
        robot = KinematicTruss(plan.nominal.nodes, plan.nominal.lengths)
        rig.create_timer(0.02, lambda: state_pub.publish(state_to_msg(robot.state())))
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        ex.add_node(rig)

        def spin(seconds: float) -> None:
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                ex.spin_once(timeout_sec=0.005)

        def wait(cond, timeout: float = 30.0) -> None:  # type: ignore[no-untyped-def]
            end = time.monotonic() + timeout
            while time.monotonic() < end and not cond():
                ex.spin_once(timeout_sec=0.005)
            assert cond()

        try:
            plan_pub.publish(plan_to_msg(plan))
            wait(lambda: node.stored_plan is not None and len(cmds) > 5)
            spin(0.3)
            assert all(c.stop for c in cmds)  # a stored plan holds
            wait(
                lambda: any(
                    "plan stored" in st.message for a in diags for st in a.status if a.status
                )
            )
            st = next(s for a in reversed(diags) for s in a.status)
            keys = {kv.key for kv in st.values}
            assert {"qp_failures", "slack_cycles", "saturated_inputs", "hold_reason"} <= keys
            assert st.message.startswith("HOLD: plan stored")

            n = len(cmds)
            assert node.trigger_deactivate() == rclpy.lifecycle.TransitionCallbackReturn.SUCCESS
            wait(lambda: len(cmds) > n)
            spin(0.3)  # what was published before the transition is taken by now
            m = len(cmds)
            spin(0.5)
            # the explicit stop last, then silence (the bridge's watchdog holds from there)
            assert len(cmds) == m and cmds[-1].stop and not np.any(cmds[-1].member_rates)
            assert node.trigger_activate() == rclpy.lifecycle.TransitionCallbackReturn.SUCCESS
            wait(lambda: len(cmds) > n + 10)
            assert all(c.stop for c in cmds[n:])  # active again: holding, no goal
            n = len(cmds)
            node.shutdown_transition()
            wait(lambda: len(cmds) > n, 5.0)
            assert cmds[-1].stop
        finally:
            ex.shutdown()
            node.destroy_node()
            rig.destroy_node()
            rclpy.try_shutdown(context=ctx)
