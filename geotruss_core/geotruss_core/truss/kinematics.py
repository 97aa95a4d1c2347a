"""Graph kinematics: closure (eq. closure), rigidity matrix (eq. rigidity), forward kinematics.

Shapes: ``nodes`` (9, 3) m or the stacked vector ``q`` (27,) m in node order; ``lengths`` (21,) m.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .geometry import (
    DEFAULT_PARAMS,
    MEMBERS,
    N_COORDS,
    N_MEMBERS,
    N_NODES,
    FloatArray,
    TrussModelError,
    TrussParams,
)

_I = MEMBERS[:, 0]
_J = MEMBERS[:, 1]


def as_nodes(q: FloatArray) -> FloatArray:
    """Return node positions as a (9, 3) array from (9, 3) or (27,) input; checks finiteness."""
    a = np.asarray(q, dtype=float)
    if a.size != N_COORDS:
        raise TrussModelError(
            f"node positions must have 27 values (9 nodes x 3), got shape {a.shape}"
        )
    a = a.reshape(N_NODES, 3)
    if not np.isfinite(a).all():
        raise TrussModelError("node positions contain NaN or infinite values")
    return a


def validate_lengths(
    lengths: FloatArray, params: TrussParams = DEFAULT_PARAMS, *, tol: float = 1e-9
) -> FloatArray:
    """Check a member-length vector: shape (21,), finite, within stroke; returns it (float)."""
    a = np.asarray(lengths, dtype=float)
    if a.shape != (N_MEMBERS,):
        raise TrussModelError(f"member lengths must have shape (21,), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise TrussModelError("member lengths contain NaN or infinite values")
    lo, hi = params.length_min, params.length_max
    bad = np.flatnonzero((a < lo - tol) | (a > hi + tol))
    if bad.size:
        k = int(bad[0])
        raise TrussModelError(
            f"member {k} length {a[k]:.4f} m is outside its stroke; valid range "
            f"[{lo:.4f}, {hi:.4f}] m ({bad.size} member(s) out of range)"
        )
    return a


def member_vectors(q: FloatArray) -> FloatArray:
    """d_e = p_i - p_j for every member e = (i, j), shape (21, 3) [m]."""
    p = as_nodes(q)
    return p[_I] - p[_J]


def member_lengths(q: FloatArray) -> FloatArray:
    """Pin-to-pin member lengths ||p_i - p_j||, shape (21,) [m]."""
    return np.linalg.norm(member_vectors(q), axis=1)


def closure_residual(q: FloatArray, lengths: FloatArray) -> FloatArray:
    """g(q, l) = 1/2 (||p_i - p_j||^2 - l_e^2) (eq. closure), shape (21,) [m^2]."""
    d = member_vectors(q)
    return 0.5 * (np.einsum("ij,ij->i", d, d) - np.asarray(lengths, dtype=float) ** 2)


_ROWS = np.arange(N_MEMBERS)
#: flat positions in a (21, 27) matrix of member e's block at its node i and at its node j (21, 3)
_FLAT_I = _ROWS[:, None] * N_COORDS + 3 * _I[:, None] + np.arange(3)
_FLAT_J = _ROWS[:, None] * N_COORDS + 3 * _J[:, None] + np.arange(3)


def _incidence(d: FloatArray) -> FloatArray:
    """(21, 27) with row e = d_e^T at node i and -d_e^T at node j of member e = (i, j)."""
    jac = np.zeros(N_MEMBERS * N_COORDS)
    jac[_FLAT_I] = d
    jac[_FLAT_J] = -d
    return jac.reshape(N_MEMBERS, N_COORDS)


def closure_jacobian(q: FloatArray) -> FloatArray:
    """dg/dq, shape (21, 27): row e has d_e^T at node i and -d_e^T at node j [m]."""
    return _incidence(member_vectors(q))


def rigidity_matrix(q: FloatArray) -> FloatArray:
    """Normalized rigidity matrix R(q), shape (21, 27), with ldot = R qdot (eq. rigidity) [-]."""
    d = member_vectors(q)
    n = np.sqrt(np.add.reduce(d * d, axis=1))  # np.linalg.norm(d, axis=1), same sums
    if (n < 1e-9).any():
        raise TrussModelError("two connected nodes coincide: rigidity matrix undefined")
    return _incidence(d / n[:, None])  # row e: the unit member direction at i, minus it at j


def rigidity_rank(q: FloatArray, rtol: float = 1e-8) -> int:
    """Numerical rank of R(q) (21 at a regular configuration)."""
    s = np.linalg.svd(rigidity_matrix(q), compute_uv=False)
    return int(np.sum(s > rtol * s[0]))


def rigid_motion_basis(q: FloatArray) -> FloatArray:
    """Orthonormal basis of the six infinitesimal rigid motions at q, shape (27, 6)."""
    p = as_nodes(q)
    c = p.mean(axis=0)
    basis = np.zeros((N_NODES, 3, 6))
    for k in range(3):
        basis[:, k, k] = 1.0
    for k in range(3):
        axis = np.zeros(3)
        axis[k] = 1.0
        basis[:, :, 3 + k] = np.cross(axis, p - c)
    b = basis.reshape(N_COORDS, 6)
    qmat, _ = np.linalg.qr(b)
    return qmat


@dataclass(frozen=True)
class FKResult:
    """Forward kinematics result.

    nodes: (9, 3) m.  residual: max |g_e| / l_e, i.e. closure error in metres.
    iterations: Newton iterations.  time_s: wall time.
    """

    nodes: FloatArray
    residual: float
    iterations: int
    success: bool
    message: str
    time_s: float


def forward_kinematics(
    lengths: FloatArray,
    guess_nodes: FloatArray,
    *,
    params: TrussParams = DEFAULT_PARAMS,
    tol: float = 1e-12,
    max_iter: int = 50,
    check_stroke: bool = True,
) -> FKResult:
    """Node positions (9, 3) that close the truss for member lengths (21,) m (eq. closure).

    Gauss-Newton on g(q, l) = 0 with minimum-norm steps.  The rigid-body gauge (the six motions
    in the null space of R) is fixed by the guess: every step is orthogonal to the rigid motions,
    so the result is the closed configuration nearest the guess, which the caller places on its
    support (see :func:`place_on_ground` or the contact solve).  ``tol`` is on max |g_e| / l_e [m].
    """
    t0 = time.perf_counter()
    lengths = (
        validate_lengths(lengths, params) if check_stroke else np.asarray(lengths, dtype=float)
    )
    if lengths.shape != (N_MEMBERS,) or not np.all(np.isfinite(lengths)):
        raise TrussModelError(f"member lengths must be 21 finite values, got shape {lengths.shape}")
    q = as_nodes(guess_nodes).reshape(-1).copy()
    res = np.inf
    for it in range(1, max_iter + 1):
        g = closure_residual(q, lengths)
        res = float(np.max(np.abs(g) / lengths))
        if res < tol:
            return FKResult(
                q.reshape(N_NODES, 3), res, it - 1, True, "converged", time.perf_counter() - t0
            )
        jac = closure_jacobian(q)
        step, *_ = np.linalg.lstsq(jac, -g, rcond=None)
        q = q + step
    g = closure_residual(q, lengths)
    res = float(np.max(np.abs(g) / lengths))
    ok = res < tol
    msg = "converged" if ok else f"closure residual {res:.2e} m after {max_iter} iterations"
    return FKResult(q.reshape(N_NODES, 3), res, max_iter, ok, msg, time.perf_counter() - t0)


def place_on_ground(nodes: FloatArray, wheel_nodes: tuple[int, ...], height: float) -> FloatArray:
    """Rigidly move a configuration so the given wheel nodes best fit the plane z = height.

    Fixes the gauge for a support on flat ground: the least-squares plane through the wheel
    nodes is rotated to horizontal (no yaw change) and shifted to z = height.
    """
    p = as_nodes(nodes).copy()
    w = p[list(wheel_nodes)]
    c = w.mean(axis=0)
    _, _, vt = np.linalg.svd(w - c)
    n = vt[2] if vt[2, 2] > 0 else -vt[2]
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(n, z)
    s, cth = np.linalg.norm(v), float(n @ z)
    if s > 1e-12:
        k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
        rot = np.eye(3) + k + k @ k * ((1 - cth) / s**2)
        p = (p - c) @ rot.T + c
    p[:, 2] += height - p[list(wheel_nodes), 2].mean()
    return p


def center_of_mass(q: FloatArray, masses: FloatArray) -> FloatArray:
    """Centre of mass (3,) [m] of lumped node masses (9,) [kg]."""
    p = as_nodes(q)
    return masses @ p / masses.sum()
