"""TrussState as JointState and TFMessage: joint values, frame names with a prefix, stamps, and
the node positions the transforms compose to."""

from __future__ import annotations

import numpy as np
import pytest

from geotruss_core.step_plan import TrussStateSample
from geotruss_core.truss.geometry import MEMBERS, TrussModelError, nominal_nodes

standard_msgs = pytest.importorskip("geotruss_rclpy.standard_msgs")


def _sample() -> TrussStateSample:
    rng = np.random.default_rng(3)
    nodes = nominal_nodes() + 0.01 * rng.standard_normal((9, 3)) + np.array([2.0, -1.0, 0.0])
    lengths = np.linalg.norm(nodes[MEMBERS[:, 0]] - nodes[MEMBERS[:, 1]], axis=1)
    return TrussStateSample(
        stamp=12.34,
        nodes=nodes,
        lengths=lengths,
        rates=rng.uniform(-0.006, 0.006, 21),
        forces=rng.uniform(-50, 50, 21),
        wheel_speeds=np.array([1.0, 1.1, 0.9, 1.0]),
    )


def test_joint_state_carries_the_state_and_the_wheel_angles() -> None:
    s = _sample()
    msg = standard_msgs.joint_state(s, np.array([0.1, 0.2, 0.3, 0.4]))
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 340_000_000)
    assert len(msg.name) == len(msg.position) == len(msg.velocity) == len(msg.effort) == 25
    np.testing.assert_array_equal(msg.position, [*s.lengths, 0.1, 0.2, 0.3, 0.4])
    np.testing.assert_array_equal(msg.velocity, [*s.rates, *s.wheel_speeds])
    np.testing.assert_array_equal(msg.effort[:21], s.forces)
    assert np.all(np.isnan(msg.effort[21:]))


def test_tf_message_prefixes_the_frames_and_composes_to_the_nodes() -> None:
    s = _sample()
    msg = standard_msgs.tf_message(s, "robot2/")
    names = [(t.header.frame_id, t.child_frame_id) for t in msg.transforms]
    assert names[0] == ("robot2/odom", "robot2/base_link")
    assert names[1:] == [
        ("robot2/base_link", f"robot2/node_{n}")
        for n in ("FL", "FR", "FT", "ML", "MR", "MB", "RL", "RR", "RT")
    ]
    assert {(t.header.stamp.sec, t.header.stamp.nanosec) for t in msg.transforms} == {
        (12, 340_000_000)
    }
    base = msg.transforms[0].transform
    q = np.array([base.rotation.x, base.rotation.y, base.rotation.z, base.rotation.w])
    assert np.linalg.norm(q) == pytest.approx(1.0)
    x, y, z, w = q
    rot = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    org = np.array([base.translation.x, base.translation.y, base.translation.z])
    local = np.array(
        [
            [t.transform.translation.x, t.transform.translation.y, t.transform.translation.z]
            for t in msg.transforms[1:]
        ]
    )
    np.testing.assert_allclose(local @ rot.T + org, s.nodes, atol=1e-12)


def test_degenerate_nodes_are_refused() -> None:
    s = _sample()
    s.nodes[:] = 0.0
    with pytest.raises(TrussModelError, match="base_link is undefined"):
        standard_msgs.tf_message(s)
