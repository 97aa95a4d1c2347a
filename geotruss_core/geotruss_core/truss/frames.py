"""The truss as standard ROS joints and frames (ROS-free): joint names, the ``base_link`` pose
and the node positions in it, and the wheel angles integrated from wheel speeds.

Joints (the order of ``sensor_msgs/JointState``): the 21 members as prismatic joints
``member_<A>_<B>`` (:data:`~.geometry.MEMBER_NAMES` with ``-`` -> ``_``; position = pin-to-pin
length [m], velocity = length rate [m/s], effort = axial force [N], + tension as in TrussState),
then the 4 wheels as continuous joints ``wheel_<W>`` (the MuJoCo model's wheel joint names;
position = wheel angle [rad], velocity = wheel speed [rad/s], + rolls forward, i.e. a right-hand
turn about the axle pointing to the robot's left).

Frames (REP-103 axes, REP-105 names): ``base_link`` has its origin at the centroid of the four
wheel nodes (the wheel centres, axle height), x from the rear axle's midpoint to the front
axle's, y to the left (the mean of the FR->FL and RR->RL axle directions, made orthogonal to x),
z = x cross y.  ``node_<N>`` is one frame per node, at the node centre, axes parallel to
``base_link``.  The node positions the state gives are in ``odom`` (the sim's world; forward
kinematics on the robot), so ``odom -> base_link -> node_<N>`` reproduces them exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import (
    MEMBER_NAMES,
    N_MEMBERS,
    N_NODES,
    N_WHEELS,
    NODE_NAMES,
    WHEEL_NAMES,
    WHEEL_NODES,
    FloatArray,
    TrussModelError,
)

MEMBER_JOINT_NAMES: tuple[str, ...] = tuple("member_" + n.replace("-", "_") for n in MEMBER_NAMES)
WHEEL_JOINT_NAMES: tuple[str, ...] = tuple(f"wheel_{w}" for w in WHEEL_NAMES)
#: JointState order: members (0-20, the model's member order), then wheels (FL FR RL RR)
JOINT_NAMES: tuple[str, ...] = MEMBER_JOINT_NAMES + WHEEL_JOINT_NAMES
N_JOINTS = N_MEMBERS + N_WHEELS

ODOM_FRAME = "odom"
BASE_FRAME = "base_link"
NODE_FRAMES: tuple[str, ...] = tuple(f"node_{n}" for n in NODE_NAMES)

_FL, _FR, _RL, _RR = WHEEL_NODES


@dataclass(frozen=True)
class Pose:
    """A rigid transform: ``position`` (3,) [m] and unit quaternion ``quaternion`` (4,) as
    (x, y, z, w); ``rotation`` (3, 3) maps child-frame vectors into the parent frame."""

    position: FloatArray
    quaternion: FloatArray
    rotation: FloatArray


def _nodes(nodes: FloatArray) -> FloatArray:
    a = np.asarray(nodes, dtype=float)
    if a.shape != (N_NODES, 3):
        raise TrussModelError(f"nodes must have shape ({N_NODES}, 3), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise TrussModelError("nodes contain NaN or infinite values")
    return a


def quaternion_from_rotation(rot: FloatArray) -> FloatArray:
    """(x, y, z, w) of a proper rotation matrix (3, 3), w >= 0."""
    m = np.asarray(rot, dtype=float)
    t = np.trace(m)
    if t > 0.0:
        s = 2.0 * np.sqrt(1.0 + t)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4]
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = [0.0, 0.0, 0.0, (m[k, j] - m[j, k]) / s]
        q[i] = s / 4
        q[j] = (m[j, i] + m[i, j]) / s
        q[k] = (m[k, i] + m[i, k]) / s
    out = np.array(q, dtype=float)
    out /= np.linalg.norm(out)
    return out if out[3] >= 0.0 else -out


def base_pose(nodes: FloatArray) -> Pose:
    """``odom -> base_link`` from the node positions (9, 3) [m] in ``odom`` (see module doc).

    Raises :class:`TrussModelError` when the wheel nodes do not span a frame (coincident axle
    midpoints or axles parallel to the wheelbase).
    """
    p = _nodes(nodes)
    front = 0.5 * (p[_FL] + p[_FR])
    rear = 0.5 * (p[_RL] + p[_RR])
    x = front - rear
    nx = np.linalg.norm(x)
    if nx < 1e-9:
        raise TrussModelError("front and rear axle midpoints coincide: base_link is undefined")
    x /= nx
    y = 0.5 * ((p[_FL] - p[_FR]) + (p[_RL] - p[_RR]))
    y -= np.dot(y, x) * x
    ny = np.linalg.norm(y)
    if ny < 1e-9:
        raise TrussModelError("the axles are parallel to the wheelbase: base_link is undefined")
    y /= ny
    rot = np.column_stack([x, y, np.cross(x, y)])
    origin = 0.25 * (p[_FL] + p[_FR] + p[_RL] + p[_RR])
    return Pose(origin, quaternion_from_rotation(rot), rot)


def nodes_in_base(nodes: FloatArray, base: Pose) -> FloatArray:
    """Node positions (9, 3) [m] in ``base_link`` (the ``base_link -> node_<N>`` translations)."""
    return (_nodes(nodes) - base.position) @ base.rotation


class WheelAngles:
    """Wheel angles [rad] integrated from wheel speeds [rad/s] (trapezoidal rule over the state
    stamps), starting at 0.  A stamp earlier than the previous one (a sim reset, a replay
    restarted) starts again from 0; an equal stamp keeps the angles."""

    def __init__(self) -> None:
        self._angles = np.zeros(N_WHEELS)
        self._last: tuple[float, FloatArray] | None = None

    def update(self, stamp: float, speeds: FloatArray) -> FloatArray:
        """The angles (4,) [rad] at ``stamp`` [s] given the speeds (4,) [rad/s] there."""
        w = np.asarray(speeds, dtype=float).reshape(-1)
        if w.shape != (N_WHEELS,) or not np.all(np.isfinite(w)) or not np.isfinite(stamp):
            raise TrussModelError(f"wheel speeds must be {N_WHEELS} finite values, stamp finite")
        if self._last is not None:
            t0, w0 = self._last
            if stamp < t0:
                self._angles = np.zeros(N_WHEELS)
            else:
                self._angles = self._angles + 0.5 * (stamp - t0) * (w0 + w)
        self._last = (float(stamp), w.copy())
        return self._angles.copy()


def base_frame(nodes: FloatArray) -> tuple[FloatArray, FloatArray]:
    """base_link of a configuration (9, 3) given in any frame F: (R_F_base (3, 3), origin (3,))
    [m], the frame of :func:`base_pose` (the one TF publishes and the estimator's pose is of)."""
    pose = base_pose(nodes)
    return pose.rotation, pose.position


def base_pose_quaternion(nodes: FloatArray) -> tuple[FloatArray, FloatArray]:
    """base_link of nodes (9, 3) in their frame: (position (3,) m, quaternion (x, y, z, w))."""
    pose = base_pose(nodes)
    return pose.position, pose.quaternion


def rotation_from_quaternion(q: FloatArray) -> FloatArray:
    """Quaternion (x, y, z, w), normalised here -> rotation matrix (3, 3)."""
    x, y, z, w = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
