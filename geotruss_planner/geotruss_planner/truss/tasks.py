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

from dataclasses import dataclass
from enum import Enum

import numpy as np
from scipy.optimize import linprog

from .contact import PHASE_SURFACES, ContactPhase, Surface, rolling_constraints
from .geometry import (
    DEFAULT_PARAMS,
    FL,
    FR,
    MB,
    ML,
    MR,
    N_COORDS,
    N_INPUTS,
    N_MEMBERS,
    N_WHEELS,
    RL,
    RR,
    FloatArray,
    TrussModelError,
    TrussParams,
    node_masses,
)
from .kinematics import as_nodes, rigidity_matrix

TASK_NAMES: tuple[str, ...] = (
    "com_x", "com_y", "com_z", "omega_x", "omega_y", "omega_z",
    "front_axle_x", "front_axle_z", "rear_axle_x", "rear_axle_z", "front_span", "rear_span",
)  # fmt: skip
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
    ContactPhase.GROUND: {"com_x": TASK_SPEED, "com_z": 0.0, "omega_x": 0.0, "omega_y": 0.0,
                          "omega_z": 0.0, "front_span": 0.0, "rear_span": 0.0},
    ContactPhase.FRONT_WALL: {"front_axle_z": TASK_SPEED, "com_y": 0.0, "omega_x": 0.0,
                              "omega_y": 0.0, "omega_z": 0.0, "front_span": 0.0,
                              "rear_span": 0.0},
    ContactPhase.FRONT_TOP: {"com_x": TASK_SPEED, "com_z": 0.0, "omega_x": 0.0, "omega_y": 0.0,
                             "omega_z": 0.0, "front_span": 0.0, "rear_span": 0.0},
    ContactPhase.REAR_WALL: {"rear_axle_z": TASK_SPEED, "com_y": 0.0, "omega_x": 0.0,
                             "omega_y": 0.0, "omega_z": 0.0, "front_span": 0.0,
                             "rear_span": 0.0},
    ContactPhase.TOP: {"com_x": TASK_SPEED, "com_z": 0.0, "omega_x": 0.0, "omega_y": 0.0,
                       "omega_z": 0.0, "front_span": 0.0, "rear_span": 0.0},
}  # fmt: skip


#: Tolerance on held task components in alpha* [m/s or rad/s]: 5 % of the task speed.
HOLD_BAND = 0.05 * TASK_SPEED


def desired_task_velocity(phase: ContactPhase) -> tuple[FloatArray, FloatArray]:
    """(indices into y, desired ydot values) of a phase's task."""
    spec = DESIRED_TASK_VELOCITY[phase]
    idx = np.array([_T[k] for k in spec], dtype=np.int64)
    return idx, np.array(list(spec.values()))


def task_outputs(q: FloatArray, params: TrussParams = DEFAULT_PARAMS) -> FloatArray:
    """Position part of y (12,): orientation entries are 0 (they exist as rates only)."""
    p = as_nodes(q)
    m = node_masses(params)
    y = np.zeros(N_TASK)
    y[0:3] = m @ p / m.sum()
    y[6], y[7] = 0.5 * (p[FL, 0] + p[FR, 0]), 0.5 * (p[FL, 2] + p[FR, 2])
    y[8], y[9] = 0.5 * (p[RL, 0] + p[RR, 0]), 0.5 * (p[RL, 2] + p[RR, 2])
    y[10] = float(np.linalg.norm(p[FL] - p[FR]))
    y[11] = float(np.linalg.norm(p[RL] - p[RR]))
    return y


def _skew(v: FloatArray) -> FloatArray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def task_jacobian(q: FloatArray, params: TrussParams = DEFAULT_PARAMS) -> FloatArray:
    """J_y(q), shape (12, 27): ydot = J_y qdot."""
    p = as_nodes(q)
    m = node_masses(params)
    jac = np.zeros((N_TASK, 9, 3))
    for k in range(3):
        jac[k, :, k] = m / m.sum()
    # angular velocity of the middle triangle: least-squares rigid fit of its node velocities
    tri = [ML, MR, MB]
    c = p[tri].mean(axis=0)
    s = np.vstack([-_skew(p[n] - c) for n in tri])  # (9, 3): v_n - v_c = -[r_n]x w
    sp = np.linalg.pinv(s)  # (3, 9)
    for a in range(len(tri)):
        for b, nb in enumerate(tri):
            coef = (1.0 if a == b else 0.0) - 1.0 / 3.0
            jac[3:6, nb, :] += coef * sp[:, 3 * a : 3 * a + 3]
    for row, (i, j) in ((6, (FL, FR)), (8, (RL, RR))):
        jac[row, i, 0] = jac[row, j, 0] = 0.5
        jac[row + 1, i, 2] = jac[row + 1, j, 2] = 0.5
    for row, (i, j) in ((10, (FL, FR)), (11, (RL, RR))):
        u = (p[i] - p[j]) / np.linalg.norm(p[i] - p[j])
        jac[row, i, :] = u
        jac[row, j, :] = -u
    return jac.reshape(N_TASK, N_COORDS)


@dataclass(frozen=True)
class InputMap:
    """Kinematic map from inputs u = [ldot (21) m/s, omega (4) rad/s] to motion.

    K: (27, 25) qdot = K u (least squares through truss + rolling constraints);
    G: (12, 25) = J_y K (eq. global_map);  C: (m, 25) compatibility, C u = 0 for inputs that the
    closed truss and its rolling contacts can realise exactly (the support equalities).
    """

    K: FloatArray
    G: FloatArray
    C: FloatArray
    rank: int


def constraint_system(
    q: FloatArray, surfaces: tuple[Surface, ...], params: TrussParams = DEFAULT_PARAMS
) -> tuple[FloatArray, FloatArray]:
    """M qdot = E u: truss rows R qdot = ldot and rolling rows A qdot = B omega.  (M, E)."""
    rmat = rigidity_matrix(q)
    a, b = rolling_constraints(q, surfaces, params)
    m = np.vstack([rmat, a])
    e = np.zeros((m.shape[0], N_INPUTS))
    e[:N_MEMBERS, :N_MEMBERS] = np.eye(N_MEMBERS)
    e[N_MEMBERS:, N_MEMBERS:] = b
    return m, e


def input_map(
    q: FloatArray, surfaces: tuple[Surface, ...], params: TrussParams = DEFAULT_PARAMS
) -> InputMap:
    """G_sigma(q) = J_y(q) K_sigma(q) for the active support (eq. global_map)."""
    m, e = constraint_system(q, surfaces, params)
    u_, s, vt = np.linalg.svd(m, full_matrices=True)
    rank = int(np.sum(s > 1e-9 * s[0]))
    mp = vt[:rank].T @ np.diag(1.0 / s[:rank]) @ u_[:, :rank].T
    k = mp @ e
    comp = u_[:, rank:].T @ e  # left null space of M: compatibility conditions
    return InputMap(K=k, G=task_jacobian(q, params) @ k, C=comp, rank=rank)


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
    bounds = ([(None, None)] * nq + [(-vmax, vmax)] * N_MEMBERS + [(-wmax, wmax)] * N_WHEELS
              + [(0.0, 1.0)])  # fmt: skip
    cost = np.zeros(nq + nu + 1)
    cost[-1] = -1.0
    res = linprog(cost, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=np.zeros(a_eq.shape[0]),
                  bounds=bounds, method="highs")  # fmt: skip
    if res.status != 0:
        raise TrussModelError(f"task-achievement LP failed: {res.message}")
    return float(res.x[-1])
