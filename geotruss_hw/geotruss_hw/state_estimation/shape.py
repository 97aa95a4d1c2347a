"""Shape from the encoders: forward kinematics, expressed in base_link.

base_link is the frame TF publishes (:func:`geotruss_core.truss.frames.base_pose`): origin at
the centroid of the four wheel centres, x from the rear axle's midpoint to the front axle's, y to
the left, z = x cross y.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from geotruss_core.truss.frames import base_frame
from geotruss_core.truss.geometry import FloatArray, TrussParams
from geotruss_core.truss.kinematics import as_nodes, forward_kinematics

from .types import StateEstimationError


def to_base(nodes: FloatArray) -> FloatArray:
    """Node positions (9, 3) expressed in their own base_link [m]."""
    rot, origin = base_frame(nodes)
    return (as_nodes(nodes) - origin) @ rot


def base_pose(nodes_odom: FloatArray) -> tuple[FloatArray, FloatArray]:
    """odom -> base_link of odom node positions (9, 3): (position (3,) m, R_odom_base (3, 3))."""
    rot, origin = base_frame(nodes_odom)
    return origin, rot


@dataclass(frozen=True)
class BodyShape:
    """Shape from lengths: nodes_body (9, 3) m in base_link; closure_residual [m]; success."""

    nodes_body: FloatArray
    closure_residual: float
    success: bool
    message: str


CONTINUATION_STEP = 0.002  # m, largest member length change per forward-kinematics solve


def shape_from_lengths(
    lengths: FloatArray,
    guess_body: FloatArray,
    params: TrussParams,
    previous_lengths: FloatArray | None = None,
) -> BodyShape:
    """Forward kinematics of the 21 measured lengths from the previous shape, in base_link.

    previous_lengths: the lengths of ``guess_body`` (21,) m; a change of more than
    CONTINUATION_STEP is taken in steps.  Lengths outside the stroke by more than 2 mm (encoder
    or homing fault) are rejected with a StateEstimationError naming the member; within that
    margin they are accepted (quantisation and calibration at the end stops).
    """
    ell = np.asarray(lengths, dtype=float)
    lo, hi = params.length_min - 0.002, params.length_max + 0.002
    bad = np.flatnonzero((ell < lo) | (ell > hi))
    if bad.size:
        k = int(bad[0])
        raise StateEstimationError(
            f"member {k} length {ell[k]:.4f} m is outside [{lo:.4f}, {hi:.4f}] m "
            "(stroke +- 2 mm): encoder or homing fault"
        )
    nodes = guess_body
    steps = 1
    if previous_lengths is not None:
        steps = max(1, int(np.ceil(np.max(np.abs(ell - previous_lengths)) / CONTINUATION_STEP)))
    for k in range(1, steps + 1):  # continuation: each solve starts near its solution, so the
        # truss stays in the assembly mode it was in (a large jump, e.g. after lost samples,
        # could otherwise converge to a mirrored node)
        target = ell if k == steps else previous_lengths + (ell - previous_lengths) * (k / steps)  # type: ignore[operator]
        fk = forward_kinematics(target, nodes, params=params, tol=1e-10, check_stroke=False)
        nodes = fk.nodes
    return BodyShape(to_base(fk.nodes), fk.residual, fk.success, fk.message)
