"""Rank of the rigidity matrix and forward kinematics (closure from perturbed guesses)."""

from __future__ import annotations

import numpy as np
import pytest
from truss_helpers import SupportConfig

from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    MEMBERS,
    N_MEMBERS,
    nominal_nodes,
    retracted_nodes,
)
from geotruss_core.truss.kinematics import (
    forward_kinematics,
    member_lengths,
    rigid_motion_basis,
    rigidity_matrix,
    rigidity_rank,
)

RANK_SV_MIN = 1e-3  # smallest non-zero singular value of R at a regular configuration, [-]


def _smallest_singular(nodes: np.ndarray) -> float:
    return float(np.linalg.svd(rigidity_matrix(nodes), compute_uv=False)[N_MEMBERS - 1])


def test_rank_21_at_nominal_and_retracted() -> None:
    for p in (nominal_nodes(), retracted_nodes()):
        assert rigidity_rank(p) == N_MEMBERS
        assert _smallest_singular(p) > RANK_SV_MIN


def test_rank_21_at_every_planned_configuration(
    planned_configs: list[SupportConfig],
    front_wall_config: SupportConfig,
    rear_wall_config: SupportConfig,
) -> None:
    for c in [*planned_configs, front_wall_config, rear_wall_config]:
        assert rigidity_rank(c.nodes) == N_MEMBERS, c.name
        assert _smallest_singular(c.nodes) > RANK_SV_MIN, c.name


def test_rank_drops_for_a_flat_truss() -> None:
    """A planar framework cannot be rigid in 3D: out-of-plane motions are in the null space."""
    p = nominal_nodes()
    p[:, 2] = 0.1
    assert rigidity_rank(p) < N_MEMBERS


def _closure_error(nodes: np.ndarray, lengths: np.ndarray) -> float:
    """Independent closure measure: max | ||p_i - p_j|| - l_e | [m]."""
    d = nodes[MEMBERS[:, 0]] - nodes[MEMBERS[:, 1]]
    return float(np.max(np.abs(np.linalg.norm(d, axis=1) - lengths)))


@pytest.mark.parametrize("sigma", [1e-3, 5e-3, 2e-2])
def test_forward_kinematics_closes_from_perturbed_guesses(
    sigma: float, planned_configs: list[SupportConfig], rng: np.random.Generator
) -> None:
    configs = [(nominal_nodes(), member_lengths(nominal_nodes()))]
    configs += [(c.nodes, c.lengths) for c in planned_configs[:: max(1, len(planned_configs) // 5)]]
    for nodes, lengths in configs:
        guess = nodes + rng.normal(scale=sigma, size=nodes.shape)
        fk = forward_kinematics(lengths, guess)
        assert fk.success, fk.message
        assert fk.residual < 1e-9
        assert _closure_error(fk.nodes, lengths) < 1e-9
        # the result is the configuration itself, up to a rigid motion near the guess
        d = member_lengths(fk.nodes) - lengths
        assert np.max(np.abs(d)) < 1e-9


def test_forward_kinematics_reaches_new_lengths(rng: np.random.Generator) -> None:
    """New member lengths within stroke (not those of the guess) close from the nominal guess."""
    p = nominal_nodes()
    l0 = member_lengths(p)
    lo, hi = DEFAULT_PARAMS.length_min, DEFAULT_PARAMS.length_max
    for _ in range(5):
        target = np.clip(l0 + rng.uniform(-0.01, 0.01, size=N_MEMBERS), lo, hi)
        fk = forward_kinematics(target, p)
        assert fk.success, fk.message
        assert _closure_error(fk.nodes, target) < 1e-9


def test_forward_kinematics_steps_are_orthogonal_to_rigid_motions() -> None:
    """The gauge is fixed by the guess: the correction has no rigid-body component."""
    p = nominal_nodes()
    l_new = member_lengths(p)
    l_new[13] += 0.004
    fk = forward_kinematics(l_new, p)
    assert fk.success
    basis = rigid_motion_basis(p)
    dq = (fk.nodes - p).reshape(-1)
    # first-order statement: the rigid component is second order in the length change
    assert np.linalg.norm(basis.T @ dq) < 1e-2 * np.linalg.norm(dq)


@pytest.mark.parametrize("axis,angle", [((1, 0, 0), 0.2), ((0, 1, 0), -0.3), ((1, 1, 0), 0.5)])
def test_place_on_ground_fixes_the_support_gauge(axis: tuple[int, int, int], angle: float) -> None:
    """A rigidly tilted and shifted truss is put back with its wheels on z = r, shape unchanged."""
    from geotruss_core.truss.geometry import WHEEL_NODES, WHEEL_RADIUS
    from geotruss_core.truss.kinematics import place_on_ground

    p = nominal_nodes()
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    rot = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
    q = p @ rot.T + np.array([0.3, 0.1, 0.5])
    g = place_on_ground(q, WHEEL_NODES, WHEEL_RADIUS)
    np.testing.assert_allclose(g[list(WHEEL_NODES), 2], WHEEL_RADIUS, atol=1e-12)
    np.testing.assert_allclose(member_lengths(g), member_lengths(p), atol=1e-12)
    assert np.all(g[[2, 8], 2] > 0.4)  # top nodes up, not flipped
