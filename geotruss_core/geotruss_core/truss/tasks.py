"""Task outputs y = h(q), the input map G_sigma = J_y K_sigma (eq. global_map) and alpha*.

Task output y (12,), in this order (:data:`TASK_NAMES`):
  0-2  centre of mass x, y, z [m]
  3-5  body angular velocity components wx, wy, wz [rad/s] (rates only: orientation of the shared
       middle triangle, the truss's central cell, taken as the body frame)
  6-7  front axle midpoint x, z [m];   8-9 rear axle midpoint x, z [m]
  10   front lateral span |FL-FR| [m]; 11 rear lateral span |RL-RR| [m]
The orientation rows are rates (a rigid fit of the middle triangle's node velocities), so J_y is
the Jacobian of a local chart; everything else is the Jacobian of a position function.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray
from scipy.linalg.lapack import dgeqrf, dorgqr, dtrcon, dtrtrs
from scipy.optimize import linprog

from .contact import PHASE_SURFACES, ContactPhase, Surface, surface_normal
from .geometry import (
    DEFAULT_PARAMS,
    FL,
    FR,
    MB,
    MEMBERS,
    ML,
    MR,
    N_COORDS,
    N_INPUTS,
    N_MEMBERS,
    N_NODES,
    N_WHEELS,
    RL,
    RR,
    WHEEL_AXLE_MEMBER,
    WHEEL_NODES,
    FloatArray,
    TrussModelError,
    TrussParams,
    node_masses,
)
from .kinematics import as_nodes, rigidity_matrix

TASK_NAMES: tuple[str, ...] = (
    "com_x",
    "com_y",
    "com_z",
    "omega_x",
    "omega_y",
    "omega_z",
    "front_axle_x",
    "front_axle_z",
    "rear_axle_x",
    "rear_axle_z",
    "front_span",
    "rear_span",
)
N_TASK = len(TASK_NAMES)
_T = {n: k for k, n in enumerate(TASK_NAMES)}

#: Task speed scale [m/s].  Chosen before measuring: a slow, deliberate climbing speed, three
#: times the member rate limit, so that a member-only motion cannot reach it while a wheel can.
TASK_SPEED = 0.02

#: Desired task velocity of each support phase (zero-valued entries are held, not free).
#: Components not listed are free.  Reasons:
#: - ground / front-top / top: the robot drives toward (and over) the step at TASK_SPEED while
#:   its centre-of-mass height, attitude and spans are held: locomotion, no reshaping needed.
#: - front wall: the front axle rises along the wall at TASK_SPEED while the body attitude and
#:   both spans are held: the front must be lifted by reshaping the truss and rolling the front
#:   wheels up the wall, not by tilting the whole robot back.
#: - rear wall: the same for the rear axle, with the front wheels on top.
DESIRED_TASK_VELOCITY: dict[ContactPhase, dict[str, float]] = {
    ContactPhase.GROUND: {
        "com_x": TASK_SPEED,
        "com_z": 0.0,
        "omega_x": 0.0,
        "omega_y": 0.0,
        "omega_z": 0.0,
        "front_span": 0.0,
        "rear_span": 0.0,
    },
    ContactPhase.FRONT_WALL: {
        "front_axle_z": TASK_SPEED,
        "com_y": 0.0,
        "omega_x": 0.0,
        "omega_y": 0.0,
        "omega_z": 0.0,
        "front_span": 0.0,
        "rear_span": 0.0,
    },
    ContactPhase.FRONT_TOP: {
        "com_x": TASK_SPEED,
        "com_z": 0.0,
        "omega_x": 0.0,
        "omega_y": 0.0,
        "omega_z": 0.0,
        "front_span": 0.0,
        "rear_span": 0.0,
    },
    ContactPhase.REAR_WALL: {
        "rear_axle_z": TASK_SPEED,
        "com_y": 0.0,
        "omega_x": 0.0,
        "omega_y": 0.0,
        "omega_z": 0.0,
        "front_span": 0.0,
        "rear_span": 0.0,
    },
    ContactPhase.TOP: {
        "com_x": TASK_SPEED,
        "com_z": 0.0,
        "omega_x": 0.0,
        "omega_y": 0.0,
        "omega_z": 0.0,
        "front_span": 0.0,
        "rear_span": 0.0,
    },
}


#: Tolerance on held task components in alpha* [m/s or rad/s]: 5 % of the task speed.
HOLD_BAND = 0.05 * TASK_SPEED


def desired_task_velocity(phase: ContactPhase) -> tuple[NDArray[np.int64], FloatArray]:
    """(indices into y, desired ydot values) of a phase's task."""
    spec = DESIRED_TASK_VELOCITY[phase]
    idx = np.array([_T[k] for k in spec], dtype=np.int64)
    return idx, np.array(list(spec.values()))


# --- the controller's per-cycle model -----------------------------------------------------------
# task_outputs, task_jacobian, contact_rows and input_map run in the controller's 50 Hz cycle.
# What does not depend on q is computed once per parameter set (node masses, the constant rows of
# J_y; TrussParams is frozen, hence hashable), the rest is vectorised; the numbers are those of
# the straightforward formulation (tests/core/truss/test_truss_fast_paths.py checks them against it
# to 1e-12).

_TRI = np.array([ML, MR, MB], dtype=np.int64)  # the middle triangle (body frame)
#: coefficient of node a's fit block in node b's angular-velocity block: delta_ab - 1/3
_TRI_COEF = np.eye(3) - 1.0 / 3.0
#: (row of J_y, node i, node j) of the two span outputs |p_i - p_j|
_SPANS = ((10, FL, FR), (11, RL, RR))
#: columns of J_y (27 = node-major q) of the middle triangle's nodes (9,)
_TRI_COLS = (3 * _TRI[:, None] + np.arange(3)).reshape(-1)
#: vec([r]x) = _SKEW @ r, [r]x (3, 3) the cross-product matrix (row-major), [r]x v = r x v
_SKEW = np.zeros((9, 3))
_SKEW[[1, 2, 3, 5, 6, 7], [2, 1, 2, 0, 1, 0]] = [-1.0, 1.0, 1.0, -1.0, -1.0, 1.0]
_SKEW.setflags(write=False)
#: Smallest det(J) / tr(J)^3 of the middle triangle's inertia J for which the rigid fit uses
#: J's adjugate: at most 1/32 (equilateral), 0.029 for the nominal triangle; at 1e-4, J's
#: condition number is below ~1e3, so the adjugate loses < 1e-13 (relative) against the
#: pseudo-inverse of S.  A thinner (near collinear) triangle takes the pseudo-inverse.
_FIT_DET_MIN = 1e-4


@functools.lru_cache(maxsize=16)
def _mass_data(params: TrussParams) -> tuple[FloatArray, float]:
    """(node masses (9,), total) of a parameter set; the array is read-only (shared)."""
    m = node_masses(params)
    m.setflags(write=False)
    return m, float(m.sum())


@functools.lru_cache(maxsize=16)
def _task_jacobian_template(params: TrussParams) -> FloatArray:
    """The q-independent rows of J_y as (12, 9, 3): CoM rows and axle-midpoint rows (read-only)."""
    m, total = _mass_data(params)
    jac = np.zeros((N_TASK, N_NODES, 3))
    for k in range(3):
        jac[k, :, k] = m / total
    for row, (i, j) in ((6, (FL, FR)), (8, (RL, RR))):
        jac[row, i, 0] = jac[row, j, 0] = 0.5
        jac[row + 1, i, 2] = jac[row + 1, j, 2] = 0.5
    jac.setflags(write=False)
    return jac


def task_outputs(q: FloatArray, params: TrussParams = DEFAULT_PARAMS) -> FloatArray:
    """Position part of y (12,): orientation entries are 0 (they exist as rates only)."""
    p = as_nodes(q)
    m, total = _mass_data(params)
    cx, cy, cz = (m @ p / total).tolist()
    # the rest from a few scalars (Python floats: less overhead than array ops on 2-vectors);
    # the spans' squared norms summed as einsum sums three terms, (x^2 + z^2) + y^2
    pts = p.tolist()
    fl, fr, rl, rr = pts[FL], pts[FR], pts[RL], pts[RR]
    fx, fy, fz = fl[0] - fr[0], fl[1] - fr[1], fl[2] - fr[2]
    rx, ry, rz = rl[0] - rr[0], rl[1] - rr[1], rl[2] - rr[2]
    return np.array(
        [
            cx,
            cy,
            cz,
            0.0,
            0.0,
            0.0,
            0.5 * (fl[0] + fr[0]),
            0.5 * (fl[2] + fr[2]),
            0.5 * (rl[0] + rr[0]),
            0.5 * (rl[2] + rr[2]),
            math.sqrt((fx * fx + fz * fz) + fy * fy),
            math.sqrt((rx * rx + rz * rz) + ry * ry),
        ]
    )


def inertia_inverse(r: FloatArray) -> FloatArray | None:
    """J^-1 (3, 3) of J = sum_n (|r_n|^2 I - r_n r_n^T), the unit-mass inertia of points r (k, 3)
    [m] about their centroid (r centred), by the adjugate; None when J is badly conditioned
    (det J <= 1e-4 tr(J)^3: the points are close to collinear).

    J = S^T S for S the stacked -[r_n]x, so the least-squares rigid fit of point velocities v_n,
    v_n - v_c = -[r_n]x w, is w = S^+ (v - v_c) = J^-1 sum_n [r_n]x v_n (sum_n r_n = 0).
    """
    (p00, p01, p02), (_, p11, p12), (_, _, p22) = (r.T @ r).tolist()
    j00, j11, j22 = p11 + p22, p00 + p22, p00 + p11
    j01, j02, j12 = -p01, -p02, -p12
    c00 = j11 * j22 - j12 * j12
    c01 = j02 * j12 - j01 * j22
    c02 = j01 * j12 - j02 * j11
    c11 = j00 * j22 - j02 * j02
    c12 = j01 * j02 - j00 * j12
    c22 = j00 * j11 - j01 * j01
    det = j00 * c00 + j01 * c01 + j02 * c02
    tr = j00 + j11 + j22
    if not det > _FIT_DET_MIN * tr * tr * tr:  # also catches NaN
        return None
    return np.array([[c00, c01, c02], [c01, c11, c12], [c02, c12, c22]]) / det


def _rigid_fit_pinv(r: FloatArray) -> FloatArray:
    """The fit blocks (3, 3 nodes, 3) of the angular velocity from the pseudo-inverse of the
    stacked -[r_n]x (9, 3); used for a (near) collinear middle triangle."""
    s = np.zeros((3, 3, 3))
    s[:, 0, 1], s[:, 0, 2] = r[:, 2], -r[:, 1]
    s[:, 1, 0], s[:, 1, 2] = -r[:, 2], r[:, 0]
    s[:, 2, 0], s[:, 2, 1] = r[:, 1], -r[:, 0]
    sp = np.linalg.pinv(s.reshape(9, 3)).reshape(3, 3, 3)  # (3, a, 3): block of node a
    c = _TRI_COEF
    # node b's block: sum over a of (delta_ab - 1/3) * block_a, summed in the order a = 0, 1, 2
    return (
        c[0][None, :, None] * sp[:, 0:1, :]
        + c[1][None, :, None] * sp[:, 1:2, :]
        + c[2][None, :, None] * sp[:, 2:3, :]
    )


def task_jacobian(q: FloatArray, params: TrussParams = DEFAULT_PARAMS) -> FloatArray:
    """J_y(q), shape (12, 27): ydot = J_y qdot."""
    return _task_jacobian(as_nodes(q), params)


def _task_jacobian(p: FloatArray, params: TrussParams) -> FloatArray:
    """:func:`task_jacobian` of checked node positions ``p`` (9, 3)."""
    jac = _task_jacobian_template(params).reshape(N_TASK, N_COORDS).copy()
    # angular velocity of the middle triangle: least-squares rigid fit of its node velocities,
    # w = J^-1 sum_n [r_n]x v_n (see inertia_inverse): node n's block J^-1 [r_n]x
    tri = p[_TRI]
    r = tri - tri.sum(axis=0) / 3.0  # (3, 3): r_n (the same sums as mean(axis=0))
    jinv = inertia_inverse(r)
    if jinv is None:
        fit = _rigid_fit_pinv(r)  # (3, node, 3)
    else:
        fit = (jinv @ (r @ _SKEW.T).reshape(3, 3, 3)).transpose(1, 0, 2)
    jac[3:6, _TRI_COLS] = fit.reshape(3, 9)
    pts = p.tolist()
    for row, i, j in _SPANS:  # unit vector u of FL - FR / RL - RR: +u at i, -u at j
        dx, dy, dz = pts[i][0] - pts[j][0], pts[i][1] - pts[j][1], pts[i][2] - pts[j][2]
        n = math.sqrt((dx * dx + dz * dz) + dy * dy)  # einsum's order, as in task_outputs
        ux, uy, uz = dx / n, dy / n, dz / n
        jac[row, 3 * i : 3 * i + 3] = ux, uy, uz
        jac[row, 3 * j : 3 * j + 3] = -ux, -uy, -uz
    return jac


@dataclass(frozen=True)
class ContactRows:
    """Contact frames and rolling rows of the wheels in contact, in one array pass.

    The same quantities as :func:`geotruss_core.truss.contact.contact_frames` (frames) and
    :func:`~geotruss_core.truss.contact.rolling_constraints` (A, B).  wheels: (nc,) wheel
    index of each contact, in wheel order; surfaces: (nc,) its Surface; frames: (nc, 3, 3) rows
    normal n, rolling direction t, lateral direction l (unit); A: (3 nc, 27) rows (n, t, l) of
    each contact at its node [-]; B: (3 nc, 4) r on the rolling row of each contact [m].
    """

    wheels: tuple[int, ...]
    surfaces: tuple[Surface, ...]
    frames: FloatArray
    A: FloatArray
    B: FloatArray

    @property
    def nodes(self) -> tuple[int, ...]:
        return tuple(WHEEL_NODES[w] for w in self.wheels)


_NORMALS = {s: surface_normal(s) for s in (Surface.GROUND, Surface.WALL, Surface.TOP)}
_NORMAL_XYZ = {s: tuple(n.tolist()) for s, n in _NORMALS.items()}
_AXLE_I = tuple(int(MEMBERS[WHEEL_AXLE_MEMBER[w]][0]) for w in range(N_WHEELS))
_AXLE_J = tuple(int(MEMBERS[WHEEL_AXLE_MEMBER[w]][1]) for w in range(N_WHEELS))
_WHEEL_NODE = np.array(WHEEL_NODES, dtype=np.int64)


def contact_rows(
    q: FloatArray, surfaces: tuple[Surface, ...], params: TrussParams = DEFAULT_PARAMS
) -> ContactRows:
    """:class:`ContactRows` of the wheels whose surface is not NONE (same rules and errors as
    :func:`~geotruss_core.truss.contact.contact_frames`): t = axle x n / |axle x n|,
    l = n x t, the axle along the wheel's bottom member pointing left."""
    if len(surfaces) != N_WHEELS:
        raise TrussModelError(f"need one surface per wheel (4), got {len(surfaces)}")
    return _contact_rows(as_nodes(q), surfaces, params)


def _contact_rows(p: FloatArray, surfaces: tuple[Surface, ...], params: TrussParams) -> ContactRows:
    """:func:`contact_rows` of checked node positions ``p`` (9, 3) and four surfaces.

    The frames are a few scalars per wheel: computed with Python floats, then written into the
    rows at once.  The operations are those of the vectorised formulation, in its order (the
    squared norms summed as numpy's einsum sums three terms: (x^2 + z^2) + y^2), so the frames
    are bitwise the same.
    """
    wheels = tuple(w for w, s in enumerate(surfaces) if s != Surface.NONE)
    surf = tuple(Surface(surfaces[w]) if surfaces[w] in _NORMALS else surfaces[w] for w in wheels)
    normals = [_NORMAL_XYZ[s] if s in _NORMAL_XYZ else surface_normal(s).tolist() for s in surf]
    nc = len(wheels)
    pts = p.tolist()
    out = []
    for w, (nx, ny, nz) in zip(wheels, normals, strict=True):
        pi, pj = pts[_AXLE_I[w]], pts[_AXLE_J[w]]  # FL - FR or RL - RR: points left
        ax, ay, az = pi[0] - pj[0], pi[1] - pj[1], pi[2] - pj[2]
        na = math.sqrt((ax * ax + az * az) + ay * ay)
        ax, ay, az = ax / na, ay / na, az / na
        tx, ty, tz = ay * nz - az * ny, az * nx - ax * nz, ax * ny - ay * nx  # t = a x n
        nt = math.sqrt((tx * tx + tz * tz) + ty * ty)
        if nt < 1e-6:
            raise TrussModelError(f"wheel {w} axle is normal to its contact surface: cannot roll")
        tx, ty, tz = tx / nt, ty / nt, tz / nt
        lat = (ny * tz - nz * ty, nz * tx - nx * tz, nx * ty - ny * tx)  # l = n x t
        out.append(((nx, ny, nz), (tx, ty, tz), lat))
    frames = np.array(out, dtype=float).reshape(nc, 3, 3)
    amat, bmat = _rolling_rows(frames, wheels, params.wheel_radius)
    return ContactRows(wheels, surf, frames, amat, bmat)


@functools.lru_cache(maxsize=64)
def _rolling_layout(wheels: tuple[int, ...]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Flat positions of the frame entries in A (3 nc, 27) (nc, 3, 3) and of the rolling
    entries in B (3 nc, 4) (nc,) of contacts at ``wheels`` (read-only)."""
    k = np.arange(len(wheels), dtype=np.int64)
    node = _WHEEL_NODE[np.array(wheels, dtype=np.int64)]
    # A[3k + d, 3 node_k + c] = frames[k, d, c]
    a = (3 * k[:, None, None] + np.arange(3)[None, :, None]) * N_COORDS + (
        3 * node[:, None, None] + np.arange(3)[None, None, :]
    )
    b = (3 * k + 1) * N_WHEELS + np.array(wheels, dtype=np.int64)  # B[3k + 1, w_k] = r
    a.setflags(write=False)
    b.setflags(write=False)
    return a, b


def _rolling_rows(
    frames: FloatArray, wheels: tuple[int, ...], radius: float
) -> tuple[FloatArray, FloatArray]:
    """(A (3 nc, 27), B (3 nc, 4)) of the contact frames (nc, 3, 3) at ``wheels``."""
    nc = len(wheels)
    amat = np.zeros(3 * nc * N_COORDS)
    bmat = np.zeros(3 * nc * N_WHEELS)
    if nc:
        ia, ib = _rolling_layout(wheels)
        amat[ia] = frames
        bmat[ib] = radius
    return amat.reshape(3 * nc, N_COORDS), bmat.reshape(3 * nc, N_WHEELS)


@dataclass(frozen=True)
class InputMap:
    """Kinematic map from inputs u = [ldot (21) m/s, omega (4) rad/s] to motion.

    K: (27, 25) qdot = K u (least squares through truss + rolling constraints);
    G: (12, 25) = J_y K (eq. global_map);  C: (m, 25) compatibility, C u = 0 for inputs that the
    closed truss and its rolling contacts can realise exactly (the support equalities).
    contacts: the contact frames and rolling rows the map was built with (None when built
    without them).
    """

    K: FloatArray
    G: FloatArray
    C: FloatArray
    rank: int
    contacts: ContactRows | None = None


def _system(
    q: FloatArray, surfaces: tuple[Surface, ...], params: TrussParams
) -> tuple[FloatArray, ContactRows, FloatArray]:
    """M = [R; A] (21 + 3 nc, 27), the contact rows and the checked node positions (9, 3)."""
    if len(surfaces) != N_WHEELS:
        raise TrussModelError(f"need one surface per wheel (4), got {len(surfaces)}")
    p = as_nodes(q)
    rmat = rigidity_matrix(p)
    rows = _contact_rows(p, surfaces, params)
    return np.vstack([rmat, rows.A]), rows, p


def constraint_system(
    q: FloatArray, surfaces: tuple[Surface, ...], params: TrussParams = DEFAULT_PARAMS
) -> tuple[FloatArray, FloatArray]:
    """M qdot = E u: truss rows R qdot = ldot and rolling rows A qdot = B omega.  (M, E)."""
    m, rows, _ = _system(q, surfaces, params)
    e = np.zeros((m.shape[0], N_INPUTS))
    e[:N_MEMBERS, :N_MEMBERS] = np.eye(N_MEMBERS)
    e[N_MEMBERS:, N_MEMBERS:] = rows.B
    return m, e


#: Smallest LAPACK reciprocal condition estimate of R (1-norm, dtrcon) for which the QR
#: factorisation is used.  kappa_2(M) <= 27 kappa_1(R), and the estimate is within a small
#: factor of kappa_1, so above 1e-4 M has full column rank by orders of magnitude under the
#: SVD rule's 1e-9 (the regular supports measure rcond ~ 0.03); below, the SVD decides.
_QR_RCOND_MIN = 1e-4
_RANK_RTOL = 1e-9


def _pinv_and_left_null(m: FloatArray) -> tuple[FloatArray, FloatArray, int]:
    """(M^+ (n, rows), an orthonormal basis of the left null space of M (rows, rows - rank),
    rank) of M (rows, n).

    Full column rank (the common case: a support with at least two contacts off one axle line)
    by a complete QR factorisation, M = [Q1 Q2] [R; 0]: M^+ = R^-1 Q1^T, null space Q2.  Else
    (rank-deficient, or fewer rows than columns) by the SVD, with the rank counting singular
    values above 1e-9 of the largest.  Both give the same M^+ (the minimum-norm least-squares
    inverse, unique); the null-space basis is any orthonormal one.
    """
    rows, n = m.shape
    if rows >= n:
        qr, tau, _, info = dgeqrf(m)
        if info == 0:
            rc, info = dtrcon(qr[:n])  # upper triangle of qr[:n] is R
            if info == 0 and rc > _QR_RCOND_MIN:
                a = np.zeros((rows, rows), order="F")
                a[:, :n] = qr
                q, _, info = dorgqr(a, tau)
                if info == 0:
                    x, info = dtrtrs(qr[:n], q[:, :n].T)  # R X = Q1^T
                    if info == 0:
                        return x, q[:, n:], n
    u_, s, vt = np.linalg.svd(m, full_matrices=True)
    rank = int(np.sum(s > _RANK_RTOL * s[0])) if s.size else 0
    mp = (vt[:rank].T * (1.0 / s[:rank])) @ u_[:, :rank].T
    return mp, u_[:, rank:], rank


@functools.lru_cache(maxsize=64)
def _wheel_columns(wheels: tuple[int, ...]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """(rolling row of each contact in M, its wheel's column in u) (nc,) each (read-only)."""
    roll = N_MEMBERS + 3 * np.arange(len(wheels), dtype=np.int64) + 1
    widx = N_MEMBERS + np.array(wheels, dtype=np.int64)
    roll.setflags(write=False)
    widx.setflags(write=False)
    return roll, widx


def input_map(
    q: FloatArray, surfaces: tuple[Surface, ...], params: TrussParams = DEFAULT_PARAMS
) -> InputMap:
    """G_sigma(q) = J_y(q) K_sigma(q) for the active support (eq. global_map).

    K = M^+ E with M^+ the least-squares (minimum-norm) inverse of M; C = U_0^T E with U_0 an
    orthonormal basis of the left null space of M (see :func:`_pinv_and_left_null`; which basis
    is not specified, only its span).  E = blockdiag(I, B), and B has one entry r per contact (on
    its rolling row), so M^+ E and U_0^T E are read off column by column instead of multiplied
    out.
    """
    m, rows, p = _system(q, surfaces, params)
    mp, null, rank = _pinv_and_left_null(m)  # (27, 21 + 3 nc), (21 + 3 nc, 21 + 3 nc - rank)
    roll, widx = _wheel_columns(rows.wheels)
    r = params.wheel_radius
    k = np.zeros((N_COORDS, N_INPUTS))
    k[:, :N_MEMBERS] = mp[:, :N_MEMBERS]
    k[:, widx] = mp[:, roll] * r
    comp = np.zeros((null.shape[1], N_INPUTS))  # compatibility conditions
    comp[:, :N_MEMBERS] = null[:N_MEMBERS].T
    comp[:, widx] = null[roll].T * r
    return InputMap(K=k, G=_task_jacobian(p, params) @ k, C=comp, rank=rank, contacts=rows)


class InputMode(Enum):
    """Which inputs may act in the task-achievement analysis."""

    WHEEL = "wheel"  # wheels driven, members locked (ldot = 0)
    SHAPE = "shape"  # members driven, wheels held by their motors (omega = 0)
    AUGMENTED = "augmented"  # both


def task_achievement(
    q: FloatArray,
    phase: ContactPhase,
    mode: InputMode,
    params: TrussParams = DEFAULT_PARAMS,
    surfaces: tuple[Surface, ...] | None = None,
) -> float:
    """alpha*: largest fraction in [0, 1] of the phase's desired task velocity that inputs within
    their limits produce exactly, through the truss and rolling constraints (an LP).

    Variables (qdot 27, u 25, alpha): R qdot = ldot, rolling A qdot = B omega,
    J_y[sel] qdot = alpha ydot*[sel] (held ones within +-HOLD_BAND);
    |ldot| <= member_rate_max, |omega| <= wheel_speed_max (zeroed by the mode); maximise alpha.
    """
    surf = PHASE_SURFACES[phase] if surfaces is None else surfaces
    m, e = constraint_system(q, surf, params)
    idx, ydes = desired_task_velocity(phase)
    jy = task_jacobian(q, params)[idx]
    nq, nu = N_COORDS, N_INPUTS
    top = np.hstack([m, -e, np.zeros((m.shape[0], 1))])
    drive = ydes != 0.0
    task = np.hstack([jy, np.zeros((len(idx), nu)), -ydes[:, None]])
    a_eq = np.vstack([top, task[drive]])
    # held components (desired 0) within +-HOLD_BAND, so alpha* is continuous in q: with the
    # axles 1e-5 rad from parallel, exact holding would forbid the rigid rolling motion
    held = task[~drive]
    a_ub = np.vstack([held, -held])
    b_ub = np.full(a_ub.shape[0], HOLD_BAND)
    vmax = params.member_rate_max if mode != InputMode.WHEEL else 0.0
    wmax = params.wheel_speed_max if mode != InputMode.SHAPE else 0.0
    bounds = (
        [(None, None)] * nq
        + [(-vmax, vmax)] * N_MEMBERS
        + [(-wmax, wmax)] * N_WHEELS
        + [(0.0, 1.0)]
    )
    cost = np.zeros(nq + nu + 1)
    cost[-1] = -1.0
    res = linprog(
        cost,
        A_ub=a_ub,
        b_ub=b_ub,
        A_eq=a_eq,
        b_eq=np.zeros(a_eq.shape[0]),
        bounds=bounds,
        method="highs",
    )
    if res.status != 0:
        raise TrussModelError(f"task-achievement LP failed: {res.message}")
    return float(res.x[-1])
