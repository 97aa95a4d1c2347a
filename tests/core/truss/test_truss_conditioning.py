"""Plan conditioning: the side of each cell and sigma_21 on the paths between knots."""

from __future__ import annotations

import numpy as np
import pytest

import geotruss_core.truss.constraints as constraints
from geotruss_core.truss.conditioning import SIGMA_WARN, path_sigma_min, plan_conditioning
from geotruss_core.truss.geometry import TrussModelError, nominal_nodes


def _rear_cell_mirrored(q: np.ndarray) -> np.ndarray:
    a, b, c = (q[k] for k in constraints.SHARED_TRIANGLE)
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n)
    out = q.copy()
    for k in (6, 7, 8):
        out[k] = q[k] - 2.0 * (n @ (q[k] - a)) * n
    return out


def test_the_nominal_morphology_is_well_conditioned() -> None:
    q = nominal_nodes()
    cond = plan_conditioning([q, q + np.array([0.05, 0.0, 0.0])])
    assert cond.min_cell_side_m == pytest.approx(0.40)
    assert cond.first_turned_knot is None
    assert cond.min_sigma_between_knots > 10 * SIGMA_WARN
    assert cond.warnings() == []


def test_turning_the_rear_cell_passes_a_singular_configuration() -> None:
    q = nominal_nodes()
    folded = _rear_cell_mirrored(q)
    cond = plan_conditioning([q, folded])
    assert cond.first_turned_knot == 1
    assert cond.min_cell_side_m == pytest.approx(-0.40)
    # half-way the rear cell is flat: its outer nodes move out of its plane at first order free
    assert cond.min_sigma_between_knots < 1e-9
    assert cond.at_knot == 1
    assert len(cond.warnings()) == 2
    # both ends themselves are regular: the rank test at the knots cannot see the passage
    assert path_sigma_min([folded, folded])[0] > SIGMA_WARN


def test_no_knots_is_an_error() -> None:
    with pytest.raises(TrussModelError, match="at least one knot"):
        plan_conditioning([])
