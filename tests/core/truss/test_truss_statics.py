"""Load multiplier beta* (eq. static_balance): primal vs dual, equilibrium, friction, F_max."""

from __future__ import annotations

import numpy as np
import pytest
from truss_helpers import SupportConfig

from geotruss_core.truss.contact import PHASE_SURFACES, ContactPhase, Surface
from geotruss_core.truss.geometry import N_MEMBERS, WHEEL_NODES, nominal_nodes
from geotruss_core.truss.kinematics import rigidity_matrix
from geotruss_core.truss.statics import (
    BETA_CAP,
    gravity_wrench,
    load_multiplier,
    load_multiplier_dual,
)

F_MAX = 54.0


def _all_configs(request: pytest.FixtureRequest) -> list[SupportConfig]:
    names = ("start_config", "front_wall_config", "rear_wall_config", "three_point_config")
    out = [request.getfixturevalue(n) for n in names]
    planned: list[SupportConfig] = request.getfixturevalue("planned_configs")
    seen: set[tuple[Surface, ...]] = set()
    for c in planned:  # one knot of every support pattern in the plan, plus the last (TOP)
        if c.surfaces not in seen:
            seen.add(c.surfaces)
            out.append(c)
    out.append(planned[-1])
    return out


def _equilibrium_residual(c: SupportConfig, mu: float, force_limit: float = F_MAX) -> float:
    res = load_multiplier(c.nodes, c.surfaces, mu=mu, force_limit=force_limit)
    nodal = -rigidity_matrix(c.nodes).T @ res.tension + res.beta * gravity_wrench()
    nodal = nodal.reshape(9, 3)
    for w, f in zip(res.wheels, res.contact_forces, strict=True):
        nodal[WHEEL_NODES[w]] += f
    return float(np.max(np.abs(nodal)))


@pytest.mark.parametrize("mu", [0.3, 0.8, 1.5])
def test_primal_and_dual_lp_agree(mu: float, request: pytest.FixtureRequest) -> None:
    """beta* from the primal LP equals the optimum of its dual (virtual work), an independent
    formulation solved separately, at configurations of every support phase."""
    configs = _all_configs(request)
    assert {c.phase for c in configs} >= set(ContactPhase)
    for c in configs:
        for facets in (8, 16):
            p = load_multiplier(c.nodes, c.surfaces, mu=mu, n_facets=facets).beta
            d = load_multiplier_dual(c.nodes, c.surfaces, mu=mu, n_facets=facets)
            assert p == pytest.approx(d, rel=1e-6, abs=1e-7), (c.name, mu, facets)


def test_optimum_is_an_admissible_equilibrium(request: pytest.FixtureRequest) -> None:
    """At the optimum: R^T f + J_c^T lambda + beta w_g = 0, |t| <= F_max, lambda in the cone."""
    for c in _all_configs(request):
        for mu in (0.5, c.friction):
            res = load_multiplier(c.nodes, c.surfaces, mu=mu)
            assert res.success
            assert _equilibrium_residual(c, mu) < 1e-6 * F_MAX, c.name
            assert np.all(np.abs(res.tension) <= F_MAX * (1 + 1e-9))
            for w, f in zip(res.wheels, res.contact_forces, strict=True):
                n = (
                    np.array([0.0, 0.0, 1.0])
                    if c.surfaces[w] != Surface.WALL
                    else np.array([-1.0, 0.0, 0.0])
                )
                fn = f @ n
                assert fn >= -1e-7
                assert np.linalg.norm(f - fn * n) <= mu * fn + 1e-6, (c.name, w)


def test_wall_phases_lose_feasibility_as_friction_vanishes(
    front_wall_config: SupportConfig, rear_wall_config: SupportConfig
) -> None:
    """On the wall the wheels are held up by wall friction alone: beta* -> 0 as mu -> 0."""
    for c in (front_wall_config, rear_wall_config):
        mus = [c.friction, 0.4, 0.1, 1e-2, 1e-3]
        betas = [load_multiplier(c.nodes, c.surfaces, mu=m).beta for m in mus]
        assert betas[0] >= 1.0, (c.name, betas)
        assert all(b1 >= b2 - 1e-9 for b1, b2 in zip(betas, betas[1:], strict=False)), betas
        assert betas[-1] < 0.01, (c.name, betas)
        assert load_multiplier_dual(c.nodes, c.surfaces, mu=1e-3) < 0.01


def test_ground_and_top_phases_keep_beta_without_friction(
    start_config: SupportConfig, planned_configs: list[SupportConfig]
) -> None:
    """With all supports on horizontal surfaces, gravity needs no friction: beta* stays >= 1 as
    mu -> 0.  It drops (lateral friction lets the contacts relieve some members): in the sheared
    approach stance from 6.1 to 2.3, so only beta* >= 1 and monotonicity are asserted."""
    top = planned_configs[-1]
    assert top.surfaces == PHASE_SURFACES[ContactPhase.TOP]
    front_top = next(
        c for c in planned_configs if c.surfaces == PHASE_SURFACES[ContactPhase.FRONT_TOP]
    )
    for c in (start_config, front_top, top):
        b_nom = load_multiplier(c.nodes, c.surfaces, mu=0.8).beta
        b_low = load_multiplier(c.nodes, c.surfaces, mu=1e-3).beta
        assert b_nom >= 1.0
        assert 1.0 <= b_low <= b_nom + 1e-9, (c.name, b_nom, b_low)


@pytest.mark.parametrize("which", ["three_point_config", "start_config", "front_wall_config"])
def test_force_limit_scales_member_limited_beta(which: str, request: pytest.FixtureRequest) -> None:
    """The LP is homogeneous in (t, lambda, beta) with cones: below the cap, beta*(k F) = k
    beta*(F) exactly, and at the optimum some member force is at its limit (binding)."""
    c: SupportConfig = request.getfixturevalue(which)
    r1 = load_multiplier(c.nodes, c.surfaces, mu=c.friction, force_limit=F_MAX)
    r2 = load_multiplier(c.nodes, c.surfaces, mu=c.friction, force_limit=2 * F_MAX)
    rh = load_multiplier(c.nodes, c.surfaces, mu=c.friction, force_limit=0.5 * F_MAX)
    assert 0 < 2 * r1.beta < BETA_CAP
    assert r2.beta == pytest.approx(2 * r1.beta, rel=1e-7)
    assert rh.beta == pytest.approx(0.5 * r1.beta, rel=1e-7)
    for res, f in ((r1, F_MAX), (r2, 2 * F_MAX), (rh, 0.5 * F_MAX)):
        assert np.max(np.abs(res.tension)) == pytest.approx(f, rel=1e-7), "member force binds"


def test_beta_is_capped_when_members_no_longer_bind() -> None:
    """With an enormous force limit the cap, not a member, bounds beta*: no member binds."""
    p = nominal_nodes()
    s = PHASE_SURFACES[ContactPhase.GROUND]
    big = 1e5
    res = load_multiplier(p, s, force_limit=big)
    assert res.beta == pytest.approx(BETA_CAP)
    assert np.max(np.abs(res.tension)) < big * (1 - 1e-3)
    assert load_multiplier_dual(p, s, force_limit=big) == pytest.approx(BETA_CAP)


def test_no_support_no_equilibrium() -> None:
    """All wheels lifted: nothing balances gravity, beta* = 0 (primal and dual)."""
    p = nominal_nodes()
    s = (Surface.NONE,) * 4
    assert load_multiplier(p, s).beta == pytest.approx(0.0, abs=1e-9)
    assert load_multiplier_dual(p, s) == pytest.approx(0.0, abs=1e-9)
    assert load_multiplier(p, s).tension.shape == (N_MEMBERS,)
