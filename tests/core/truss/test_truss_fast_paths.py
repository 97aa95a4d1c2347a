"""The vectorised model functions the controller runs every cycle against straightforward
reference implementations written here (loops, ``np.cross``, the SVD pseudo-inverse), to 1e-12
on random configurations and every support pattern (including rank-deficient ones, where
``input_map`` takes its SVD path instead of the QR path).

Reference versions are the formulations the fast code replaced: rigidity matrix from the closure
Jacobian, contact frames per wheel with ``np.cross``, J_y with per-node loops and
``node_masses``, input map from the full SVD of M = [R; A] times E.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from geotruss_core.truss import contact, kinematics, tasks
from geotruss_core.truss.contact import PHASE_SURFACES, Surface
from geotruss_core.truss.geometry import (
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
    TrussModelError,
    node_masses,
    nominal_nodes,
)

TOL = 1e-12
G, W, T, N = Surface.GROUND, Surface.WALL, Surface.TOP, Surface.NONE

#: every phase's supports, then lifted-wheel patterns: one axle only (rank-deficient: the truss
#: can rotate about that axle), three wheels, single wheels, none
SUPPORTS: list[tuple[Surface, ...]] = [
    *PHASE_SURFACES.values(),
    (N, N, G, G),
    (G, G, N, N),
    (T, T, N, N),
    (N, N, W, W),
    (G, N, G, G),
    (T, T, G, N),
    (W, N, G, G),
    (T, N, W, G),
    (G, N, N, N),
    (N, N, N, T),
    (N, N, N, N),
]


def random_nodes(rng: np.random.Generator, sd: float = 0.02) -> np.ndarray:
    """The nominal morphology moved rigidly (random rotation, shift) and deformed (sd [m])."""
    a = rng.normal(size=3)
    a *= rng.uniform(0.0, 0.3) / np.linalg.norm(a)  # rotation vector up to 0.3 rad
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    th = np.linalg.norm(a)
    rot = np.eye(3) + np.sin(th) / th * k + (1 - np.cos(th)) / th**2 * k @ k
    p = nominal_nodes() @ rot.T + rng.normal(0.0, 0.1, 3)
    return p + rng.normal(0.0, sd, p.shape)


# --- reference implementations ------------------------------------------------------------------


def ref_rigidity_matrix(q: np.ndarray) -> np.ndarray:
    p = np.asarray(q, dtype=float).reshape(N_NODES, 3)
    out = np.zeros((N_MEMBERS, N_COORDS))
    for e, (i, j) in enumerate(MEMBERS):
        d = p[i] - p[j]
        out[e, 3 * i : 3 * i + 3] = d
        out[e, 3 * j : 3 * j + 3] = -d
        out[e] /= np.linalg.norm(d)
    return out


def ref_frames(q: np.ndarray, surfaces: tuple[Surface, ...]) -> list[tuple[int, np.ndarray]]:
    """(wheel, 3x3 rows n, t, l) per contact, with np.cross."""
    p = np.asarray(q, dtype=float).reshape(N_NODES, 3)
    out = []
    for w, s in enumerate(surfaces):
        if s == N:
            continue
        n = np.array([0.0, 0.0, 1.0]) if s in (G, T) else np.array([-1.0, 0.0, 0.0])
        i, j = MEMBERS[WHEEL_AXLE_MEMBER[w]]
        a = (p[i] - p[j]) / np.linalg.norm(p[i] - p[j])
        t = np.cross(a, n)
        t /= np.linalg.norm(t)
        out.append((w, np.array([n, t, np.cross(n, t)])))
    return out


def ref_rolling(q: np.ndarray, surfaces: tuple[Surface, ...]) -> tuple[np.ndarray, np.ndarray]:
    frames = ref_frames(q, surfaces)
    a = np.zeros((3 * len(frames), N_COORDS))
    b = np.zeros((3 * len(frames), N_WHEELS))
    for k, (w, f) in enumerate(frames):
        node = WHEEL_NODES[w]
        a[3 * k : 3 * k + 3, 3 * node : 3 * node + 3] = f
        b[3 * k + 1, w] = DEFAULT_PARAMS.wheel_radius
    return a, b


def ref_task_outputs(q: np.ndarray) -> np.ndarray:
    p = np.asarray(q, dtype=float).reshape(N_NODES, 3)
    m = node_masses(DEFAULT_PARAMS)
    y = np.zeros(12)
    y[0:3] = m @ p / m.sum()
    y[6], y[7] = 0.5 * (p[FL, 0] + p[FR, 0]), 0.5 * (p[FL, 2] + p[FR, 2])
    y[8], y[9] = 0.5 * (p[RL, 0] + p[RR, 0]), 0.5 * (p[RL, 2] + p[RR, 2])
    y[10] = np.linalg.norm(p[FL] - p[FR])
    y[11] = np.linalg.norm(p[RL] - p[RR])
    return y


def ref_task_jacobian(q: np.ndarray) -> np.ndarray:
    p = np.asarray(q, dtype=float).reshape(N_NODES, 3)
    m = node_masses(DEFAULT_PARAMS)
    jac = np.zeros((12, N_NODES, 3))
    for k in range(3):
        jac[k, :, k] = m / m.sum()
    tri = [ML, MR, MB]
    c = p[tri].mean(axis=0)

    def skew(v: np.ndarray) -> np.ndarray:
        return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])

    sp = np.linalg.pinv(np.vstack([-skew(p[n] - c) for n in tri]))
    for a in range(3):
        for b, nb in enumerate(tri):
            jac[3:6, nb, :] += ((1.0 if a == b else 0.0) - 1.0 / 3.0) * sp[:, 3 * a : 3 * a + 3]
    for row, (i, j) in ((6, (FL, FR)), (8, (RL, RR))):
        jac[row, i, 0] = jac[row, j, 0] = 0.5
        jac[row + 1, i, 2] = jac[row + 1, j, 2] = 0.5
    for row, (i, j) in ((10, (FL, FR)), (11, (RL, RR))):
        u = (p[i] - p[j]) / np.linalg.norm(p[i] - p[j])
        jac[row, i], jac[row, j] = u, -u
    return jac.reshape(12, N_COORDS)


def ref_input_map(q: np.ndarray, surfaces: tuple[Surface, ...]):
    a, b = ref_rolling(q, surfaces)
    m = np.vstack([ref_rigidity_matrix(q), a])
    e = np.zeros((m.shape[0], N_INPUTS))
    e[:N_MEMBERS, :N_MEMBERS] = np.eye(N_MEMBERS)
    e[N_MEMBERS:, N_MEMBERS:] = b
    u_, s, vt = np.linalg.svd(m, full_matrices=True)
    rank = int(np.sum(s > 1e-9 * s[0]))
    k = vt[:rank].T @ np.diag(1.0 / s[:rank]) @ u_[:, :rank].T @ e
    return k, ref_task_jacobian(q) @ k, u_[:, rank:].T @ e, rank


# --- comparisons --------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def configs() -> list[np.ndarray]:
    rng = np.random.default_rng(20261213)
    return [random_nodes(rng) for _ in range(40)]


def test_rigidity_matrix_matches_reference(configs: list[np.ndarray]) -> None:
    for p in configs:
        np.testing.assert_allclose(
            kinematics.rigidity_matrix(p), ref_rigidity_matrix(p), rtol=0, atol=TOL
        )
        d = kinematics.member_vectors(p)
        ref = np.zeros((N_MEMBERS, N_COORDS))
        for e, (i, j) in enumerate(MEMBERS):
            ref[e, 3 * i : 3 * i + 3], ref[e, 3 * j : 3 * j + 3] = d[e], -d[e]
        assert np.array_equal(kinematics.closure_jacobian(p), ref)


def test_task_outputs_and_jacobian_match_reference(configs: list[np.ndarray]) -> None:
    for p in configs:
        np.testing.assert_allclose(tasks.task_outputs(p), ref_task_outputs(p), rtol=0, atol=TOL)
        np.testing.assert_allclose(tasks.task_jacobian(p), ref_task_jacobian(p), rtol=0, atol=TOL)
        np.testing.assert_allclose(
            tasks.task_jacobian(p.reshape(-1)), ref_task_jacobian(p), rtol=0, atol=TOL
        )


@pytest.mark.parametrize("surfaces", SUPPORTS, ids=lambda s: "".join(x.name[0] for x in s))
def test_contact_rows_match_reference_and_contact_module(
    configs: list[np.ndarray], surfaces: tuple[Surface, ...]
) -> None:
    for p in configs[:10]:
        rows = tasks.contact_rows(p, surfaces)
        ref = ref_frames(p, surfaces)
        assert rows.wheels == tuple(w for w, _ in ref)
        assert rows.surfaces == tuple(surfaces[w] for w in rows.wheels)
        assert rows.nodes == tuple(WHEEL_NODES[w] for w in rows.wheels)
        for k, (_, f) in enumerate(ref):
            np.testing.assert_allclose(rows.frames[k], f, rtol=0, atol=TOL)
        a, b = ref_rolling(p, surfaces)
        np.testing.assert_allclose(rows.A, a, rtol=0, atol=TOL)
        assert np.array_equal(rows.B, b)
        # and the contact module's own (per-wheel) functions
        ca, cb = contact.rolling_constraints(p, surfaces)
        np.testing.assert_allclose(rows.A, ca, rtol=0, atol=TOL)
        assert np.array_equal(rows.B, cb)
        for k, fr in enumerate(contact.contact_frames(p, surfaces)):
            assert fr.wheel == rows.wheels[k] and fr.surface == rows.surfaces[k]
            np.testing.assert_allclose(
                np.array([fr.normal, fr.rolling, fr.lateral]), rows.frames[k], rtol=0, atol=TOL
            )


@pytest.mark.parametrize("surfaces", SUPPORTS, ids=lambda s: "".join(x.name[0] for x in s))
def test_input_map_matches_reference(
    configs: list[np.ndarray], surfaces: tuple[Surface, ...]
) -> None:
    for p in configs:
        im = tasks.input_map(p, surfaces)
        k, g, c, rank = ref_input_map(p, surfaces)
        assert im.rank == rank
        np.testing.assert_allclose(im.K, k, rtol=0, atol=TOL)
        np.testing.assert_allclose(im.G, g, rtol=0, atol=TOL)
        # C is an orthonormal basis of the left null space times E: compare what it spans
        assert im.C.shape == c.shape
        np.testing.assert_allclose(im.C.T @ im.C, c.T @ c, rtol=0, atol=TOL)
        m, e = tasks.constraint_system(p, surfaces)
        a, b = ref_rolling(p, surfaces)
        np.testing.assert_allclose(m, np.vstack([ref_rigidity_matrix(p), a]), rtol=0, atol=TOL)
        assert np.array_equal(e[N_MEMBERS:, N_MEMBERS:], b)
        assert im.contacts is not None and im.contacts.wheels == tuple(
            w for w, s in enumerate(surfaces) if s != N
        )


def test_input_map_takes_both_factorisation_paths(configs: list[np.ndarray]) -> None:
    """Full column rank (all four wheels): QR; one axle only: rank 26, the SVD path."""
    p = configs[0]
    assert tasks.input_map(p, PHASE_SURFACES[contact.ContactPhase.GROUND]).rank == N_COORDS
    assert tasks.input_map(p, (N, N, G, G)).rank == N_COORDS - 1
    m, _ = tasks.constraint_system(p, (N, N, N, N))
    mp, null, rank = tasks._pinv_and_left_null(m)  # 21 rows < 27 columns: SVD
    assert rank == N_MEMBERS and null.shape == (N_MEMBERS, 0)
    np.testing.assert_allclose(mp, np.linalg.pinv(m), rtol=0, atol=TOL)


def test_fast_paths_keep_the_errors() -> None:
    p = nominal_nodes()
    with pytest.raises(TrussModelError, match="one surface per wheel"):
        tasks.contact_rows(p, (G, G, G))
    with pytest.raises(TrussModelError, match="has no normal"):
        tasks.contact_rows(p, (G, G, G, 7))
    bad = p.copy()
    bad[FR] = bad[FL] + np.array([0.0, 0.0, -0.5])  # front axle vertical: normal to the ground
    with pytest.raises(TrussModelError, match="wheel 0 axle is normal"):
        tasks.input_map(bad, (G, G, G, G))
    nan = p.copy()
    nan[3, 1] = np.nan
    for f in (tasks.task_outputs, tasks.task_jacobian, kinematics.rigidity_matrix):
        with pytest.raises(TrussModelError, match="NaN"):
            f(nan)


def test_surfaces_may_be_plain_ints(configs: list[np.ndarray]) -> None:
    p = configs[1]
    for surfaces in itertools.islice(SUPPORTS, 5):
        as_int = tuple(int(s) for s in surfaces)
        a = tasks.input_map(p, as_int)
        b = tasks.input_map(p, surfaces)
        assert np.array_equal(a.K, b.K) and np.array_equal(a.G, b.G)
        assert all(isinstance(s, Surface) for s in a.contacts.surfaces)


def _pinv_fit(r: np.ndarray) -> np.ndarray:
    """The rigid-fit blocks (3, node, 3) from the pseudo-inverse of the stacked -[r_n]x: the
    general formulation the closed form of task_jacobian must reproduce."""

    def skew(v: np.ndarray) -> np.ndarray:
        return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])

    sp = np.linalg.pinv(np.vstack([-skew(v) for v in r]))
    out = np.zeros((3, 3, 3))
    for a in range(3):
        for b in range(3):
            out[:, b, :] += ((1.0 if a == b else 0.0) - 1.0 / 3.0) * sp[:, 3 * a : 3 * a + 3]
    return out


def test_rigid_fit_closed_form_matches_pinv() -> None:
    """inertia_inverse (adjugate of the triangle's inertia) against the pseudo-inverse of the
    stacked cross-product matrices, on random triangles from regular to thin (down to the
    det / tr^3 = 1e-4 switch), and the pinv fallback on (near) collinear ones."""
    rng = np.random.default_rng(7)
    for k in range(300):
        pts = rng.normal(scale=0.3, size=(3, 3))
        if k % 3 == 1:  # thin: the third point near the line through the first two
            pts[2] = pts[0] + rng.uniform(0.2, 0.8) * (pts[1] - pts[0])
            pts[2] += rng.normal(scale=10.0 ** rng.uniform(-2.5, -1.0), size=3)
        r = pts - pts.sum(axis=0) / 3.0
        jinv = tasks.inertia_inverse(r)
        ref = _pinv_fit(r)
        if jinv is None:
            continue
        fit = np.einsum("ij,bjk->ibk", jinv, (r @ tasks._SKEW.T).reshape(3, 3, 3))
        scale = float(np.max(np.abs(ref)))
        np.testing.assert_allclose(fit, ref, rtol=0, atol=1e-12 * max(scale, 1.0))
        jmat = np.trace(r.T @ r) * np.eye(3) - r.T @ r
        np.testing.assert_allclose(jinv @ jmat, np.eye(3), rtol=0, atol=1e-12)
    collinear = np.array([[0.0, 0.0, 0.0], [0.5, 0.1, 0.0], [1.0, 0.2, 0.0]])
    r = collinear - collinear.mean(axis=0)
    assert tasks.inertia_inverse(r) is None
    assert tasks.inertia_inverse(np.full((3, 3), np.nan)) is None


def test_task_jacobian_pinv_fallback_for_a_degenerate_triangle() -> None:
    """A (near) collinear middle triangle takes the pseudo-inverse path: J_y as the reference."""
    p = nominal_nodes().copy()
    p[MB] = 0.5 * (p[ML] + p[MR]) + np.array([0.0, 0.0, 1e-4])
    tri = p[[ML, MR, MB]]
    assert tasks.inertia_inverse(tri - tri.mean(axis=0)) is None
    ref = ref_task_jacobian(p)  # entries up to ~1e4: 1e-12 relative to the largest
    atol = TOL * float(np.max(np.abs(ref)))
    np.testing.assert_allclose(tasks.task_jacobian(p), ref, rtol=0, atol=atol)
