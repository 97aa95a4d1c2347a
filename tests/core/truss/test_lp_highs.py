"""The membership LP through HiGHS directly (truss.lp_highs) gives linprog's answers."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog
from truss_helpers import SupportConfig

from geotruss_core.truss.geometry import DEFAULT_PARAMS, N_COORDS
from geotruss_core.truss.lp_highs import solve_equality_lp
from geotruss_core.truss.statics import _lp_data, load_multiplier


def _configs(request: pytest.FixtureRequest) -> list[SupportConfig]:
    names = ("start_config", "front_wall_config", "rear_wall_config", "three_point_config")
    planned: list[SupportConfig] = request.getfixturevalue("planned_configs")
    return [request.getfixturevalue(n) for n in names] + list(planned)


@pytest.mark.parametrize("mu", [0.05, 0.5, 1.2])
@pytest.mark.parametrize("force_limit", [2.0, 54.0])
def test_beta_and_verdict_as_linprog(
    mu: float, force_limit: float, request: pytest.FixtureRequest
) -> None:
    """At every knot of a planned climb and the hand-made supports, with friction and member
    force limits from too small to ample: the same beta* as linprog(method="highs") on the same
    LP, and so the same beta* >= 1 verdict (small mu and F_max give betas below 1)."""
    verdicts = set()
    for c in _configs(request):
        _, _, a_eq, bounds, cost = _lp_data(c.nodes, c.surfaces, DEFAULT_PARAMS, force_limit, mu, 8)
        ref = linprog(cost, A_eq=a_eq, b_eq=np.zeros(N_COORDS), bounds=bounds, method="highs")
        ours = load_multiplier(c.nodes, c.surfaces, force_limit=force_limit, mu=mu)
        assert ours.success == (ref.status == 0), c.name
        beta_ref = float(ref.x[-1]) if ref.status == 0 else 0.0
        assert ours.beta == pytest.approx(beta_ref, rel=1e-9, abs=1e-9), (c.name, mu)
        verdicts.add(ours.beta >= 1.0)
    if force_limit > 50.0 and mu > 0.4:
        assert True in verdicts


def test_infeasible_lp_is_reported() -> None:
    """x >= 0 with x1 + x2 = -1 has no solution: not optimal, no x."""
    res = solve_equality_lp(
        np.array([1.0, 1.0]),
        np.array([[1.0, 1.0]]),
        np.array([-1.0]),
        np.zeros(2),
        np.full(2, np.inf),
    )
    assert not res.optimal and res.x is None


def test_equality_lp_optimum() -> None:
    """min -x1 s.t. x1 + x2 = 1, 0 <= x <= 0.7 -> x = (0.7, 0.3)."""
    res = solve_equality_lp(
        np.array([-1.0, 0.0]), np.array([[1.0, 1.0]]), np.array([1.0]), np.zeros(2), np.full(2, 0.7)
    )
    assert res.optimal and res.x is not None
    np.testing.assert_allclose(res.x, [0.7, 0.3], atol=1e-9)
