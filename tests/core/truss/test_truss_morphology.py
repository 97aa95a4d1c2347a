"""Membership test of M_{sigma,H}: each condition fails alone and says by how much."""

from __future__ import annotations

import numpy as np
import pytest
from truss_helpers import SupportConfig

from geotruss_core.truss.contact import PHASE_SURFACES, ContactPhase, Step
from geotruss_core.truss.geometry import DEFAULT_PARAMS, FT, N_MEMBERS, nominal_nodes
from geotruss_core.truss.kinematics import closure_residual, member_lengths
from geotruss_core.truss.morphology import (
    CLOSURE_TOL,
    CONTACT_TOL,
    MembershipResult,
    check_membership,
)
from geotruss_core.truss.outcomes import START_GAP
from geotruss_core.truss.statics import load_multiplier
from geotruss_planner.planning.core import SolvedPlan

GROUND = PHASE_SURFACES[ContactPhase.GROUND]
H = 0.10


def _only(res: MembershipResult, condition: str) -> list[float]:
    """Margins of the violations, asserting they all are of ``condition``."""
    assert not res.ok
    assert {v.condition for v in res.violations} == {condition}, res.summary()
    assert condition in res.summary() and "short by" in res.summary()
    return [v.margin for v in res.violations]


def test_start_configuration_is_in_m(start_config: SupportConfig) -> None:
    res = check_membership(start_config.nodes, start_config.lengths, GROUND, Step(H))
    assert res.ok, res.summary()
    assert res.summary() == "in M"
    assert res.rank == N_MEMBERS and res.beta >= 1.0 and res.closure_residual < 1e-12


def test_every_planned_knot_result_matches_a_fresh_check(plan010: SolvedPlan) -> None:
    for ph in plan010.phases:
        for k in ph.knots:
            fresh = check_membership(
                k.solution.nodes, k.solution.lengths, k.spec.surfaces, Step(plan010.height)
            )
            assert fresh.ok == k.membership.ok
            assert fresh.beta == pytest.approx(k.membership.beta, rel=1e-9)


def test_closure_violation(start_config: SupportConfig) -> None:
    nodes = start_config.nodes.copy()
    nodes[FT, 2] += 0.002  # top node off its members: lengths no longer close
    expect = float(
        np.max(np.abs(closure_residual(nodes, start_config.lengths)) / start_config.lengths)
    )
    res = check_membership(nodes, start_config.lengths, GROUND, Step(H))
    (margin,) = _only(res, "closure")
    assert margin == pytest.approx(CLOSURE_TOL - expect, rel=1e-9)
    assert res.closure_residual == pytest.approx(expect)
    assert 1e-3 < expect < 3e-3


def test_stroke_violation(start_config: SupportConfig) -> None:
    """The same closed configuration against an actuator 3 mm shorter than its longest member."""
    ell = start_config.lengths
    k = int(np.argmax(ell))
    par = DEFAULT_PARAMS
    ratio = (float(ell[k]) - 0.003) / par.length_min  # the member's ratio, pin to pin
    short = DEFAULT_PARAMS.with_(extension_ratio=ratio)
    res = check_membership(start_config.nodes, ell, GROUND, Step(H), short)
    (margin,) = _only(res, "stroke")
    assert margin == pytest.approx(-0.003, abs=1e-9)
    assert res.stroke_reserve == pytest.approx(-0.003, abs=1e-9)
    assert res.violations[0].detail == f"member {k}"


def test_contact_violation(start_config: SupportConfig) -> None:
    nodes = start_config.nodes.copy()
    nodes[:, 2] += 0.001  # the whole truss 1 mm above the ground: no wheel touches
    res = check_membership(nodes, start_config.lengths, GROUND, Step(H))
    margins = _only(res, "contact")
    assert len(margins) == 4
    assert margins == pytest.approx([CONTACT_TOL - 0.001] * 4, abs=1e-12)
    assert res.contact_error == pytest.approx(0.001)


def test_clearance_violation(start_config: SupportConfig) -> None:
    """Moved 2 START_GAP forward, the front wheels are START_GAP into the wall."""
    nodes = start_config.nodes.copy()
    nodes[:, 0] += 2 * START_GAP
    res = check_membership(nodes, start_config.lengths, GROUND, Step(H))
    (margin,) = _only(res, "clearance/support")
    # the approach stance is solved with its wheel targets held to 1e-6 m (outcomes.start_nodes)
    assert margin == pytest.approx(-START_GAP, abs=2e-6)
    assert "clear of step" in res.violations[0].detail


def test_load_violation(start_config: SupportConfig) -> None:
    beta = load_multiplier(start_config.nodes, GROUND).beta
    fl = 54.0 * 0.5 / beta  # force limit at which beta* = 0.5 exactly (beta* is linear in F)
    res = check_membership(
        start_config.nodes, start_config.lengths, GROUND, Step(H), force_limit=fl
    )
    (margin,) = _only(res, "load")
    assert margin == pytest.approx(0.5 - 1.0, rel=1e-6)
    assert res.beta == pytest.approx(0.5, rel=1e-6)


def test_friction_reported_as_load_violation_on_the_wall(front_wall_config: SupportConfig) -> None:
    c = front_wall_config
    ok = check_membership(c.nodes, c.lengths, c.surfaces, Step(c.height))
    assert ok.ok, ok.summary()
    res = check_membership(c.nodes, c.lengths, c.surfaces, Step(c.height), friction=1e-3)
    (margin,) = _only(res, "load")
    assert margin < -0.99


def test_rank_violation_of_a_flat_truss() -> None:
    p = nominal_nodes()
    p[:, 2] = DEFAULT_PARAMS.wheel_radius
    res = check_membership(p, member_lengths(p), GROUND, Step(H, wall_x=5.0))
    rank = [v for v in res.violations if v.condition == "rank"]
    assert len(rank) == 1 and rank[0].margin == res.rank - N_MEMBERS < 0
