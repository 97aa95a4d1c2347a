"""The hw_bridge node publishes the state estimator's state, from emulated CAN feedback.

A real exchange of messages in a test graph (own rclpy Context, a reserved ROS domain id): a
test node publishes a step plan on ``step_plan`` (latched); the bridge node, whose 25 emulated
modules stand on the ground and report through the sensor model over a virtual CAN bus,
starts its estimator there and publishes ``truss_state`` in ``odom`` with the estimated groups
flagged ESTIMATED and valid.  Before the plan the state says nothing is estimated.
"""

from __future__ import annotations

import time
import uuid
from collections.abc import Callable

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from geotruss_core import ros_environment as rosenv
from geotruss_core.step_plan import Configuration, PhasePlan, StepPlan
from geotruss_core.truss.contact import Surface
from geotruss_core.truss.geometry import N_MEMBERS, N_WHEELS, nominal_nodes
from geotruss_core.truss.kinematics import member_lengths
from geotruss_core.truss.outcomes import PHASES
from geotruss_hw.bridge_node import PLAN_QOS, HwBridgeNode
from geotruss_hw.emulator import PhysicsSample
from geotruss_hw.state_estimation.model_truth import static_truth
from geotruss_msgs.msg import StepPlan as StepPlanMsg
from geotruss_msgs.msg import TrussState
from geotruss_rclpy.msg_conversions import plan_to_msg

NODES = nominal_nodes()
LENGTHS = member_lengths(NODES)
TRUTH = static_truth(NODES, (Surface.GROUND,) * N_WHEELS)


def standing(rates: np.ndarray, speeds: np.ndarray, dt: float) -> PhysicsSample:
    return PhysicsSample(LENGTHS, np.zeros(N_MEMBERS), TRUTH.tensions.copy(), np.zeros(N_WHEELS))


def plan() -> StepPlan:
    """A plan whose start stance is the standing robot (wall 1 m ahead, 0.1 m step)."""
    c = Configuration(NODES, LENGTHS)
    phases = tuple(
        PhasePlan(n, int(p), "projected", "", c, (c,), np.array([1.0]), ((1, 1, 1, 1),))
        for n, p in PHASES
    )
    return StepPlan(0.0, 0.1, 1.0, 54.0, 0.8, c, phases, np.zeros((21, 4)))


def spin_until(ex: SingleThreadedExecutor, pred: Callable[[], bool], timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.01)
        if pred():
            return True
    return False


@pytest.mark.timeout(120)
def test_bridge_publishes_a_valid_estimate_from_emulated_can_feedback() -> None:
    with rosenv.reserve_domain_id() as domain_id:
        ctx = Context()
        rclpy.init(context=ctx, domain_id=domain_id)
        params = {
            "interface": "virtual",
            "channel": f"est-{uuid.uuid4().hex}",
            "emulate": True,
            "sensor_seed": 5,
            "heartbeat_timeout_periods": 25,
            "feedback_timeout_periods": 25,
        }
        bridge = HwBridgeNode(
            context=ctx,
            physics=standing,
            parameter_overrides=[Parameter(k, value=v) for k, v in params.items()],
        )
        test = Node("estimate_listener", context=ctx)
        states: list[TrussState] = []
        test.create_subscription(TrussState, "truss_state", states.append, 50)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(bridge)
        ex.add_node(test)
        try:
            assert bridge.start_error is None, bridge.start_error
            assert spin_until(ex, lambda: len(states) >= 3, 30.0), "no truss_state"
            first = states[-1]
            assert first.header.frame_id == "odom"
            assert first.source_shape == TrussState.SOURCE_MEASURED
            assert first.source_pose == TrussState.SOURCE_NONE and not first.pose_valid
            assert not any(first.wheel_valid) and first.phase == TrussState.PHASE_UNKNOWN

            pub = test.create_publisher(StepPlanMsg, "step_plan", PLAN_QOS)
            pub.publish(plan_to_msg(plan()))
            n0 = len(states)

            def estimated() -> bool:
                return any(
                    s.source_pose == TrussState.SOURCE_ESTIMATED and s.pose_valid
                    for s in states[n0:]
                )

            assert spin_until(ex, estimated, 30.0), "no estimate after the plan"
            spin_until(ex, lambda: len(states) >= n0 + 40, 30.0)
            s = states[-1]
            assert s.source_contacts == TrussState.SOURCE_ESTIMATED
            assert s.source_loads == TrussState.SOURCE_ESTIMATED
            assert s.pose_valid and s.loads_valid and all(s.wheel_valid)
            assert all(s.wheel_contact) and list(s.wheel_surface) == [1, 1, 1, 1]
            assert s.phase == TrussState.PHASE_GROUND
            # the wheels carry the robot's weight as the true balance says (within the errors)
            n = np.asarray(s.wheel_normal_forces)
            assert np.abs(n - TRUTH.wheel_forces[:, 2]).max() < 6.0
            assert 0.0 < s.load_chi2 and s.load_dof > 0
            cov = np.asarray(s.pose.covariance).reshape(6, 6)
            assert np.all(np.diag(cov) > 0.0)
            assert bridge.bridge is not None and bridge.bridge.counters["estimator_errors"] == 0
        finally:
            bridge.shutdown_hardware()
            ex.shutdown()
            bridge.destroy_node()
            test.destroy_node()
            rclpy.try_shutdown(context=ctx)
