"""odom -> base_link from contacts, gravity and wheel odometry: one small weighted least squares.

Unknowns: the rigid pose (position t, rotation R) that places the encoder shape (base_link) in
odom.  Residual rows, each divided by its 1-sigma:

* surface rows: a wheel in contact with an identified surface has its rim on it (ground z = r,
  top z = H + r, wall x = wall_x - r at the node): one row per wheel;
* anchor rows: a wheel that stayed in contact since the last sample has its node where the last
  sample left it, moved by r * (wheel angle increment) along its rolling direction (rolling
  without slip): three rows per wheel, the source of x, y and yaw;
* gravity rows: the gravity direction from the member forces (:mod:`.loads`), rotated to odom,
  points down: two rows (roll and pitch only; yaw is not seen by gravity);
* prior rows: the previous pose, weakly, so that an axis nothing else fixes keeps its value and
  shows it in its covariance.

Gauss-Newton on the left-perturbed rotation; covariance (J^T W J)^-1 over (t [m], rotation
vector in odom [rad]).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from geotruss_core.truss.contact import Step, Surface, surface_normal
from geotruss_core.truss.geometry import WHEEL_NODES, FloatArray


def _skew(v: FloatArray) -> FloatArray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def exp_so3(v: FloatArray) -> FloatArray:
    """Rotation matrix of a rotation vector (3,) [rad] (Rodrigues)."""
    th = float(np.linalg.norm(v))
    k = _skew(v)
    if th < 1e-9:
        return np.eye(3) + k
    return np.eye(3) + np.sin(th) / th * k + (1.0 - np.cos(th)) / th**2 * (k @ k)


def log_so3(rot: FloatArray) -> FloatArray:
    """Rotation vector (3,) [rad] of a rotation matrix (angles below pi)."""
    c = float(np.clip((np.trace(rot) - 1.0) / 2.0, -1.0, 1.0))
    th = float(np.arccos(c))
    w = np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]])
    if th < 1e-9:
        return 0.5 * w
    return th / (2.0 * np.sin(th)) * w


def surface_offset(surface: Surface, step: Step, wheel_radius: float) -> float:
    """c in the surface row n . p + c = 0 for a wheel node p on ``surface`` [m]."""
    if surface == Surface.GROUND:
        return -wheel_radius
    if surface == Surface.TOP:
        return -(step.height + wheel_radius)
    return step.wall_x - wheel_radius  # WALL: n = -x


def surface_gap(point: FloatArray, surface: Surface, step: Step, wheel_radius: float) -> float:
    """Signed gap from a wheel rim centred at ``point`` (3,) to ``surface`` [m] (> 0: clear)."""
    return float(surface_normal(surface) @ point + surface_offset(surface, step, wheel_radius))


@dataclass(frozen=True)
class PoseProblem:
    """Data of one pose solve (see the module docstring).

    nodes_body (9, 3) m.  surfaces: (wheel, Surface) in contact.  anchors: (wheel, odom point
    (3,) m).  gravity_body: (3,) gravity direction in base_link (unit) or None; gravity_sigma
    [rad].  prior_position (3,) m, prior_rotation (3, 3): the previous pose.
    """

    nodes_body: FloatArray
    surfaces: tuple[tuple[int, Surface], ...]
    anchors: tuple[tuple[int, FloatArray], ...]
    gravity_body: FloatArray | None
    gravity_sigma: float
    prior_position: FloatArray
    prior_rotation: FloatArray
    step: Step
    wheel_radius: float
    surface_sigma: float
    anchor_sigma: float
    prior_sigma_position: float
    prior_sigma_angle: float


@dataclass(frozen=True)
class PoseSolution:
    """position (3,) m, rotation (3, 3), covariance (6, 6), observed (6,) over (x, y, z, roll,
    pitch, yaw): fixed by surfaces and gravity (see :func:`_observed_axes`); iterations; success."""

    position: FloatArray
    rotation: FloatArray
    covariance: FloatArray
    observed: np.ndarray
    iterations: int
    success: bool


def _rows(
    prob: PoseProblem, t: FloatArray, rot: FloatArray, with_prior: bool, with_anchors: bool = True
) -> tuple[FloatArray, FloatArray]:
    res: list[FloatArray] = []
    jac: list[FloatArray] = []
    for w, surf in prob.surfaces:
        p = rot @ prob.nodes_body[WHEEL_NODES[w]]
        n = surface_normal(surf)
        gap = n @ (p + t) + surface_offset(surf, prob.step, prob.wheel_radius)
        res.append(np.array([gap]) / prob.surface_sigma)
        jac.append(np.hstack([n, -n @ _skew(p)])[None, :] / prob.surface_sigma)
    for w, anchor in prob.anchors if with_anchors else ():
        p = rot @ prob.nodes_body[WHEEL_NODES[w]]
        res.append((p + t - anchor) / prob.anchor_sigma)
        jac.append(np.hstack([np.eye(3), -_skew(p)]) / prob.anchor_sigma)
    if prob.gravity_body is not None:
        gd = rot @ prob.gravity_body
        res.append(gd[:2] / prob.gravity_sigma)
        jac.append(np.hstack([np.zeros((3, 3)), -_skew(gd)])[:2] / prob.gravity_sigma)
    if with_prior:
        dth = log_so3(rot @ prob.prior_rotation.T)
        res.append((t - prob.prior_position) / prob.prior_sigma_position)
        res.append(dth / prob.prior_sigma_angle)
        jac.append(np.hstack([np.eye(3), np.zeros((3, 3))]) / prob.prior_sigma_position)
        jac.append(np.hstack([np.zeros((3, 3)), np.eye(3)]) / prob.prior_sigma_angle)
    return np.concatenate(res), np.vstack(jac)


def rpy_jacobian(rot: FloatArray) -> FloatArray:
    """d(roll, pitch, yaw) / d(rotation vector in odom, left perturbation), (3, 3).

    For R = Rz(yaw) Ry(pitch) Rx(roll) the odom angular velocity is M (roll', pitch', yaw')
    with M = [[cy cp, -sy, 0], [sy cp, cy, 0], [-sp, 0, 1]]; the Jacobian is M^-1 (singular
    at pitch = +-90 degrees, far outside a climb)."""
    _, pitch, yaw = rpy_of(rot)
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    m = np.array([[cy * cp, -sy, 0.0], [sy * cp, cy, 0.0], [-sp, 0.0, 1.0]])
    return np.linalg.inv(m)


def rpy_of(rot: FloatArray) -> FloatArray:
    """(roll, pitch, yaw) [rad] of a rotation matrix, ZYX convention (R = Rz Ry Rx)."""
    roll = np.arctan2(rot[2, 1], rot[2, 2])
    pitch = -np.arcsin(np.clip(rot[2, 0], -1.0, 1.0))
    yaw = np.arctan2(rot[1, 0], rot[0, 0])
    return np.array([roll, pitch, yaw])


def solve_pose(prob: PoseProblem, max_iter: int = 20, tol: float = 1e-10) -> PoseSolution:
    """Gauss-Newton from the prior pose; returns the pose, covariance and observed axes."""
    t = np.array(prob.prior_position, dtype=float)
    rot = np.array(prob.prior_rotation, dtype=float)
    ok = False
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 (it is reported after the loop)
        r, j = _rows(prob, t, rot, with_prior=True)
        step = np.asarray(np.linalg.lstsq(j, -r, rcond=None)[0], dtype=float)
        t = t + step[:3]
        rot = exp_so3(step[3:]) @ rot
        if np.max(np.abs(step)) < tol:
            ok = True
            break
    _, j = _rows(prob, t, rot, with_prior=True)
    cov = np.asarray(np.linalg.inv(j.T @ j), dtype=float)
    ok = ok and bool(np.all(np.isfinite(cov)))
    observed = _observed_axes(t, rot, prob)
    return PoseSolution(t, rot, cov, observed, it, ok)


def _observed_axes(t: FloatArray, rot: FloatArray, prob: PoseProblem) -> np.ndarray:
    """(x, y, z, roll, pitch, yaw): fixed by this sample's surfaces and gravity alone, i.e.
    neither carried by the odometry anchors nor by the prior (variance under a quarter of the
    prior's)."""
    _, j = _rows(prob, t, rot, with_prior=True, with_anchors=False)
    cov = np.linalg.inv(j.T @ j)
    jr = rpy_jacobian(rot)
    var_pos = np.diag(cov[:3, :3])
    var_rpy = np.diag(jr @ cov[3:, 3:] @ jr.T)
    return np.concatenate(
        [var_pos < 0.25 * prob.prior_sigma_position**2, var_rpy < 0.25 * prob.prior_sigma_angle**2]
    )
