"""Start-up work of a planner: the source library solved ahead of time and every NLP that a
projection uses built and run once, so that no request pays for either.

The NLPs are built per problem structure (truss/phase_solve.py keeps them for the process);
a projection uses the structures of its source's knots, and IPOPT's first solve on a new
instance costs more than the next ones.  Projecting the source once a few millimetres each
way, outside any plan cache, does both.  What it cost is reported as start-up cost, never as
a request's.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from .core import PlannerOptions, SolvedPlan, project_plan

#: [m] height offsets of the warm-up projections (one below and one above the source)
WARMUP_OFFSETS = (-0.005, 0.005)


@dataclass(frozen=True)
class WarmupReport:
    """Warm-up projections run at start-up: target heights [m], their objective evaluations
    and feasibility, and the wall time of all of them [s]."""

    heights: tuple[float, ...]
    objective_evaluations: int
    feasible: tuple[bool, ...]
    time_s: float


def warm_up(source: SolvedPlan, options: PlannerOptions | None = None) -> WarmupReport:
    """Project ``source`` to each height of WARMUP_OFFSETS (plans discarded)."""
    t0 = time.perf_counter()
    heights = tuple(round(source.height + d, 6) for d in WARMUP_OFFSETS if source.height + d > 0)
    plans = [project_plan(source, h, options) for h in heights]
    return WarmupReport(
        heights,
        sum(p.stats.objective_evaluations for p in plans),
        tuple(p.feasible for p in plans),
        time.perf_counter() - t0,
    )
