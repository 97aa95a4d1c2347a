"""Fixtures of the state-estimator tests (plain pytest, no rclpy): a planned 0.10 m climb's
knots as model truth (the plan is solved once per pytest run, about 30 s on a loaded machine)."""

from __future__ import annotations

import pytest

from geotruss_core.truss.contact import PHASE_SURFACES, ContactPhase
from geotruss_core.truss.geometry import DEFAULT_PARAMS
from geotruss_hw.state_estimation.model_truth import KnotTruth

PLAN_HEIGHT = 0.10  # m


@pytest.fixture(scope="session")
def plan_knots() -> list[KnotTruth]:
    """Start stance and every solved knot of plan_source(0.10), with the plan's unload caps."""
    from geotruss_planner.planning.core import plan_source

    weight = DEFAULT_PARAMS.total_mass * DEFAULT_PARAMS.gravity
    plan = plan_source(PLAN_HEIGHT)
    knots = [KnotTruth(plan.start, PHASE_SURFACES[ContactPhase.GROUND], {})]
    for phase in plan.phases:
        for k in phase.knots:
            if k.solution.success:
                caps = {w: f * weight for w, f in k.spec.load_fractions}
                if k.spec.unload:
                    caps[k.spec.unload[0]] = k.spec.unload[1] * weight
                knots.append(KnotTruth(k.solution.nodes, tuple(k.spec.surfaces), caps))
    assert len(knots) > 40, "too few solved knots in the 0.10 m plan"
    return knots
