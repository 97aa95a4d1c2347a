"""Jacobians of the truss model against finite differences and independent constructions."""

from __future__ import annotations

import numpy as np
import pytest
from truss_helpers import SupportConfig, constrained_motion, fd_jacobian, null_space

from geotruss_core.truss.contact import (
    PHASE_SURFACES,
    ContactPhase,
    Step,
    Surface,
    axle_direction,
    contact_frames,
    contact_jacobian,
    rolling_constraints,
    wheel_surface_gap,
)
from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    MB,
    MEMBERS,
    ML,
    MR,
    N_MEMBERS,
    WHEEL_NODES,
    nominal_nodes,
)
from geotruss_core.truss.kinematics import (
    closure_jacobian,
    closure_residual,
    member_lengths,
    rigid_motion_basis,
    rigidity_matrix,
)
from geotruss_core.truss.tasks import input_map, task_jacobian, task_outputs

POSITION_ROWS = [0, 1, 2, 6, 7, 8, 9, 10, 11]  # task rows that are derivatives of task_outputs
ORIENTATION_ROWS = slice(3, 6)


def _configs(request: pytest.FixtureRequest) -> list[SupportConfig]:
    out: list[SupportConfig] = [
        request.getfixturevalue("start_config"),
        request.getfixturevalue("front_wall_config"),
        request.getfixturevalue("rear_wall_config"),
    ]
    planned = request.getfixturevalue("planned_configs")
    out += planned[:: max(1, len(planned) // 6)]
    return out


def test_closure_jacobian_matches_finite_differences(request: pytest.FixtureRequest) -> None:
    for c in _configs(request):
        q = c.nodes.reshape(-1)
        fd = fd_jacobian(lambda x, c=c: closure_residual(x, c.lengths), q)
        np.testing.assert_allclose(closure_jacobian(q), fd, atol=1e-9, err_msg=c.name)


def test_rigidity_matrix_is_derivative_of_member_lengths(request: pytest.FixtureRequest) -> None:
    """eq. rigidity: ldot = R qdot, with R the normalised closure Jacobian."""
    for c in _configs(request):
        q = c.nodes.reshape(-1)
        fd = fd_jacobian(member_lengths, q)
        r = rigidity_matrix(q)
        np.testing.assert_allclose(r, fd, atol=1e-8, err_msg=c.name)
        # each row is a unit vector at node i and its negative at node j
        for e, (i, j) in enumerate(MEMBERS):
            row = r[e].reshape(9, 3)
            assert np.linalg.norm(row[i]) == pytest.approx(1.0, abs=1e-12)
            np.testing.assert_allclose(row[i], -row[j], atol=1e-15)


def test_rigid_motions_span_the_null_space_of_r(request: pytest.FixtureRequest) -> None:
    for c in _configs(request)[:4]:
        basis = rigid_motion_basis(c.nodes)
        assert basis.shape == (27, 6)
        np.testing.assert_allclose(basis.T @ basis, np.eye(6), atol=1e-12)
        np.testing.assert_allclose(rigidity_matrix(c.nodes) @ basis, 0.0, atol=1e-12)


def test_task_jacobian_position_rows_match_finite_differences(
    request: pytest.FixtureRequest,
) -> None:
    for c in _configs(request):
        q = c.nodes.reshape(-1)
        fd = fd_jacobian(task_outputs, q)
        np.testing.assert_allclose(
            task_jacobian(q)[POSITION_ROWS], fd[POSITION_ROWS], atol=1e-8, err_msg=c.name
        )
        np.testing.assert_array_equal(task_outputs(q)[ORIENTATION_ROWS], 0.0)


def test_task_jacobian_orientation_rows_are_the_rigid_fit(rng: np.random.Generator) -> None:
    """Rows 3-5: angular velocity of the middle triangle.  Exact on rigid motions; on any other
    velocity field the least-squares rigid fit of the three middle-node velocities."""
    p = nominal_nodes()
    jy = task_jacobian(p)[ORIENTATION_ROWS]
    c = p.mean(axis=0)
    for _ in range(5):
        w, v = rng.normal(size=3), rng.normal(size=3)
        qdot = (v + np.cross(w, p - c)).reshape(-1)  # rigid motion of the whole truss
        np.testing.assert_allclose(jy @ qdot, w, atol=1e-12)
    tri = [ML, MR, MB]
    ct = p[tri].mean(axis=0)
    for _ in range(5):
        qdot = rng.normal(size=27)
        vel = qdot.reshape(9, 3)[tri]
        rel = vel - vel.mean(axis=0)
        # independent least squares: rel_n = w x (p_n - ct)
        a = np.vstack(
            [-np.array([[0, -d[2], d[1]], [d[2], 0, -d[0]], [-d[1], d[0], 0]]) for d in p[tri] - ct]
        )
        w_ls = np.linalg.lstsq(a, rel.reshape(-1), rcond=None)[0]
        np.testing.assert_allclose(jy @ qdot, w_ls, atol=1e-10)


@pytest.mark.parametrize("phase", list(ContactPhase))
def test_contact_jacobian_frames(phase: ContactPhase, request: pytest.FixtureRequest) -> None:
    """J_c rows (n, t, l) per contact: orthonormal, only at the wheel's node; n is the gradient of
    the rim-surface gap; t is perpendicular to the axle; l is the axle projected on the surface;
    rolling_constraints uses the same rows with r at the rolling row."""
    nodes = request.getfixturevalue("start_config").nodes
    surfaces = PHASE_SURFACES[phase]
    jc = contact_jacobian(nodes, surfaces)
    frames = contact_frames(nodes, surfaces)
    assert jc.shape == (3 * len(frames), 27) == (12, 27)
    step = Step(0.10)
    for k, f in enumerate(frames):
        rows = jc[3 * k : 3 * k + 3]
        np.testing.assert_allclose(rows @ rows.T, np.eye(3), atol=1e-12)
        mask = np.zeros((9, 3), bool)
        mask[f.node] = True
        np.testing.assert_array_equal(rows[:, ~mask.reshape(-1)], 0.0)
        grad = fd_jacobian(
            lambda x, f=f: np.array([wheel_surface_gap(x, f.wheel, f.surface, step)]),
            nodes.reshape(-1),
        )[0]
        np.testing.assert_allclose(rows[0], grad, atol=1e-9)
        a = axle_direction(nodes, f.wheel)
        assert abs(f.rolling @ a) < 1e-12
        proj = a - (a @ f.normal) * f.normal
        np.testing.assert_allclose(f.lateral, proj / np.linalg.norm(proj), atol=1e-12)
        assert np.cross(f.rolling, f.lateral) @ f.normal == pytest.approx(1.0)
    a_mat, b_mat = rolling_constraints(nodes, surfaces)
    np.testing.assert_array_equal(a_mat, jc)
    for k, f in enumerate(frames):
        expect = np.zeros((3, 4))
        expect[1, f.wheel] = DEFAULT_PARAMS.wheel_radius
        np.testing.assert_array_equal(b_mat[3 * k : 3 * k + 3], expect)


def test_rolling_direction_is_forward_on_ground_and_up_the_wall(
    front_wall_config: SupportConfig,
) -> None:
    nodes = front_wall_config.nodes
    for f in contact_frames(nodes, front_wall_config.surfaces):
        if f.surface == Surface.WALL:
            assert f.rolling[2] > 0.99  # positive wheel speed climbs the wall
        else:
            assert f.rolling[0] > 0.99  # and drives forward on the ground


def test_lifted_wheel_has_no_contact_rows(three_point_config: SupportConfig) -> None:
    jc = contact_jacobian(three_point_config.nodes, three_point_config.surfaces)
    assert jc.shape == (9, 27)
    lifted = [
        WHEEL_NODES[w] for w, s in enumerate(three_point_config.surfaces) if s == Surface.NONE
    ]
    assert len(lifted) == 1
    np.testing.assert_array_equal(jc.reshape(9, 9, 3)[:, lifted[0]], 0.0)


def test_wheel_drive_on_flat_ground_translates_the_truss() -> None:
    """ldot = 0 and all wheels at omega: every node moves forward at r omega; com_x rate r omega."""
    p = nominal_nodes()
    im = input_map(p, PHASE_SURFACES[ContactPhase.GROUND])
    u = np.zeros(25)
    u[21:] = 2.0
    np.testing.assert_allclose(im.C @ u, 0.0, atol=1e-12)
    qdot = (im.K @ u).reshape(9, 3)
    r = DEFAULT_PARAMS.wheel_radius
    np.testing.assert_allclose(qdot, np.tile([2.0 * r, 0.0, 0.0], (9, 1)), atol=1e-12)
    assert (im.G @ u)[0] == pytest.approx(2.0 * r)


def test_skid_steer_is_incompatible_with_no_lateral_slip() -> None:
    """Left and right wheels at different speeds with locked members would need lateral slip."""
    p = nominal_nodes()
    im = input_map(p, PHASE_SURFACES[ContactPhase.GROUND])
    u = np.zeros(25)
    u[21:] = [1.0, -1.0, 1.0, -1.0]  # FL, FR, RL, RR
    assert np.linalg.norm(im.C @ u) > 1e-3


@pytest.mark.parametrize(
    "which", ["start_config", "front_wall_config", "rear_wall_config", "three_point_config"]
)
def test_input_map_matches_forward_kinematics_under_rolling(
    which: str, request: pytest.FixtureRequest, rng: np.random.Generator
) -> None:
    """G u (eq. global_map) and K u against central differences of the supported truss's finite
    motion (closure + rolling constraints solved by Gauss-Newton), for compatible inputs u
    (C u = 0): member rates and wheel speeds together."""
    c: SupportConfig = request.getfixturevalue(which)
    q0 = c.nodes.reshape(-1)
    im = input_map(q0, c.surfaces)
    assert im.rank == 27, "truss + support should fix every coordinate"
    basis = null_space(im.C)
    assert basis.shape[1] >= 1
    for _ in range(3):
        u = basis @ rng.normal(size=basis.shape[1])
        u *= 1e-2 / np.max(np.abs(u[:N_MEMBERS])) if np.any(u[:N_MEMBERS]) else 1.0
        np.testing.assert_allclose(im.C @ u, 0.0, atol=1e-12)
        eps = 1e-4
        qp = constrained_motion(q0, c.surfaces, u, eps)
        qm = constrained_motion(q0, c.surfaces, u, -eps)
        qdot_fd = (qp - qm) / (2 * eps)
        scale = np.max(np.abs(qdot_fd))
        np.testing.assert_allclose(im.K @ u, qdot_fd, atol=1e-6 * scale, err_msg=c.name)
        ydot_fd = (task_outputs(qp) - task_outputs(qm)) / (2 * eps)
        np.testing.assert_allclose(
            (im.G @ u)[POSITION_ROWS], ydot_fd[POSITION_ROWS], atol=1e-6 * scale, err_msg=c.name
        )
        # the motion realises the commanded member rates exactly (to first order)
        np.testing.assert_allclose(rigidity_matrix(q0) @ (im.K @ u), u[:N_MEMBERS], atol=1e-10)
