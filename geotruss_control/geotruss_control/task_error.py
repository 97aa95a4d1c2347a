"""Task-space error of the controller: reference minus measured task outputs.

Task rows (:data:`geotruss_core.truss.tasks.TASK_NAMES`) are positions and spans [m] except rows
3-5, body angular velocity [rad/s].  Their *error* is a rotation vector: the rotation taking the
measured body orientation (the middle triangle's Kabsch fit) onto the reference one, so it is
defined without an orientation parametrisation and is smooth for the small angles the
controller corrects.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg.lapack import dgesdd

from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    MB,
    ML,
    MR,
    N_NODES,
    FloatArray,
    TrussParams,
)
from geotruss_core.truss.tasks import task_outputs

__all__ = ["POSITION_ROWS", "ROTATION_ROWS", "rotation_between", "task_error"]

#: Task rows that are positions or spans [m] and rows that are body angular velocity [rad/s].
POSITION_ROWS = np.array([0, 1, 2, 6, 7, 8, 9, 10, 11], dtype=np.int64)
ROTATION_ROWS = np.array([3, 4, 5], dtype=np.int64)
_BODY = (ML, MR, MB)  # the middle triangle is the body frame of the task outputs
_BODY_IDX = np.array(_BODY, dtype=np.int64)
_FLIP = np.array([1.0, 1.0, -1.0])


def rotation_between(nodes_from: FloatArray, nodes_to: FloatArray) -> FloatArray:
    """Rotation vector (3,) [rad, world frame] of the rotation taking the middle triangle of
    ``nodes_from`` onto that of ``nodes_to`` (Kabsch fit)."""
    a = np.asarray(nodes_from, dtype=float).reshape(N_NODES, 3)[_BODY_IDX]
    b = np.asarray(nodes_to, dtype=float).reshape(N_NODES, 3)[_BODY_IDX]
    a = a - a.sum(axis=0) / 3.0  # centroid (the same sums as mean(axis=0))
    b = b - b.sum(axis=0) / 3.0
    u, vt = _svd3(a.T @ b)
    # det(V U^T) = det(V) det(U) = +-1: a reflection is flipped out of the fit
    rot = (vt.T * _FLIP if _det3(vt) * _det3(u) < 0.0 else vt.T) @ u.T
    v0 = 0.5 * float(rot[2, 1] - rot[1, 2])
    v1 = 0.5 * float(rot[0, 2] - rot[2, 0])
    v2 = 0.5 * float(rot[1, 0] - rot[0, 1])
    s = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    v = np.array([v0, v1, v2])
    if s < 1e-12:
        return v
    c = 0.5 * (float(rot[0, 0] + rot[1, 1] + rot[2, 2]) - 1.0)
    return v * (math.atan2(s, c) / s)


def _svd3(m: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(U, V^T) of the SVD of a 3x3 matrix: LAPACK dgesdd (what np.linalg.svd calls) without
    numpy's wrapper overhead; np.linalg.svd when LAPACK reports a failure."""
    u, _, vt, info = dgesdd(m)
    if info != 0:
        u, _, vt = np.linalg.svd(m)
    return u, vt


def _det3(m: FloatArray) -> float:
    """Determinant of a 3x3 matrix (cofactor expansion)."""
    (a, b, c), (d, e, f), (g, h, i) = m.tolist()
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)


def task_error(
    nodes: FloatArray,
    y_ref: FloatArray,
    nodes_ref: FloatArray,
    params: TrussParams = DEFAULT_PARAMS,
    measured: FloatArray | None = None,
) -> FloatArray:
    """Reference minus measured task outputs (12,): position/span rows [m], rows 3-5 the rotation
    vector from the measured to the reference body orientation [rad].

    ``measured`` may pass ``task_outputs(nodes, params)`` when the caller has it (else computed).
    """
    y = task_outputs(nodes, params) if measured is None else measured
    e = np.asarray(y_ref, dtype=float) - y
    e[ROTATION_ROWS] = rotation_between(nodes, nodes_ref)
    return e
