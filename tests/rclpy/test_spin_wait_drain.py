"""A node stopping with its context still up takes every message already sent to it
(``spin_wait.drain``), and ``spin`` ends on a stop request."""

from __future__ import annotations

import time

import pytest

pytest.importorskip("rclpy")

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import UInt32

from geotruss_core import ros_environment as rosenv
from geotruss_rclpy import spin_wait

N = 300


@pytest.fixture
def context():
    with rosenv.reserve_domain_id() as domain_id:
        ctx = Context()
        rclpy.init(context=ctx, domain_id=domain_id)
        yield ctx
        rclpy.try_shutdown(context=ctx)


def _pair(ctx: Context) -> tuple[object, object, object, list[int]]:
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    node = rclpy.create_node("drain_test", context=ctx)
    got: list[int] = []
    sub = node.create_subscription(UInt32, "drain_topic", lambda m: got.append(m.data), qos)
    pub = node.create_publisher(UInt32, "drain_topic", qos)
    end = time.monotonic() + 20.0
    while pub.get_subscription_count() == 0 and time.monotonic() < end:
        time.sleep(0.01)
    assert pub.get_subscription_count() == 1
    return node, sub, pub, got


def test_drain_takes_every_message_sent_before_the_stop(context: Context) -> None:
    node, sub, pub, got = _pair(context)
    for k in range(N):
        pub.publish(UInt32(data=k))
    t0 = time.monotonic()
    taken = spin_wait.drain(node, [sub], quiet_s=0.5, limit_s=10.0)
    assert taken == N and got == list(range(N))
    # it returns once nothing has come for quiet_s, not at the limit
    assert time.monotonic() - t0 < 5.0
    assert spin_wait.drain(node, [sub], quiet_s=0.05, limit_s=10.0) == 0
    node.destroy_node()


def test_spin_ends_on_a_stop_request_with_the_context_up(context: Context) -> None:
    node, sub, pub, got = _pair(context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    pub.publish(UInt32(data=7))
    spin_wait.spin(node, executor, lambda: ([sub], []), stop_requested=lambda: bool(got))
    assert got == [7] and context.ok()
    executor.shutdown()
    node.destroy_node()


def test_a_steady_wake_ends_a_long_wait_within_its_period(context: Context) -> None:
    """DirectWait waits on the node's guard conditions: a SteadyWake ends a 10 s wait that
    nothing else would end (a wait whose deadline a system-clock step moved)."""
    from geotruss_rclpy.steady_wake import SteadyWake

    node, sub, _, _ = _pair(context)
    wake = SteadyWake(node, 0.02)
    direct = spin_wait.DirectWait(node, [sub])
    try:
        t0 = time.monotonic()
        assert direct.run_once(10.0) == 0
        assert time.monotonic() - t0 < 1.0
    finally:
        direct.destroy()
        wake.destroy()
        wake.destroy()  # idempotent
    node.destroy_node()
