"""Primitive planner core (ROS-free): source solve, primitives, projection, full baseline."""

from .core import (
    PlannerError,
    PlannerOptions,
    SolvedPlan,
    compare_methods,
    crosses_outcome,
    needs_alternates,
    plan_full,
    plan_source,
    project_plan,
    to_step_plan,
    with_alternates,
)
from .service import PlanCache, PlanRequest, PlanResult, plan_step

__all__ = [
    "PlanCache",
    "PlanRequest",
    "PlanResult",
    "PlannerError",
    "PlannerOptions",
    "SolvedPlan",
    "compare_methods",
    "crosses_outcome",
    "needs_alternates",
    "plan_full",
    "plan_source",
    "plan_step",
    "project_plan",
    "to_step_plan",
    "with_alternates",
]
