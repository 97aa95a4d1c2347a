"""``geotruss-feasibility``: support-phase feasibility analysis (paper Section 4.1).

For each step height H it solves the semantic sequence P1-P4 + restoration with
:func:`~geotruss_planner.planning.core.plan_source` and evaluates the five support-phase
configurations of the step (:mod:`.configurations`): alpha* for the wheel-only, shape-only and
contact-augmented inputs (:func:`~geotruss_core.truss.tasks.task_achievement`), beta*
(:func:`~geotruss_core.truss.statics.load_multiplier`), stroke reserve, rank R, closure residual
and membership of M_{sigma,H} (with the failed condition when not a member).  It prints our mean
alpha* per phase and input mode and finds by bisection two heights (:data:`CRITERIA`):

* the highest step at which all five support configurations are in their morphology sets,
  ``max_feasible_height``: the paper's criterion (sampled support configurations);
* the highest step at which every knot of the planned sequence is in its morphology set,
  ``max_plannable_height``: a connected, executable traversal, which is stricter.

The paper's numbers are not part of the analysis: ``--paper FILE`` reads them from a data file
(``docs/paper/paper_results.json``) and shows them beside ours.

Modules, in the order they build on each other: :mod:`.support_solve` (the wall and TOP support
solves), :mod:`.plan_check`, :mod:`.configurations`, :mod:`.height` (one height of the sweep),
:mod:`.bisection`, :mod:`.report` (the JSON document), :mod:`.sweep` (the run, optionally over
worker processes), :mod:`.text_report` and :mod:`.cli`.

Exit codes: 0 every requested height has a feasible plan and five support configurations in
their morphology sets; 1 some height or configuration is infeasible (reported, not crashed on);
2 bad input (the message names the valid range).
"""

from __future__ import annotations

from .bisection import (
    CRITERIA,
    NON_MONOTONE_NOTE,
    Bisection,
    Probe,
    bisect_max_height,
    bisect_max_support_height,
)
from .cli import build_parser, height_arg, jobs_arg, main
from .configurations import (
    CONFIG_SOURCES,
    MODES,
    PHASE_ORDER,
    PhaseEvaluation,
    evaluate_configuration,
    failed_evaluation,
    support_configurations,
)
from .height import HeightResult, evaluate_height
from .plan_check import PlanCheck, check_plan, plan_check_at
from .report import Report, build_table, claims, summary
from .support_solve import (
    LOAD_MARGIN_LADDER,
    SupportSolve,
    solve_top_configuration,
    solve_wall_configuration,
)
from .sweep import DEFAULT_BISECT_RANGE, DEFAULT_HEIGHTS, DEFAULT_TOL, available_cores, run
from .text_report import format_report

__all__ = [
    "CONFIG_SOURCES",
    "CRITERIA",
    "DEFAULT_BISECT_RANGE",
    "DEFAULT_HEIGHTS",
    "DEFAULT_TOL",
    "LOAD_MARGIN_LADDER",
    "MODES",
    "NON_MONOTONE_NOTE",
    "PHASE_ORDER",
    "Bisection",
    "HeightResult",
    "PhaseEvaluation",
    "PlanCheck",
    "Probe",
    "Report",
    "SupportSolve",
    "available_cores",
    "bisect_max_height",
    "bisect_max_support_height",
    "build_parser",
    "build_table",
    "check_plan",
    "claims",
    "evaluate_configuration",
    "evaluate_height",
    "failed_evaluation",
    "format_report",
    "height_arg",
    "jobs_arg",
    "main",
    "plan_check_at",
    "run",
    "solve_top_configuration",
    "solve_wall_configuration",
    "summary",
    "support_configurations",
]
