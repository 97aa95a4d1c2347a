"""Loads from member forces: the quasi-static balance recovers wheel forces and gravity exactly
from exact member forces, detects inconsistent ones, and the friction-cone projection is the
nearest point of the cone."""

from __future__ import annotations

import numpy as np
import pytest

from geotruss_core.truss.contact import Surface
from geotruss_core.truss.geometry import DEFAULT_PARAMS, N_MEMBERS
from geotruss_hw.state_estimation.loads import estimate_loads, fit_cone
from geotruss_hw.state_estimation.model_truth import static_truth
from geotruss_hw.state_estimation.pose import exp_so3
from geotruss_hw.state_estimation.shape import base_pose, to_base

ALL_OK = np.ones(N_MEMBERS, dtype=bool)


@pytest.mark.parametrize("index", [0, 5, 12, 25, 40, 47])
def test_exact_forces_give_exact_wheel_forces_and_gravity(plan_knots, index):
    knot = plan_knots[index]
    truth = static_truth(knot.nodes, knot.surfaces, caps=knot.caps)
    assert truth.residual < 1e-6
    body = to_base(knot.nodes)
    _, rot = base_pose(knot.nodes)
    est = estimate_loads(body, truth.tensions, ALL_OK, 1.0, DEFAULT_PARAMS, 4.0)
    g_true = rot.T @ np.array([0.0, 0.0, -DEFAULT_PARAMS.gravity])
    assert np.allclose(est.gravity_body, g_true, atol=1e-6)
    assert np.allclose(est.wheel_forces_body @ rot.T, truth.wheel_forces, atol=1e-5)
    assert est.chi2 < 1e-9 and est.dof == 12 and est.consistent


def _tensions_for_gravity(nodes: np.ndarray, g_world: np.ndarray) -> np.ndarray:
    """Member tensions of ``nodes`` loaded by gravity ``g_world`` (3,) m/s^2 and balanced by
    free wheel forces (least-norm), from the nodal balance -R^T t + C lambda + M g = 0."""
    from geotruss_core.truss.geometry import WHEEL_NODES, node_masses
    from geotruss_core.truss.kinematics import rigidity_matrix

    m = node_masses(DEFAULT_PARAMS)
    wg = (m[:, None] * g_world[None, :]).reshape(-1)
    rmat = rigidity_matrix(nodes)
    c = np.zeros((27, 12))
    for w, node in enumerate(WHEEL_NODES):
        c[3 * node : 3 * node + 3, 3 * w : 3 * w + 3] = np.eye(3)
    sol, *_ = np.linalg.lstsq(np.hstack([-rmat.T, c]), -wg, rcond=None)
    assert np.abs(np.hstack([-rmat.T, c]) @ sol + wg).max() < 1e-8
    return sol[:N_MEMBERS]


@pytest.mark.parametrize("rotvec", [(0.05, 0.0, 0.0), (0.0, -0.12, 0.0), (0.08, 0.06, 0.3)])
def test_gravity_direction_follows_a_tilt(plan_knots, rotvec):
    """The same shape under gravity from another direction (the truss tilted): the balance
    returns that direction in base_link; attitude (roll, pitch) is in the member forces."""
    nodes = plan_knots[0].nodes
    _, rot = base_pose(nodes)
    g_world = exp_so3(np.array(rotvec)).T @ np.array([0.0, 0.0, -DEFAULT_PARAMS.gravity])
    t = _tensions_for_gravity(nodes, g_world)
    est = estimate_loads(to_base(nodes), t, ALL_OK, 1.0, DEFAULT_PARAMS, 4.0)
    assert np.allclose(est.gravity_body, rot.T @ g_world, atol=1e-6)
    assert est.consistent


def test_inconsistent_member_force_is_detected(plan_knots):
    knot = plan_knots[12]
    truth = static_truth(knot.nodes, knot.surfaces, caps=knot.caps)
    body = to_base(knot.nodes)
    bad = truth.tensions.copy()
    bad[7] += 15.0
    est = estimate_loads(body, bad, ALL_OK, 1.0, DEFAULT_PARAMS, 4.0)
    assert not est.consistent and est.chi2 / est.dof > 4.0
    # leaving the faulted member out restores consistency and the wheel forces
    ok = ALL_OK.copy()
    ok[7] = False
    est2 = estimate_loads(body, bad, ok, 1.0, DEFAULT_PARAMS, 4.0)
    _, rot = base_pose(knot.nodes)
    assert est2.consistent and est2.dof == 11
    assert np.allclose(est2.wheel_forces_body @ rot.T, truth.wheel_forces, atol=1e-5)


def test_cone_projection_is_the_nearest_cone_point():
    """Inside the cone the force is kept; outside, the distance matches the distance to the
    circular cone (many facets) computed in closed form."""
    mu = 0.8
    axle = np.array([0.0, 1.0, 0.0])
    inside = np.array([5.0, 2.0, 30.0])
    fit = fit_cone(inside, np.eye(3), Surface.GROUND, axle, mu, 64)
    assert fit.distance < 1e-9 and np.allclose(fit.force, inside)
    for f in (np.array([30.0, 0.0, 10.0]), np.array([-4.0, 12.0, 3.0]), np.array([1.0, 1.0, -5.0])):
        fit = fit_cone(f, np.eye(3), Surface.GROUND, axle, mu, 256)
        ft, fn = np.hypot(f[0], f[1]), f[2]
        alpha = np.arctan(mu)
        phi = np.arctan2(ft, fn)  # angle from the normal
        exact = (
            np.linalg.norm(f) * np.sin(phi - alpha)
            if phi - alpha < np.pi / 2
            else np.linalg.norm(f)
        )
        assert fit.distance == pytest.approx(exact, rel=1e-3)
        assert fit.distance >= exact - 1e-6  # polygon inscribed in the circular cone
    wall = fit_cone(np.array([-20.0, 0.0, 5.0]), np.eye(3), Surface.WALL, axle, mu, 16)
    assert wall.distance < 1e-9
    assert (
        fit_cone(np.array([0.0, 0.0, 20.0]), np.eye(3), Surface.WALL, axle, mu, 16).distance > 10.0
    )
