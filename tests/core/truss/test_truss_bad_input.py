"""Bad input: each gives a TrussModelError whose message names the valid range."""

from __future__ import annotations

import re

import numpy as np
import pytest

from geotruss_core.truss.contact import (
    GEOMETRIC_HEIGHT_LIMIT,
    PHASE_SURFACES,
    ContactPhase,
    Step,
    check_height,
)
from geotruss_core.truss.geometry import DEFAULT_PARAMS, TrussModelError, nominal_nodes
from geotruss_core.truss.kinematics import forward_kinematics, member_lengths, validate_lengths
from geotruss_core.truss.morphology import check_membership
from geotruss_planner.planning.core import plan_source

HEIGHT_RANGE = re.escape(f"(0, {GEOMETRIC_HEIGHT_LIMIT:.3f}]")
STROKE_RANGE = re.escape(f"[{DEFAULT_PARAMS.length_min:.4f}, {DEFAULT_PARAMS.length_max:.4f}]")
BAD_HEIGHTS = [0.0, -0.1, float("nan"), float("inf"), GEOMETRIC_HEIGHT_LIMIT + 1e-6, 5.0]


@pytest.mark.parametrize("h", BAD_HEIGHTS)
def test_bad_heights_name_the_valid_range(h: float) -> None:
    with pytest.raises(TrussModelError, match=HEIGHT_RANGE):
        check_height(h)
    with pytest.raises(TrussModelError, match=HEIGHT_RANGE):
        Step(h)


@pytest.mark.parametrize("h", [0.0, float("nan"), GEOMETRIC_HEIGHT_LIMIT + 0.01])
def test_planner_rejects_bad_heights_before_solving(h: float) -> None:
    with pytest.raises(TrussModelError, match=HEIGHT_RANGE):
        plan_source(h)


def test_non_numeric_height() -> None:
    with pytest.raises(TrussModelError, match=re.escape("(0, ")):
        check_height("high")  # type: ignore[arg-type]


def test_height_limit_itself_is_valid() -> None:
    assert check_height(GEOMETRIC_HEIGHT_LIMIT) == GEOMETRIC_HEIGHT_LIMIT
    assert check_height(1e-6) == 1e-6


@pytest.mark.parametrize("shape", [(20,), (22,), (21, 1), (3, 7), ()])
def test_lengths_of_wrong_shape(shape: tuple[int, ...]) -> None:
    bad = np.full(shape, 0.5)
    with pytest.raises(TrussModelError, match=re.escape("(21,)")):
        validate_lengths(bad)
    with pytest.raises(TrussModelError, match=re.escape("21")):
        forward_kinematics(bad, nominal_nodes())


@pytest.mark.parametrize("delta", [-0.001, +0.001, -0.2, +0.2])
def test_lengths_out_of_stroke(delta: float) -> None:
    ell = member_lengths(nominal_nodes())
    k = 7
    ell[k] = (DEFAULT_PARAMS.length_min if delta < 0 else DEFAULT_PARAMS.length_max) + delta
    with pytest.raises(TrussModelError, match=STROKE_RANGE) as err:
        validate_lengths(ell)
    assert f"member {k}" in str(err.value)
    with pytest.raises(TrussModelError, match=STROKE_RANGE):
        forward_kinematics(ell, nominal_nodes())


@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_non_finite_lengths(value: float) -> None:
    ell = member_lengths(nominal_nodes())
    ell[3] = value
    with pytest.raises(TrussModelError, match="NaN or infinite"):
        validate_lengths(ell)


def test_bad_node_arrays() -> None:
    ell = member_lengths(nominal_nodes())
    with pytest.raises(TrussModelError, match="27 values"):
        forward_kinematics(ell, np.zeros((8, 3)))
    bad = nominal_nodes()
    bad[2, 1] = np.nan
    with pytest.raises(TrussModelError, match="NaN"):
        forward_kinematics(ell, bad)


def test_check_membership_rejects_bad_lengths_with_truss_model_error() -> None:
    with pytest.raises(TrussModelError, match=re.escape("(21,)")):
        check_membership(
            nominal_nodes(), np.ones(20), PHASE_SURFACES[ContactPhase.GROUND], Step(0.1)
        )


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"mu": -0.1}, "friction"),
        ({"mu": float("nan")}, "friction"),
        ({"force_limit": 0.0}, "force limit"),
        ({"n_facets": 2}, "facets"),
    ],
)
def test_load_multiplier_rejects_bad_parameters(kwargs: dict[str, float], match: str) -> None:
    from geotruss_core.truss.statics import load_multiplier

    with pytest.raises(TrussModelError, match=match):
        load_multiplier(nominal_nodes(), PHASE_SURFACES[ContactPhase.GROUND], **kwargs)  # type: ignore[arg-type]
