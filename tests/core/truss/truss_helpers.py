"""Numerical helpers of the truss-model tests: finite differences and test configurations."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from geotruss_core.truss.contact import ContactPhase, Surface, rolling_constraints
from geotruss_core.truss.kinematics import member_lengths, rigidity_matrix

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SupportConfig:
    """A configuration to test on: nodes (9, 3) m, lengths (21,) m, its support surfaces."""

    name: str
    nodes: FloatArray
    lengths: FloatArray
    surfaces: tuple[Surface, ...]
    height: float
    phase: ContactPhase
    friction: float = 0.8


def fd_jacobian(
    f: Callable[[FloatArray], FloatArray], x: FloatArray, h: float = 1e-6
) -> FloatArray:
    """Central finite-difference Jacobian of f at x (x flattened), shape (len(f(x)), x.size)."""
    x = np.asarray(x, dtype=float).reshape(-1)
    f0 = np.asarray(f(x), dtype=float).reshape(-1)
    jac = np.zeros((f0.size, x.size))
    for k in range(x.size):
        e = np.zeros_like(x)
        e[k] = h
        jac[:, k] = (np.asarray(f(x + e)).reshape(-1) - np.asarray(f(x - e)).reshape(-1)) / (2 * h)
    return jac


def null_space(a: FloatArray, rtol: float = 1e-10) -> FloatArray:
    """Orthonormal basis of the null space of a (columns)."""
    if a.shape[0] == 0:
        return np.eye(a.shape[1])
    _, s, vt = np.linalg.svd(a)
    rank = int(np.sum(s > rtol * max(s[0], 1.0)))
    return vt[rank:].T


def constrained_motion(
    q0: FloatArray, surfaces: tuple[Surface, ...], u: FloatArray, eps: float
) -> FloatArray:
    """Configuration reached from q0 by the input u = [ldot (21), omega (4)] applied for time eps,
    by solving the finite (not linearised) truss closure with the rolling constraints of q0:

        ||p_i - p_j|| = l_e(q0) + eps ldot_e,     A(q0) (q - q0) = eps B(q0) omega.

    Gauss-Newton on the stacked residual; returns q (27,).  This is the forward kinematics of the
    supported truss, independent of the pseudo-inverse in ``input_map``.
    """
    q0 = np.asarray(q0, dtype=float).reshape(-1)
    a, b = rolling_constraints(q0, surfaces)
    l0 = member_lengths(q0)
    ldot, omega = u[:21], u[21:]
    q = q0.copy()
    for _ in range(30):
        res = np.concatenate([member_lengths(q) - l0 - eps * ldot, a @ (q - q0) - eps * b @ omega])
        if np.max(np.abs(res)) < 1e-15:
            break
        jac = np.vstack([rigidity_matrix(q), a])
        q = q - np.linalg.lstsq(jac, res, rcond=None)[0]
    return q
