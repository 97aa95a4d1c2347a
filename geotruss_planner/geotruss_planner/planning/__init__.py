"""Primitive planner core (ROS-free): source solve, primitives, projection, full baseline."""

from .core import (
    PlannerError,
    PlannerOptions,
    SolvedPlan,
    compare_methods,
    plan_full,
    plan_source,
    project_plan,
    to_step_plan,
)


__all__ = [


    "PlannerError",
    "PlannerOptions",
    "SolvedPlan",
    "compare_methods",
    "plan_full",
    "plan_source",

    "project_plan",
    "to_step_plan",
]
