"""Truth from the truss model alone, to test and score the estimator without the sim: member
tensions and wheel forces of a configuration in quasi-static balance, and bus-level truth
samples along a sequence of configurations (e.g. a plan's knots).

The wheel-force distribution of a support is statically indeterminate (12 unknowns, 6 equations);
the truth takes the distribution that minimises the member forces (sum of squared tensions) with
every force inside its friction cone, found by bounded least squares on the cone generators.
The real robot's distribution depends on its compliance; the estimator does not assume this one
(it recovers the forces from the member forces, whatever made them).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import lsq_linear

from geotruss_core.truss.contact import Surface, classify_phase, contact_frames
from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    N_COORDS,
    N_MEMBERS,
    N_WHEELS,
    WHEEL_NODES,
    FloatArray,
    TrussParams,
)
from geotruss_core.truss.kinematics import member_lengths, rigid_motion_basis, rigidity_matrix
from geotruss_core.truss.statics import cone_generators, gravity_wrench

from ..sensor_model import TruthSample
from .shape import base_pose
from .types import PHASE_UNKNOWN

N_FACETS = 16


@dataclass(frozen=True)
class StaticTruth:
    """tensions (21,) N; wheel_forces (4, 3) N odom (zero for lifted wheels); residual [N] of
    the nodal balance; surfaces (4,)."""

    tensions: np.ndarray
    wheel_forces: np.ndarray
    residual: float
    surfaces: tuple[Surface, ...]


def static_truth(
    nodes: np.ndarray,
    surfaces: tuple[Surface, ...],
    params: TrussParams = DEFAULT_PARAMS,
    mu: float | None = None,
    caps: dict[int, float] | None = None,
) -> StaticTruth:
    """Balanced tensions and wheel forces of ``nodes`` (9, 3) on ``surfaces`` (NONE = lifted).

    caps: wheel -> largest normal force [N] (a plan's unload knots); held by bounding each cone
    coefficient by cap / N_FACETS (every generator has a unit normal part), a subset of the
    capped cone."""
    mu = params.friction if mu is None else mu
    frames = contact_frames(nodes, surfaces)
    rmat = rigidity_matrix(nodes)
    wg = gravity_wrench(params)
    cone = np.zeros((N_COORDS, len(frames) * N_FACETS))
    gens = []
    for k, f in enumerate(frames):
        g = cone_generators(f.normal, f.rolling, f.lateral, 0.95 * mu, N_FACETS)
        gens.append(g)
        cone[3 * f.node : 3 * f.node + 3, k * N_FACETS : (k + 1) * N_FACETS] = g
    n_t = rmat.shape[0]
    a_eq = np.hstack([-rmat.T, cone])
    weight = 1e4
    a = np.vstack([weight * a_eq, np.hstack([np.eye(n_t), np.zeros((n_t, cone.shape[1]))])])
    b = np.concatenate([-weight * wg, np.zeros(n_t)])
    lo = np.concatenate([np.full(n_t, -np.inf), np.zeros(cone.shape[1])])
    hi = np.full(a.shape[1], np.inf)
    for k, f in enumerate(frames):
        if caps and f.wheel in caps:
            hi[n_t + k * N_FACETS : n_t + (k + 1) * N_FACETS] = caps[f.wheel] / N_FACETS
    sol = lsq_linear(a, b, bounds=(lo, hi), lsmr_tol="auto", tol=1e-12)
    coef = sol.x[n_t:].reshape(len(frames), N_FACETS)
    forces = np.zeros((N_WHEELS, 3))
    for f, g, c in zip(frames, gens, coef, strict=True):
        forces[f.wheel] = g @ c
    forces = _equilibrated(nodes, forces, [f.wheel for f in frames], wg)
    # tensions exactly balancing these wheel forces and gravity (least squares, 27 x 21)
    rhs = -wg.copy()
    for f in frames:
        rhs[3 * f.node : 3 * f.node + 3] -= forces[f.wheel]
    tension, *_ = np.linalg.lstsq(-rmat.T, rhs, rcond=None)
    resid = float(np.max(np.abs(-rmat.T @ tension - rhs)))
    return StaticTruth(tension, forces, resid, tuple(surfaces))


def _equilibrated(
    nodes: np.ndarray, forces: np.ndarray, wheels: list[int], wg: np.ndarray
) -> np.ndarray:
    """Wheel forces (4, 3) corrected by the least change that makes them balance gravity ``wg``
    (27,) exactly (net force and moment zero: no rigid motion does work)."""
    v = rigid_motion_basis(nodes)
    c = np.zeros((N_COORDS, 3 * len(wheels)))
    for k, w in enumerate(wheels):
        node = WHEEL_NODES[w]
        c[3 * node : 3 * node + 3, 3 * k : 3 * k + 3] = np.eye(3)
    lam = np.concatenate([forces[w] for w in wheels]) if wheels else np.zeros(0)
    err = v.T @ (c @ lam + wg)
    lam = lam - np.linalg.pinv(v.T @ c) @ err
    out = np.zeros_like(forces)
    for k, w in enumerate(wheels):
        out[w] = lam[3 * k : 3 * k + 3]
    return out


def wheel_rolling_angles(
    prev_nodes: np.ndarray,
    nodes: np.ndarray,
    surfaces: tuple[Surface, ...],
    prev_angles: np.ndarray,
    params: TrussParams = DEFAULT_PARAMS,
) -> np.ndarray:
    """Wheel angles after moving from ``prev_nodes`` to ``nodes``: a wheel in contact turns by its
    node's displacement along the rolling direction over r; a lifted wheel does not turn."""
    out = np.array(prev_angles, dtype=float)
    frames = {f.wheel: f for f in contact_frames(prev_nodes, surfaces)}
    for w, f in frames.items():
        d = nodes[WHEEL_NODES[w]] - prev_nodes[WHEEL_NODES[w]]
        out[w] += float(f.rolling @ d) / params.wheel_radius
    return out


@dataclass(frozen=True)
class TruthRecord:
    """What the estimator should find at one sample: nodes (9, 3) m odom; surfaces (4,);
    contact (4,) bool (touching a surface); wheel_forces (4, 3) N odom; phase (ContactPhase
    value or 255); position (3,) m and rotation (3, 3) of base_link in odom; knot index."""

    stamp: float
    nodes: FloatArray
    surfaces: tuple[Surface, ...]
    contact: np.ndarray
    wheel_forces: FloatArray
    phase: int
    position: FloatArray
    rotation: FloatArray
    knot: int


@dataclass(frozen=True)
class KnotTruth:
    """One configuration of a truth trajectory: nodes (9, 3) m odom, surfaces (4,), caps: wheel
    -> largest normal force [N] (empty: none)."""

    nodes: FloatArray
    surfaces: tuple[Surface, ...]
    caps: dict[int, float]


def knot_duration(
    prev: FloatArray, nodes: FloatArray, params: TrussParams = DEFAULT_PARAMS
) -> float:
    """Time the robot needs between two configurations at its rated speeds [s]: the largest
    member length change over the rated member rate, or the largest wheel travel over the rated
    rim speed, whichever is longer."""
    dl = float(np.max(np.abs(member_lengths(nodes) - member_lengths(prev))))
    dw = float(np.max(np.linalg.norm(nodes[list(WHEEL_NODES)] - prev[list(WHEEL_NODES)], axis=1)))
    return max(dl / params.member_rate_max, dw / (params.wheel_radius * params.wheel_speed_max))


def knot_trajectory(
    knots: Sequence[KnotTruth],
    period: float = 0.02,
    hold: int | None = None,
    min_hold: int = 5,
    params: TrussParams = DEFAULT_PARAMS,
) -> list[tuple[TruthSample, TruthRecord]]:
    """Truth samples along configurations reached one after the other, each held for ``hold``
    control periods [s: ``period``], or (``hold`` None) for as many periods as the robot takes
    to get there at its rated speeds (:func:`knot_duration`, at least ``min_hold``), so that
    agreement fractions weigh each support by its time as a real climb does.  The configuration
    steps to each knot at once (loads included); member rates are the length change over the
    hold; wheel angles turn by the rolling of the stance wheels (lifted wheels keep theirs)."""
    if (hold is not None and hold < 1) or period <= 0 or min_hold < 1:
        raise ValueError(f"hold and min_hold must be >= 1 and period > 0, got {hold}, {period}")
    out: list[tuple[TruthSample, TruthRecord]] = []
    angles = np.zeros(N_WHEELS)
    prev_nodes, prev_surf = knots[0].nodes, knots[0].surfaces
    prev_len = member_lengths(prev_nodes)
    stamp = 0.0
    for k, knot in enumerate(knots):
        nodes, surfaces = knot.nodes, knot.surfaces
        n_hold = hold or max(
            min_hold, int(np.ceil(knot_duration(prev_nodes, nodes, params) / period))
        )
        both = tuple(
            s if (s != Surface.NONE and surfaces[w] != Surface.NONE) else Surface.NONE
            for w, s in enumerate(prev_surf)
        )
        angles = wheel_rolling_angles(prev_nodes, nodes, both, angles, params)
        lengths = member_lengths(nodes)
        rates = (lengths - prev_len) / (n_hold * period)
        truth = static_truth(nodes, surfaces, params, caps=knot.caps)
        phase = classify_phase(tuple(surfaces))
        position, rotation = base_pose(nodes)
        contact = np.array([s != Surface.NONE for s in surfaces])
        for _ in range(n_hold):
            stamp += period
            sample = TruthSample(
                stamp, lengths, truth.tensions, rates, angles.copy(), np.zeros(N_WHEELS)
            )
            record = TruthRecord(
                stamp,
                nodes,
                tuple(surfaces),
                contact,
                truth.wheel_forces,
                PHASE_UNKNOWN if phase is None else int(phase),
                position,
                rotation,
                k,
            )
            out.append((sample, record))
        prev_nodes, prev_surf, prev_len = nodes, surfaces, lengths
    return out


__all__ = [
    "N_MEMBERS",
    "KnotTruth",
    "StaticTruth",
    "TruthRecord",
    "knot_duration",
    "knot_trajectory",
    "static_truth",
    "wheel_rolling_angles",
]
