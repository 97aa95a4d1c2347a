"""The truss as ROS joints and frames: names, base_link under rigid motions, wheel angles."""

from __future__ import annotations

import numpy as np
import pytest

from geotruss_core.truss import frames
from geotruss_core.truss.geometry import (
    MEMBERS,
    WHEEL_RADIUS,
    TrussModelError,
    nominal_nodes,
    retracted_nodes,
)


def _rot(axis: np.ndarray, angle: float) -> np.ndarray:
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * (k @ k)


def _quat_matrix(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def test_joint_and_frame_names() -> None:
    assert len(frames.JOINT_NAMES) == frames.N_JOINTS == 25 == len(set(frames.JOINT_NAMES))
    assert frames.JOINT_NAMES[0] == "member_FL_FR" and frames.JOINT_NAMES[10] == "member_FL_MB"
    assert frames.JOINT_NAMES[21:] == ("wheel_FL", "wheel_FR", "wheel_RL", "wheel_RR")
    assert frames.NODE_FRAMES[0] == "node_FL" and len(frames.NODE_FRAMES) == 9


def test_base_link_of_the_nominal_truss_is_the_ground_frame_at_axle_height() -> None:
    pose = frames.base_pose(nominal_nodes())
    np.testing.assert_allclose(pose.position, [0.0, 0.0, WHEEL_RADIUS], atol=1e-12)
    np.testing.assert_allclose(pose.rotation, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(pose.quaternion, [0, 0, 0, 1], atol=1e-12)


@pytest.mark.parametrize("angle", [0.3, 2.0, np.pi, -2.9])
@pytest.mark.parametrize("axis", [(0, 0, 1), (0, 1, 0), (1, 0, 0), (1, -2, 0.5)])
def test_base_link_follows_a_rigid_motion_and_the_shape_in_it_does_not(
    axis: tuple[float, ...], angle: float
) -> None:
    p0 = retracted_nodes()
    r, t = _rot(np.array(axis), angle), np.array([1.5, -0.4, 0.2])
    p1 = p0 @ r.T + t
    b0, b1 = frames.base_pose(p0), frames.base_pose(p1)
    np.testing.assert_allclose(b1.rotation, r @ b0.rotation, atol=1e-12)
    np.testing.assert_allclose(b1.position, r @ b0.position + t, atol=1e-12)
    np.testing.assert_allclose(_quat_matrix(b1.quaternion), b1.rotation, atol=1e-12)
    local = frames.nodes_in_base(p1, b1)
    np.testing.assert_allclose(local, frames.nodes_in_base(p0, b0), atol=1e-12)
    # forward kinematics back to odom, and the member lengths are the frames' distances
    np.testing.assert_allclose(local @ b1.rotation.T + b1.position, p1, atol=1e-12)
    d = np.linalg.norm(local[MEMBERS[:, 0]] - local[MEMBERS[:, 1]], axis=1)
    np.testing.assert_allclose(d, np.linalg.norm(p0[MEMBERS[:, 0]] - p0[MEMBERS[:, 1]], axis=1))


def test_base_link_needs_a_wheelbase_and_a_track() -> None:
    p = nominal_nodes()
    p[[0, 1, 6, 7]] = p[0]
    with pytest.raises(TrussModelError, match="axle midpoints coincide"):
        frames.base_pose(p)
    with pytest.raises(TrussModelError, match="shape"):
        frames.base_pose(np.zeros((8, 3)))


def test_wheel_angles_integrate_speeds_and_restart_when_time_goes_back() -> None:
    w = frames.WheelAngles()
    speeds = np.array([2.0, 2.0, -1.0, 0.0])
    np.testing.assert_array_equal(w.update(1.0, speeds), np.zeros(4))
    for k in range(1, 51):
        a = w.update(1.0 + 0.02 * k, speeds)
    np.testing.assert_allclose(a, [2.0, 2.0, -1.0, 0.0], atol=1e-12)  # 1 s at those speeds
    # a linear speed ramp is integrated exactly by the trapezoidal rule
    w2 = frames.WheelAngles()
    for k in range(101):
        a = w2.update(0.01 * k, np.full(4, 0.01 * k))
    np.testing.assert_allclose(a, np.full(4, 0.5), atol=1e-12)
    np.testing.assert_array_equal(w2.update(0.5, np.ones(4)), np.zeros(4))
    with pytest.raises(TrussModelError, match="finite"):
        w2.update(0.6, np.array([0.0, np.nan, 0.0, 0.0]))
