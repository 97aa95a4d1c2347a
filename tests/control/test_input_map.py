"""G_sigma = J_y K_sigma (eq. global_map) against finite differences of the forward kinematics.

Independent of K: for a compatible input u (C u = 0), q(+-h) is solved from closure with the
lengths l +- h ldot *and* the rolling contacts of the supports (no normal motion, rolling by
+-h r omega, no lateral slip), by Gauss-Newton; the central difference of the task outputs (and
of the middle-triangle rotation) is compared with G u.
"""

from __future__ import annotations

import numpy as np
import pytest

from geotruss_control.kinematic_robot import compatible_input
from geotruss_control.task_error import rotation_between
from geotruss_core.truss.contact import Surface, contact_frames
from geotruss_core.truss.geometry import DEFAULT_PARAMS as P
from geotruss_core.truss.geometry import WHEEL_NODES, nominal_nodes
from geotruss_core.truss.kinematics import closure_jacobian, closure_residual, member_lengths
from geotruss_core.truss.tasks import input_map, task_outputs

G, T, N = Surface.GROUND, Surface.TOP, Surface.NONE


def _solve_displaced(q0: np.ndarray, u: np.ndarray, h: float, surfaces) -> np.ndarray:
    """Closed configuration after applying u for time h, with the supports rolling."""
    l1 = member_lengths(q0) + h * u[:21]
    frames = contact_frames(q0, surfaces)
    p0 = q0.reshape(9, 3)
    q = q0.reshape(-1).copy()
    for _ in range(30):
        res = [closure_residual(q, l1) / l1]
        jac = [closure_jacobian(q) / l1[:, None]]
        p = q.reshape(9, 3)
        for f in frames:
            d = p[f.node] - p0[f.node]
            target = (0.0, h * P.wheel_radius * u[21 + f.wheel], 0.0)
            for axis, tgt in zip((f.normal, f.rolling, f.lateral), target, strict=True):
                row = np.zeros(27)
                row[3 * f.node : 3 * f.node + 3] = axis
                res.append(np.array([axis @ d - tgt]))
                jac.append(row[None, :])
        r = np.concatenate(res)
        if np.max(np.abs(r)) < 1e-15:
            break
        step, *_ = np.linalg.lstsq(np.vstack(jac), -r, rcond=None)
        q = q + step
    return q.reshape(9, 3)


def _perturbed(seed: int) -> np.ndarray:
    """A non-symmetric configuration with the wheels still on their planes (by construction)."""
    rng = np.random.default_rng(seed)
    q = nominal_nodes().copy()
    q[[2, 3, 4, 5, 8]] += rng.normal(scale=0.01, size=(5, 3))  # non-wheel nodes only
    return q


@pytest.mark.parametrize(
    ("surfaces", "lift"),
    [((G, G, G, G), None), ((G, N, G, G), 1), ((T, T, G, G), None), ((T, T, G, N), 3)],
)
@pytest.mark.parametrize("seed", [0, 1])
def test_G_matches_finite_differences(surfaces, lift, seed: int) -> None:
    q0 = _perturbed(seed)
    if surfaces[0] == T:  # front wheels on a step top 0.1 m up
        q0[[0, 1], 2] += 0.10
    if lift is not None:
        q0[WHEEL_NODES[lift], 2] += 0.03
    rng = np.random.default_rng(10 + seed)
    u_des = np.r_[rng.normal(scale=0.005, size=21), rng.normal(scale=0.5, size=4)]
    u = compatible_input(q0, u_des, surfaces)
    assert np.linalg.norm(input_map(q0, surfaces).C @ u) < 1e-12
    g = input_map(q0, surfaces).G
    h = 1e-3
    qp = _solve_displaced(q0, u, h, surfaces)
    qm = _solve_displaced(q0, u, -h, surfaces)
    fd = (task_outputs(qp) - task_outputs(qm)) / (2 * h)
    fd[3:6] = rotation_between(qm, qp) / (2 * h)
    gu = g @ u
    scale = max(float(np.max(np.abs(gu))), 1e-6)
    assert np.max(np.abs(fd - gu)) < 1e-4 * scale + 1e-9, (fd, gu)
