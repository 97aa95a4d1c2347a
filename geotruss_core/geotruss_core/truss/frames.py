"""base_link of a truss configuration, and rotations as quaternions (REP-103/105 conventions).

base_link is fixed to the middle triangle ML-MR-MB (shared by both octahedral cells, so it is the
truss's own centre and its members change the least during a climb): origin at the centroid, x
along the triangle's unit normal pointing to the front triangle's top node FT, y along ML - MR
made orthogonal to x, z = x cross y.  Quaternions are (x, y, z, w), as geometry_msgs/Quaternion.
"""

from __future__ import annotations

import numpy as np

from .geometry import FT, MB, ML, MR, FloatArray
from .kinematics import as_nodes


def base_frame(nodes: FloatArray) -> tuple[FloatArray, FloatArray]:
    """base_link of a configuration (9, 3) given in any frame F: (R_F_base (3, 3), origin (3,))."""
    p = as_nodes(nodes)
    origin = p[[ML, MR, MB]].mean(axis=0)
    normal = np.cross(p[MR] - p[ML], p[MB] - p[ML])
    normal /= np.linalg.norm(normal)
    if normal @ (p[FT] - origin) < 0.0:
        normal = -normal
    y = p[ML] - p[MR]
    y -= (y @ normal) * normal
    y /= np.linalg.norm(y)
    z = np.cross(normal, y)
    return np.column_stack([normal, y, z]), origin


def quaternion_from_rotation(rot: FloatArray) -> FloatArray:
    """Rotation matrix (3, 3) -> unit quaternion (x, y, z, w) with w >= 0."""
    r = np.asarray(rot, dtype=float)
    t = float(np.trace(r))
    if t > 0.0:
        s = 2.0 * np.sqrt(t + 1.0)
        q = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1], 0.25 * s * s])
        q[:3] /= s
        q[3] /= s
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(max(1.0 + r[i, i] - r[j, j] - r[k, k], 1e-300))
        q = np.empty(4)
        q[i] = 0.25 * s
        q[j] = (r[j, i] + r[i, j]) / s
        q[k] = (r[k, i] + r[i, k]) / s
        q[3] = (r[k, j] - r[j, k]) / s
    q /= np.linalg.norm(q)
    return -q if q[3] < 0.0 else q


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


def base_pose_quaternion(nodes: FloatArray) -> tuple[FloatArray, FloatArray]:
    """base_link of nodes (9, 3) in their frame: (position (3,) m, quaternion (x, y, z, w))."""
    rot, origin = base_frame(nodes)
    return origin, quaternion_from_rotation(rot)
