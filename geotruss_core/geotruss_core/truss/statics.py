"""Quasi-static load balance and the load multiplier beta* (eq. static_balance).

Sign convention: ``tension`` t_e > 0 pulls the member's end nodes together.  The paper's member
force f is the nodal force coefficient, f = -t, so  R^T f + J_c^T lambda + beta w_g = 0  reads
``-R^T t + J_c^T lambda + beta w_g = 0`` here.  Contact forces lambda lie in linearised friction
cones spanned by ``n_facets`` generators  n + mu (cos th t + sin th l).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import linprog

from .contact import Surface, contact_frames
from .geometry import (
    DEFAULT_PARAMS,
    N_COORDS,
    N_MEMBERS,
    FloatArray,
    TrussModelError,
    TrussParams,
    node_masses,
)
from .kinematics import rigidity_matrix
from .lp_highs import solve_equality_lp

BETA_CAP = 100.0  # beta is reported as at most this (a support that needs no member force)


def gravity_wrench(params: TrussParams = DEFAULT_PARAMS) -> FloatArray:
    """Nominal nodal gravity forces w_g, shape (27,) [N]."""
    w = np.zeros((9, 3))
    w[:, 2] = -node_masses(params) * params.gravity
    return w.reshape(-1)


def cone_generators(
    frame_normal: FloatArray, t: FloatArray, lat: FloatArray, mu: float, n_facets: int
) -> FloatArray:
    """Generators of the linearised friction cone, shape (3, n_facets), world frame."""
    th = 2.0 * np.pi * np.arange(n_facets) / n_facets
    return frame_normal[:, None] + mu * (np.outer(t, np.cos(th)) + np.outer(lat, np.sin(th)))


@dataclass(frozen=True)
class LoadResult:
    """beta* and the forces at the optimum.

    beta: load multiplier [-] (0 when no equilibrium exists at all, capped at BETA_CAP).
    tension: (21,) member tensions [N] (+ tension).  contact_forces: (nc, 3) world-frame forces
    on the wheels [N], in the order of the active wheels.  wheels: indices of the active wheels.
    """

    beta: float
    tension: FloatArray
    contact_forces: FloatArray
    wheels: tuple[int, ...]
    success: bool
    message: str
    time_s: float


_Bounds = list[tuple[float | None, float | None]]


def _lp_data(
    nodes: FloatArray,
    surfaces: tuple[Surface, ...],
    params: TrussParams,
    force_limit: float,
    mu: float,
    n_facets: int,
) -> tuple[list[Any], list[FloatArray], Any, _Bounds, Any]:
    if n_facets < 3:
        raise TrussModelError(f"friction cone needs at least 3 facets, got {n_facets}")
    if not (np.isfinite(mu) and mu >= 0):
        raise TrussModelError(f"friction coefficient must be finite and >= 0, got {mu}")
    if not (np.isfinite(force_limit) and force_limit > 0):
        raise TrussModelError(f"member force limit must be finite and > 0 N, got {force_limit}")
    frames = contact_frames(nodes, surfaces)
    rmat = rigidity_matrix(nodes)
    nc = len(frames)
    cone = np.zeros((N_COORDS, nc * n_facets))
    gens = []
    for k, f in enumerate(frames):
        g = cone_generators(f.normal, f.rolling, f.lateral, mu, n_facets)
        gens.append(g)
        cone[3 * f.node : 3 * f.node + 3, k * n_facets : (k + 1) * n_facets] = g
    wg = gravity_wrench(params)
    a_eq = np.hstack([-rmat.T, cone, wg[:, None]])
    nvar = a_eq.shape[1]
    bounds: _Bounds = [(-force_limit, force_limit)] * N_MEMBERS
    bounds += [(0.0, None)] * (nc * n_facets)
    bounds.append((0.0, BETA_CAP))
    cost = np.zeros(nvar)
    cost[-1] = -1.0
    return frames, gens, a_eq, bounds, cost


def load_multiplier(
    nodes: FloatArray,
    surfaces: tuple[Surface, ...],
    params: TrussParams = DEFAULT_PARAMS,
    *,
    force_limit: float | None = None,
    mu: float | None = None,
    n_facets: int = 8,
) -> LoadResult:
    """Largest gravity scale beta with an admissible equilibrium (eq. static_balance), HiGHS LP
    (given to HiGHS directly, :mod:`.lp_highs`).

    force_limit: |t_e| bound [N] (default params.member_force_max); mu: friction coefficient
    (default params.friction); n_facets: generators per linearised cone (>= 8 recommended).
    """
    t0 = time.perf_counter()
    fl = params.member_force_max if force_limit is None else float(force_limit)
    m = params.friction if mu is None else float(mu)
    frames, gens, a_eq, bounds, cost = _lp_data(nodes, surfaces, params, fl, m, n_facets)
    lower = np.array([-np.inf if lo is None else lo for lo, _ in bounds])
    upper = np.array([np.inf if hi is None else hi for _, hi in bounds])
    res = solve_equality_lp(cost, a_eq, np.zeros(N_COORDS), lower, upper)
    if not res.optimal or res.x is None:
        return LoadResult(
            0.0,
            np.zeros(N_MEMBERS),
            np.zeros((len(frames), 3)),
            tuple(f.wheel for f in frames),
            False,
            f"HiGHS: {res.message}",
            time.perf_counter() - t0,
        )
    x = res.x
    c = x[N_MEMBERS:-1].reshape(len(frames), n_facets)
    forces = np.array([g @ ck for g, ck in zip(gens, c, strict=True)]).reshape(len(frames), 3)
    return LoadResult(
        float(x[-1]),
        x[:N_MEMBERS].copy(),
        forces,
        tuple(f.wheel for f in frames),
        True,
        "optimal",
        time.perf_counter() - t0,
    )


def load_multiplier_dual(
    nodes: FloatArray,
    surfaces: tuple[Surface, ...],
    params: TrussParams = DEFAULT_PARAMS,
    *,
    force_limit: float | None = None,
    mu: float | None = None,
    n_facets: int = 8,
) -> float:
    """beta* from the dual LP, an independent formulation used to check :func:`load_multiplier`.

    Primal: max beta s.t. A x = 0, -F <= t <= F, c >= 0, 0 <= beta <= cap.  Its dual is a
    virtual-work statement: find nodal velocities v (27) minimising
    F * ||(-R v)||_1 + cap * max(0, 1 - w_g.v) subject to every cone generator doing
    non-negative work, (J_c^T g)^T v >= 0 ... written as the LP below with v, s (21), z >= 0.
    """
    fl = params.member_force_max if force_limit is None else float(force_limit)
    m = params.friction if mu is None else float(mu)
    _, _, a_eq, _, _ = _lp_data(nodes, surfaces, params, fl, m, n_facets)
    a_t = a_eq[:, :N_MEMBERS]  # -R^T
    a_c = a_eq[:, N_MEMBERS:-1]
    wg = a_eq[:, -1]
    nv, ns = N_COORDS, N_MEMBERS
    # variables: v (27, free), s (21, >= |A_t^T v|), z (1, >= 1 - w_g.v, >= 0)
    # min F sum(s) + cap z
    # s.t. A_t^T v - s <= 0 ; -A_t^T v - s <= 0 ; A_c^T v >= 0 ; w_g.v + z >= 1
    # (Lagrange dual of the primal max -c^T x with y = v; strong duality gives equal optima.)
    cost = np.concatenate([np.zeros(nv), fl * np.ones(ns), [BETA_CAP]])
    rows = [
        np.hstack([a_t.T, -np.eye(ns), np.zeros((ns, 1))]),
        np.hstack([-a_t.T, -np.eye(ns), np.zeros((ns, 1))]),
        np.hstack([-a_c.T, np.zeros((a_c.shape[1], ns)), np.zeros((a_c.shape[1], 1))]),
        np.hstack([-wg[None, :], np.zeros((1, ns)), -np.ones((1, 1))]),
    ]
    b_ub = np.concatenate([np.zeros(2 * ns), np.zeros(a_c.shape[1]), [-1.0]])
    bounds = [(None, None)] * nv + [(0.0, None)] * ns + [(0.0, None)]
    res = linprog(cost, A_ub=np.vstack(rows), b_ub=b_ub, bounds=bounds, method="highs")
    if res.status == 2:  # dual infeasible <=> primal unbounded (cannot happen: beta capped)
        raise TrussModelError("dual LP infeasible")
    if res.status != 0:
        raise TrussModelError(f"dual LP failed: {res.message}")
    return float(res.fun)
