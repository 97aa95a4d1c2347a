"""Plan messages carry their knot support surfaces and are validated on the way in."""

from __future__ import annotations

import numpy as np
import pytest

from geotruss_planner.conversions import (
    ConversionError,
    plan_from_msg,
    plan_to_msg,
    seconds_to_stamp,
    stamp_to_seconds,
)
from geotruss_planner.truss.geometry import nominal_nodes
from geotruss_planner.truss.kinematics import member_lengths
from geotruss_planner.truss.outcomes import PHASES
from geotruss_planner.types import Configuration, PhasePlan, StepPlan


def _plan(knots_per_phase: int) -> StepPlan:
    q = nominal_nodes()
    c = Configuration(q, member_lengths(q))
    phases = tuple(
        PhasePlan(name=n, contact_phase=int(p), method="projected", reason="", endpoint=c,
                  knots=(c,) * knots_per_phase,
                  knot_progress=np.linspace(0.5, 1.0, knots_per_phase),
                  knot_surfaces=((1, 0, 1, 1),) * knots_per_phase)
        for n, p in PHASES
    )  # fmt: skip
    return StepPlan(0.1, 0.1, 0.0, 54.0, 0.8, c, phases, np.zeros((21, 4)))


def test_knot_surfaces_round_trip_for_any_knot_count() -> None:
    plan = _plan(3)  # not the planner's own knot layout
    back = plan_from_msg(plan_to_msg(plan))
    assert [ph.knot_surfaces for ph in back.phases] == [ph.knot_surfaces for ph in plan.phases]


def test_malformed_knot_surfaces_are_rejected() -> None:
    msg = plan_to_msg(_plan(2))
    msg.phases[1].knot_surfaces = [1, 2, 3]
    with pytest.raises(ConversionError, match="4 values"):
        plan_from_msg(msg)
    msg.phases[1].knot_surfaces = [9] * 8
    with pytest.raises(ConversionError, match="0..3"):
        plan_from_msg(msg)


def test_non_finite_plan_is_rejected() -> None:
    msg = plan_to_msg(_plan(2))
    msg.primitives[5] = float("nan")
    with pytest.raises(ConversionError, match="NaN"):
        plan_from_msg(msg)


@pytest.mark.parametrize("t", [0.0, 1.5, 4.9999999999, 123.000000001])
def test_stamp_round_trip(t: float) -> None:
    st = seconds_to_stamp(t)
    assert 0 <= st.nanosec < 1_000_000_000
    assert stamp_to_seconds(st) == pytest.approx(t, abs=1e-9)
