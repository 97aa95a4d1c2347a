"""Squaring a yawed robot to the wall by rolling: the approach knots before a plan's first knot.

The plans are made for a robot square to the wall (wheel axles parallel to it).  A robot that
starts turned by psi cannot turn in place: its two axles are parallel, so any rigid yaw moves
each wheel along its axle by about psi times half the wheelbase (21 mm per 3 degrees here),
against friction.  The truss can steer, though.  Turning one axle triangle (FL, FR, FT or RL,
RR, RT) about the vertical through its axle midpoint moves each of its wheels perpendicular to
the axle: along its rolling direction, so without sideways slip.  With that axle steered by
delta the two axle lines meet in a point (the instantaneous centre of rotation, ICR) and, with
every member held, the one rigid motion the four rolling contacts allow is the rotation about
it.  The approach is therefore, all four wheels on the ground:

1. ``back-up``: roll straight back (axles parallel: pure rolling) far enough that a front
   steer cannot put a front rim into the wall;
2. ``steer``: turn the steered triangle by delta about its axle midpoint (members only, the
   steered wheels roll in opposite directions, the others stand);
3. ``arc``: roll backwards about the ICR by -psi (members held, wheels only);
4. ``unsteer``: turn the triangle back by -delta: the start morphology, square to the wall.

Backwards, because the front rims start at the wall.  Which triangle and which sign: the arc
must turn the robot by -psi while reversing, which puts the ICR on the side of the turn; a
front steer and a rear steer of opposite signs both do that, and the first one whose member
lengths stay inside the stroke (with ``margin``) at the largest of the tried angles is used
(the plans' start morphologies keep some members 2 mm from a stroke end, so only one sign
of each triangle's turn is open).  Every knot is the plan's start morphology (or its steered
form) fitted rigidly to the measured wheel positions, so measurement noise does not enter the
lengths.  The controller tracks the knots like a plan's (member lengths by the primitive term,
the task rows, the support rows hold every wheel to rolling).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    FL,
    FR,
    FT,
    MEMBERS,
    N_NODES,
    RL,
    RR,
    RT,
    WHEEL_NODES,
    FloatArray,
    TrussParams,
)

__all__ = ["ApproachKnot", "squaring_knots", "wheel_yaw"]

_FRONT = (FL, FR, FT)
_REAR = (RL, RR, RT)
_WHEELS = np.array(WHEEL_NODES, dtype=np.int64)


@dataclass(frozen=True)
class ApproachKnot:
    """One knot of the squaring approach: nodes (9, 3) [m], lengths (21,) [m], its step name."""

    name: str
    nodes: FloatArray
    lengths: FloatArray


def _lengths(p: FloatArray) -> FloatArray:
    return np.linalg.norm(p[MEMBERS[:, 0]] - p[MEMBERS[:, 1]], axis=1)


def _rz(a: float) -> FloatArray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s], [s, c]])


def _turn(p: FloatArray, nodes: tuple[int, ...], pivot: FloatArray, angle: float) -> FloatArray:
    """``p`` with ``nodes`` turned by ``angle`` [rad] about the vertical through ``pivot``."""
    out = p.copy()
    idx = list(nodes)
    out[idx, :2] = (p[idx, :2] - pivot[:2]) @ _rz(angle).T + pivot[:2]
    return out


def _fit(shape: FloatArray, measured: FloatArray) -> tuple[FloatArray, float]:
    """``shape`` (9, 3) moved by a yaw and a horizontal shift so that its wheel nodes fit the
    measured ones (least squares), and that yaw [rad]."""
    a = shape[_WHEELS, :2]
    b = measured[_WHEELS, :2]
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    h = (a - ca).T @ (b - cb)
    yaw = math.atan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1])
    out = shape.copy()
    out[:, :2] = (shape[:, :2] - ca) @ _rz(yaw).T + cb
    return out, yaw


def wheel_yaw(nodes: FloatArray, reference: FloatArray) -> float:
    """Yaw [rad] of the wheel nodes of ``nodes`` against those of ``reference`` (both (9, 3)),
    + counter-clockwise (nose left)."""
    return _fit(np.asarray(reference, dtype=float), np.asarray(nodes, dtype=float))[1]


def _axle_icr(p: FloatArray) -> FloatArray | None:
    """Intersection (2,) of the front and rear axle lines in the ground plane (None: parallel)."""
    f0, f1, r0, r1 = p[FL, :2], p[FR, :2], p[RL, :2], p[RR, :2]
    df, dr = f1 - f0, r1 - r0
    den = df[0] * dr[1] - df[1] * dr[0]
    if abs(den) < 1e-9 * float(np.linalg.norm(df) * np.linalg.norm(dr)):
        return None
    w = r0 - f0
    t = (w[0] * dr[1] - w[1] * dr[0]) / den
    return f0 + t * df


def _in_stroke(p: FloatArray, params: TrussParams, margin: float) -> bool:
    ln = _lengths(p)
    return bool(
        np.all(ln >= params.length_min + margin) and np.all(ln <= params.length_max - margin)
    )


def squaring_knots(
    start_shape: FloatArray,
    measured: FloatArray,
    *,
    yaw_threshold: float,
    steer_angles: tuple[float, ...] = (math.radians(10.0), math.radians(7.5), math.radians(5.0)),
    wall_clearance: float = 0.01,
    margin: float = 0.001,
    params: TrussParams = DEFAULT_PARAMS,
) -> list[ApproachKnot]:
    """The approach knots (see the module docstring) that turn a robot measured at ``measured``
    (9, 3) square to ``start_shape`` (9, 3), the plan's start configuration; [] when its yaw is
    within ``yaw_threshold`` [rad] or no steer keeps the stroke (then the plan starts as is).

    ``steer_angles`` [rad] are tried largest first; ``wall_clearance`` [m] is kept between a
    front rim and its start position ahead of it (the back-up); ``margin`` [m] from both stroke
    ends for every knot.
    """
    shape = np.asarray(start_shape, dtype=float).reshape(N_NODES, 3)
    p0, psi = _fit(shape, np.asarray(measured, dtype=float).reshape(N_NODES, 3))
    if abs(psi) <= yaw_threshold:
        return []
    # the robot's frame: forward is the start shape's heading turned by psi
    fwd = np.array([math.cos(psi), math.sin(psi)])
    sgn = 1.0 if psi > 0.0 else -1.0
    for delta in steer_angles:
        # reversing turns by -psi: front steer +sgn*delta or rear steer -sgn*delta puts the
        # ICR on the side of the turn
        for nodes, angle in ((_REAR, -sgn * delta), (_FRONT, sgn * delta)):
            out = _maneuver(p0, nodes, angle, psi, fwd, wall_clearance)
            if out is not None and all(_in_stroke(k.nodes, params, margin) for k in out):
                return out
    return []


def _maneuver(
    p0: FloatArray,
    nodes: tuple[int, ...],
    angle: float,
    psi: float,
    fwd: FloatArray,
    wall_clearance: float,
) -> list[ApproachKnot] | None:
    """The knots of one steer (``nodes`` turned by ``angle``), or None when the arc would not
    reverse."""
    axle = (nodes[0], nodes[1])
    knots: list[ApproachKnot] = []
    p = p0
    if nodes == _FRONT:
        # the front wheel that the steer moves forward gains half-track * sin(delta)
        half = 0.5 * float(np.linalg.norm(p0[FL, :2] - p0[FR, :2]))
        back = half * abs(math.sin(angle)) + wall_clearance
        p = p0.copy()
        p[:, :2] -= back * fwd
        knots.append(ApproachKnot("back-up", p, _lengths(p)))
    pivot = 0.5 * (p[axle[0]] + p[axle[1]])
    steered = _turn(p, nodes, pivot, angle)
    knots.append(ApproachKnot("steer", steered, _lengths(steered)))
    icr = _axle_icr(steered)
    if icr is None:
        return None
    arc = _turn(steered, tuple(range(N_NODES)), np.array([icr[0], icr[1], 0.0]), -psi)
    # reversing: the wheel centroid must move against the heading
    moved = arc[_WHEELS, :2].mean(axis=0) - steered[_WHEELS, :2].mean(axis=0)
    if float(moved @ fwd) > 0.0:
        return None
    knots.append(ApproachKnot("arc", arc, _lengths(arc)))
    pivot = 0.5 * (arc[axle[0]] + arc[axle[1]])
    square = _turn(arc, nodes, pivot, -angle)
    knots.append(ApproachKnot("unsteer", square, _lengths(square)))
    return knots
