"""Whether every knot of a planned sequence is in its morphology set (the plan criterion)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

from geotruss_core.truss.contact import check_height
from geotruss_core.truss.geometry import DEFAULT_PARAMS, TrussModelError, TrussParams

from ..planning.core import PlannerOptions, SolvedPlan, plan_source
from .json_values import json_number


@dataclass(frozen=True)
class PlanCheck:
    """Whether every knot of a planned sequence is in its morphology set; the first failure."""

    height: float
    feasible: bool
    failing_phase: str | None
    failing_knot: int | None
    failing_s: float | None
    reason: str
    min_beta: float
    min_stroke_reserve: float
    n_knots: int
    solver_failures: int
    time_s: float

    def to_json(self) -> dict[str, Any]:
        return {
            "height": self.height,
            "feasible": self.feasible,
            "failing_phase": self.failing_phase,
            "failing_knot": self.failing_knot,
            "failing_s": self.failing_s,
            "reason": self.reason,
            "min_beta": json_number(self.min_beta),
            "min_stroke_reserve": json_number(self.min_stroke_reserve),
            "n_knots": self.n_knots,
            "solver_failures": self.solver_failures,
            "time_s": self.time_s,
        }


def check_plan(plan: SolvedPlan) -> PlanCheck:
    """Membership of every knot of ``plan`` (the bisection criterion), first failing knot.

    A knot counts as feasible when its configuration is in M_{sigma,H}; an IPOPT status other
    than success is reported in ``solver_failures`` and, for a failing knot, in the reason.
    """
    first: tuple[str, int, float, str] | None = None
    betas, reserves, n, solver_fail = [], [], 0, 0
    for ph in plan.phases:
        for i, k in enumerate(ph.knots):
            n += 1
            betas.append(k.membership.beta)
            reserves.append(k.membership.stroke_reserve)
            if not k.solution.success:
                solver_fail += 1
            if first is None and not k.membership.ok:
                why = k.membership.summary()
                if not k.solution.success:
                    why = f"IPOPT {k.solution.message}; {why}"
                first = (ph.name, i, float(k.spec.s), why)
    return PlanCheck(
        height=plan.height,
        feasible=first is None,
        failing_phase=first[0] if first else None,
        failing_knot=first[1] if first else None,
        failing_s=first[2] if first else None,
        reason=first[3] if first else "",
        min_beta=float(min(betas)),
        min_stroke_reserve=float(min(reserves)),
        n_knots=n,
        solver_failures=solver_fail,
        time_s=plan.time_s,
    )


def plan_error(height: float, err: Exception, time_s: float) -> PlanCheck:
    """The check of a height whose plan_source raised: infeasible, with the error as reason."""
    nan = float("nan")
    return PlanCheck(
        height, False, None, None, None, f"plan_source raised: {err}", nan, nan, 0, 0, time_s
    )


def solve_and_check(
    height: float, options: PlannerOptions, params: TrussParams = DEFAULT_PARAMS
) -> tuple[SolvedPlan | None, PlanCheck]:
    """plan_source at a valid ``height`` and its check; a solver-level failure (TrussModelError
    from a valid height) is reported as an infeasible check with no plan, not raised."""
    t0 = time.perf_counter()
    try:
        plan = plan_source(height, options, params)
        return plan, check_plan(plan)
    except TrussModelError as err:
        return None, plan_error(height, err, time.perf_counter() - t0)


def plan_check_at(
    height: float,
    options: PlannerOptions,
    params: TrussParams = DEFAULT_PARAMS,
    plans: dict[float, PlanCheck] | None = None,
) -> PlanCheck:
    """Plan check at ``height``, from the cache when already solved."""
    key = round(check_height(height), 9)
    if plans is not None and key in plans:
        return plans[key]
    _, chk = solve_and_check(key, options, params)
    if plans is not None:
        plans[key] = chk
    return chk
