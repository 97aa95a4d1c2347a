"""Geometry and parameters reconstructed from the paper's platform table."""

from __future__ import annotations

import numpy as np
import pytest

from geotruss_core.truss import geometry as geo
from geotruss_core.truss.kinematics import member_lengths
from geotruss_core.truss.morphology import stroke_reserve

NOMINAL_MARGIN = 0.023  # m: geometry.py states every nominal member keeps >= 23 mm each side


def test_topology_two_octahedra_sharing_a_triangle() -> None:
    members = geo.MEMBERS
    assert members.shape == (21, 2)
    pairs = {tuple(sorted(map(int, m))) for m in members}
    assert len(pairs) == 21, "duplicate member"
    deg = np.bincount(members.reshape(-1), minlength=9)
    # middle triangle nodes belong to both cells (degree 6); the others to one (degree 4)
    np.testing.assert_array_equal(deg, [4, 4, 4, 6, 6, 6, 4, 4, 4])
    assert geo.WHEEL_NODES == (geo.FL, geo.FR, geo.RL, geo.RR)
    assert len(geo.MEMBER_NAMES) == 21 and geo.MEMBER_NAMES[0] == "FL-FR"


def test_retracted_height_reproduces_the_table() -> None:
    p = geo.retracted_nodes()
    assert np.max(p[:, 2]) == pytest.approx(geo.RETRACTED_HEIGHT, abs=5e-4)  # 0.496 m
    np.testing.assert_allclose(member_lengths(p), geo.DEFAULT_PARAMS.length_min, atol=1e-12)
    np.testing.assert_allclose(p[list(geo.WHEEL_NODES), 2], geo.WHEEL_RADIUS)


def test_member_lengths_and_stroke_from_the_table() -> None:
    par = geo.DEFAULT_PARAMS
    assert par.actuator_retracted == 0.342 and par.extension_ratio == 1.46
    assert par.length_min == pytest.approx(0.342 + 2 * par.hub_offset)
    # the member's ratio, pin to pin (geometry module docstring)
    assert par.length_max / par.length_min == pytest.approx(1.46, abs=1e-12)
    assert par.stroke == pytest.approx(0.46 * par.length_min, abs=1e-12)
    assert par.length_max - par.length_min == pytest.approx(par.stroke)
    assert 2 * par.wheel_radius == pytest.approx(0.185)
    assert par.member_rate_max == 0.0065 and par.member_force_max == 54.0


def test_nominal_within_stroke_with_margins() -> None:
    p = geo.nominal_nodes()
    ell = member_lengths(p)
    par = geo.DEFAULT_PARAMS
    assert np.all(ell - par.length_min >= NOMINAL_MARGIN)
    assert np.all(par.length_max - ell >= NOMINAL_MARGIN)
    assert stroke_reserve(ell) >= NOMINAL_MARGIN
    # MB above the axle line (clear of the ground), wheels on the ground
    assert p[geo.MB, 2] > geo.WHEEL_RADIUS
    np.testing.assert_allclose(p[list(geo.WHEEL_NODES), 2], geo.WHEEL_RADIUS)


def test_masses_sum_to_the_total() -> None:
    par = geo.DEFAULT_PARAMS
    assert geo.node_masses(par).sum() == pytest.approx(par.total_mass)
    assert par.total_mass == pytest.approx(21 * 0.40 + 9 * 0.12 + 4 * 0.70)


@pytest.mark.parametrize(
    "field,value",
    [
        ("wheel_radius", 0.0),
        ("friction", -1.0),
        ("member_force_max", float("nan")),
        ("extension_ratio", 0.9),
    ],
)
def test_bad_parameters_are_rejected(field: str, value: float) -> None:
    with pytest.raises(geo.TrussModelError, match=field):
        geo.DEFAULT_PARAMS.with_(**{field: value})
