"""The held-out sweep's plans, re-checked from the committed data (docs/data/heldout_sweep.json,
written by scripts/bench_heldout.py).

Every knot of each sampled plan that the sweep calls feasible is checked again here from its
node positions and member lengths alone, with the independent checks of test_core.py: closure
from the node distances, stroke from the length limits, rank 21 from an SVD of a rigidity
matrix built in the test, wheel contact from the wheel positions (and beta* from the project's
LP, the definition of the load multiplier).  The sweep's own counts must say that every knot of
every feasible plan passed the planner's morphology-set check.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_core import independent_violations

from geotruss_core.truss.geometry import N_MEMBERS
from geotruss_planner.planning.core import PlannerOptions

DATA = Path(__file__).resolve().parents[2] / "docs" / "data" / "heldout_sweep.json"
TUNING_HEIGHTS = (0.075, 0.10, 0.20, 0.30)


@pytest.fixture(scope="module")
def sweep() -> dict[str, Any]:
    return json.loads(DATA.read_text())


def _options(sample: dict[str, Any]) -> PlannerOptions:
    return PlannerOptions(
        support_distance=sample["support_distance"],
        force_limit=sample["force_limit"],
        friction=sample["friction"],
        wall_x=sample["wall_x"],
    )


def test_the_sweep_is_held_out_and_large_enough(sweep: dict[str, Any]) -> None:
    s = sweep["summary"]
    targets = s["held_out_targets_primitive_plans"]
    assert len(targets) >= 20, targets
    assert not any(abs(t - u) < 1e-9 for t in targets for u in TUNING_HEIGHTS)
    assert {r["source_height"] for r in sweep["transfers"]} == {0.10, 0.20}


def test_every_knot_of_every_feasible_plan_passed_the_membership_check(
    sweep: dict[str, Any],
) -> None:
    for r in sweep["transfers"]:
        for m in ("primitive", "full_best", "full"):
            if r[m]["feasible"]:
                assert r[m]["knots_in_M"] == r[m]["knots"] > 0, (r["target_height"], m)


def test_sampled_plans_pass_the_independent_checks(sweep: dict[str, Any]) -> None:
    samples = sweep["sample_plans"]
    assert len(samples) >= 5
    checked = 0
    for sample in samples:
        opt = _options(sample)
        for method in ("primitive", "full_best"):
            plan = sample[method]
            if not plan["feasible"]:
                continue
            for k in plan["knots"]:
                viol = independent_violations(
                    np.array(k["nodes"]),
                    np.array(k["lengths"]),
                    tuple(k["surfaces"]),
                    sample["target_height"],
                    opt,
                )
                assert viol == [], (
                    sample["source_height"],
                    sample["target_height"],
                    method,
                    k["phase"],
                    k["s"],
                    viol,
                )
                checked += 1
    assert checked >= 100, checked


def test_the_recheck_flags_a_broken_knot(sweep: dict[str, Any]) -> None:
    """The checks above are not vacuous on this data: a sampled knot with one member 1 mm
    longer fails closure, and all members beyond the stroke fail stroke."""
    sample = next(s for s in sweep["sample_plans"] if s["primitive"]["feasible"])
    k = sample["primitive"]["knots"][len(sample["primitive"]["knots"]) // 2]
    nodes, lengths = np.array(k["nodes"]), np.array(k["lengths"])
    args = (tuple(k["surfaces"]), sample["target_height"], _options(sample))
    assert independent_violations(nodes, lengths, *args) == []
    longer = lengths.copy()
    longer[3] += 1e-3
    assert any(v.startswith("closure") for v in independent_violations(nodes, longer, *args))
    far = np.full(N_MEMBERS, 10.0)
    assert any(v.startswith("stroke") for v in independent_violations(nodes, far, *args))
