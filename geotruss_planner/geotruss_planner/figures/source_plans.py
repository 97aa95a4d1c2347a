"""Source plans by height for the figures, solved once per height and options in a run.

Not the planner service's cache (:class:`geotruss_planner.planning.service.PlanCache`, which
serves /plan_step requests): this one only logs each source solve for the figures run.
"""

from __future__ import annotations

from ..planning.core import (
    PlannerOptions,
    SolvedPlan,
    needs_alternates,
    plan_source,
    with_alternates,
)
from .plan_summary import plan_failure
from .progress_log import log


class SourcePlanCache:
    """Source solves by height (one per height and options in a run), with progress lines."""

    def __init__(self, options: PlannerOptions) -> None:
        self.options = options
        self._plans: dict[float, SolvedPlan] = {}

    def source(self, height: float) -> SolvedPlan:
        key = round(float(height), 6)
        if key not in self._plans:
            log(f"source solve at H = {key:.4f} m ...")
            plan = plan_source(key, self.options)
            self._plans[key] = plan
            state = "feasible" if plan.feasible else f"INFEASIBLE ({plan_failure(plan)})"
            log(
                f"  H = {key:.4f} m: {plan.stats.objective_evaluations} objective evaluations, "
                f"{plan.time_s:.2f} s, {state}"
            )
        return self._plans[key]

    def source_for(self, height: float, target: float) -> SolvedPlan:
        """The source plan at ``height`` for a projection to ``target``: with its alternates
        (the other rear-recovery outcome, solved on first need and kept) when ``target`` is
        across the switch (core.crosses_outcome)."""
        plan = self.source(height)
        if needs_alternates(plan, target):
            key = round(float(height), 6)
            log(f"source at H = {key:.4f} m: solving the other rear-recovery outcome ...")
            plan = self._plans[key] = with_alternates(plan)
            bad = [ph.failure() for ph in plan.alternates if not ph.feasible]
            state = f"INFEASIBLE: {bad[0]}" if bad else "feasible"
            log(f"  {plan.alternate_stats.objective_evaluations} objective evaluations, {state}")
        return plan
