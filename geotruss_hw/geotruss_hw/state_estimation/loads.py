"""Loads from member forces: the quasi-static balance at every node, solved for the wheel forces
and the gravity vector, then each wheel force projected onto its friction cone.

Balance (paper, eq. static_balance, with tension t = -f):  R(q)^T t = C lambda + M g  in
base_link, where lambda (4 x 3) are the forces of the terrain on the wheel nodes, C places them
at the wheel nodes, M stacks the lumped node masses and g (3,) is the gravity acceleration in
base_link.  The 27 equations hold only for self-equilibrated right-hand sides (the six rigid
motions V of the truss do no work: V^T (C lambda + M g) = 0), so the unknowns x = (lambda, g)
(15) live in a 9-dimensional subspace x = N z, and on it the truss's member forces are the unique
t = R^{T+} (C lambda + M g).  Weighted least squares of the measured forces gives z, its
covariance, and a chi^2 residual with 21 - 9 = 12 degrees of freedom: the test of whether the
measured member forces agree with a quasi-static truss loaded only by gravity and the wheels.

Why attitude is observable from this: the five nodes without wheels (FT, ML, MR, MB, RT; 6.3 kg
of the 12.3 kg) carry only member forces and their own weight, so their 15 balance equations
give the gravity vector in base_link, three unknowns, twelve times over.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from scipy.optimize import nnls

from geotruss_core.truss.contact import Surface, surface_normal
from geotruss_core.truss.geometry import (
    N_COORDS,
    N_WHEELS,
    WHEEL_NODES,
    FloatArray,
    TrussParams,
    node_masses,
)
from geotruss_core.truss.kinematics import rigid_motion_basis, rigidity_matrix
from geotruss_core.truss.statics import cone_generators

from .types import LoadEstimate

N_UNKNOWNS = 3 * N_WHEELS + 3


def _placement(params: TrussParams) -> FloatArray:
    """A (27, 15): nodal forces of x = (lambda_FL, lambda_FR, lambda_RL, lambda_RR, g)."""
    a = np.zeros((N_COORDS, N_UNKNOWNS))
    for w, node in enumerate(WHEEL_NODES):
        a[3 * node : 3 * node + 3, 3 * w : 3 * w + 3] = np.eye(3)
    masses = node_masses(params)
    for node, m in enumerate(masses):
        a[3 * node : 3 * node + 3, -3:] = m * np.eye(3)
    return a


def estimate_loads(
    nodes_body: FloatArray,
    forces: FloatArray,
    force_ok: np.ndarray,
    force_sigma: float,
    params: TrussParams,
    chi2_gate: float,
) -> LoadEstimate:
    """Wheel forces and gravity in base_link from the member forces (21,) [N, + tension].

    nodes_body (9, 3) m; force_ok (21,) bool selects the forces used; force_sigma [N] their
    1-sigma error.  Needs at least 10 usable forces (9 unknowns + 1 for a residual).
    """
    ok = np.asarray(force_ok, dtype=bool)
    a = _placement(params)
    v = rigid_motion_basis(nodes_body)  # (27, 6)
    null = scipy.linalg.null_space(v.T @ a)  # (15, 9)
    pinv_rt = np.linalg.pinv(rigidity_matrix(nodes_body).T)  # (21, 27)
    h = (pinv_rt @ a @ null)[ok]
    t = np.asarray(forces, dtype=float)[ok]
    n_used = int(ok.sum())
    dof = n_used - null.shape[1]
    if dof < 1:
        return LoadEstimate(
            gravity_body=np.full(3, np.nan),
            gravity_covariance=np.full((3, 3), np.nan),
            wheel_forces_body=np.full((N_WHEELS, 3), np.nan),
            wheel_covariance=np.full((N_WHEELS, 3, 3), np.nan),
            chi2=np.nan,
            dof=dof,
            rms_residual=np.nan,
            consistent=False,
            n_forces=n_used,
        )
    z, *_ = np.linalg.lstsq(h, t, rcond=None)
    cov_z = force_sigma**2 * np.linalg.pinv(h.T @ h)
    x = null @ z
    cov_x = null @ cov_z @ null.T
    resid = t - h @ z
    chi2 = float(resid @ resid) / force_sigma**2
    wheel_cov = np.array([cov_x[3 * w : 3 * w + 3, 3 * w : 3 * w + 3] for w in range(N_WHEELS)])
    return LoadEstimate(
        gravity_body=x[-3:],
        gravity_covariance=cov_x[-3:, -3:],
        wheel_forces_body=x[:-3].reshape(N_WHEELS, 3),
        wheel_covariance=wheel_cov,
        chi2=chi2,
        dof=dof,
        rms_residual=float(np.sqrt(np.mean(resid**2))),
        consistent=bool(chi2 / dof < chi2_gate),
        n_forces=n_used,
    )


@dataclass(frozen=True)
class ConeFit:
    """A wheel force projected onto a friction cone (odom frame).

    force (3,) N inside the cone; distance: Mahalanobis distance of the unconstrained force to
    the cone [-] (0 inside).
    """

    force: FloatArray
    distance: float


def surface_tangents(normal: FloatArray, axle: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Rolling direction (axle x normal) and lateral direction (normal x rolling), unit."""
    t = np.cross(axle, normal)
    nt = np.linalg.norm(t)
    if nt < 1e-6:  # axle along the normal: any tangent pair
        t = (
            np.cross(normal, [0.0, 1.0, 0.0])
            if abs(normal[1]) < 0.9
            else np.cross(normal, [1, 0, 0])
        )
        nt = np.linalg.norm(t)
    t = t / nt
    return t, np.cross(normal, t)


def fit_cone(
    force: FloatArray,
    covariance: FloatArray,
    surface: Surface,
    axle: FloatArray,
    mu: float,
    n_facets: int,
) -> ConeFit:
    """Nearest force (Mahalanobis metric of ``covariance`` (3, 3) N^2) in the linearised friction
    cone of ``surface``, by non-negative least squares on the cone generators."""
    n = surface_normal(surface)
    t, lat = surface_tangents(n, axle)
    gens = cone_generators(n, t, lat, mu, n_facets)  # (3, n_facets)
    cov = 0.5 * (covariance + covariance.T) + 1e-9 * np.eye(3)
    chol = np.linalg.cholesky(np.linalg.inv(cov))  # W = L L^T; weighted rows: L^T
    coef, dist = nnls(chol.T @ gens, chol.T @ np.asarray(force, dtype=float))
    return ConeFit(gens @ coef, float(dist))
