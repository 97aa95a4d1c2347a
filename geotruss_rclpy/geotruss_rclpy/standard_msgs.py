"""TrussState as the standard ROS messages: ``sensor_msgs/JointState`` and ``tf2_msgs/TFMessage``.

The joints, frames and their conventions are those of :mod:`geotruss_core.truss.frames`.  Both
messages carry the stamp of the state they come from.  ``frame_prefix`` is put in front of every
frame name (as robot_state_publisher's parameter of that name), so that two robots can share
``/tf``.
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import TransformStamped
from sensor_msgs.msg import JointState

from geotruss_core.step_plan import TrussStateSample
from geotruss_core.truss import frames
from geotruss_core.truss.geometry import N_WHEELS
from tf2_msgs.msg import TFMessage

from .msg_conversions import seconds_to_stamp

#: effort of a wheel joint: TrussState carries no wheel torque
UNKNOWN_EFFORT = float("nan")


def joint_state(s: TrussStateSample, wheel_angles: np.ndarray) -> JointState:
    """The 25 joints of ``s`` (names :data:`frames.JOINT_NAMES`); ``wheel_angles`` (4,) [rad]
    (from :class:`frames.WheelAngles`).  Wheel efforts are NaN (not measured)."""
    msg = JointState()
    msg.header.stamp = seconds_to_stamp(s.stamp)
    msg.name = list(frames.JOINT_NAMES)
    msg.position = [float(v) for v in np.concatenate([s.lengths, wheel_angles])]
    msg.velocity = [float(v) for v in np.concatenate([s.rates, s.wheel_speeds])]
    msg.effort = [float(v) for v in s.forces] + [UNKNOWN_EFFORT] * N_WHEELS
    return msg


def _transform(
    stamp_s: float, parent: str, child: str, xyz: np.ndarray, quat: np.ndarray
) -> TransformStamped:
    t = TransformStamped()
    t.header.stamp = seconds_to_stamp(stamp_s)
    t.header.frame_id = parent
    t.child_frame_id = child
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = (
        float(xyz[0]),
        float(xyz[1]),
        float(xyz[2]),
    )
    r = t.transform.rotation
    r.x, r.y, r.z, r.w = float(quat[0]), float(quat[1]), float(quat[2]), float(quat[3])
    return t


def tf_message(s: TrussStateSample, frame_prefix: str = "") -> TFMessage:
    """``odom -> base_link`` and ``base_link -> node_<N>`` (9) of ``s``; raises
    :class:`~geotruss_core.truss.geometry.TrussModelError` when base_link is undefined."""
    base = frames.base_pose(s.nodes)
    local = frames.nodes_in_base(s.nodes, base)
    odom, base_link = frame_prefix + frames.ODOM_FRAME, frame_prefix + frames.BASE_FRAME
    identity = np.array([0.0, 0.0, 0.0, 1.0])
    transforms = [_transform(s.stamp, odom, base_link, base.position, base.quaternion)]
    transforms += [
        _transform(s.stamp, base_link, frame_prefix + name, local[i], identity)
        for i, name in enumerate(frames.NODE_FRAMES)
    ]
    return TFMessage(transforms=transforms)
