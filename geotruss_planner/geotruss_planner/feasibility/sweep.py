"""The feasibility run: the height sweep (optionally over worker processes), then the two
bisections sharing its plan checks."""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor

from geotruss_core.truss.contact import GEOMETRIC_HEIGHT_LIMIT, check_height
from geotruss_core.truss.geometry import DEFAULT_PARAMS, TrussModelError, TrussParams

from ..paper_reference import FeasibilityReference
from ..planning.core import PlannerOptions
from .bisection import bisect_max_height, bisect_max_support_height, check_bisection_range
from .height import HeightResult, evaluate_height
from .plan_check import PlanCheck
from .progress import Progress, quiet
from .report import Report

#: Default sweep heights [m]: the five tested heights of the paper's support-phase analysis.
DEFAULT_HEIGHTS: tuple[float, ...] = (0.10, 0.15, 0.20, 0.25, 0.46)
DEFAULT_BISECT_RANGE: tuple[float, float] = (0.10, GEOMETRIC_HEIGHT_LIMIT)
DEFAULT_TOL = 0.005  # m, width of the final bisection bracket


def available_cores() -> int:
    """CPU cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def sweep(
    hs: Sequence[float],
    options: PlannerOptions,
    params: TrussParams,
    progress: Progress,
    jobs: int,
) -> list[HeightResult]:
    """evaluate_height for every height, in ``jobs`` worker processes when jobs > 1 (each height
    is independent: its own plan_source from the nominal morphology).  Results keep the order of
    ``hs``; the slowest heights (the highest) are handed out first."""
    if jobs <= 1 or len(hs) <= 1:
        out = []
        for i, h in enumerate(hs):
            progress(f"[feasibility] height {i + 1}/{len(hs)}: H = {h:.3f} m")
            out.append(evaluate_height(h, options, params, progress))
        return out
    progress(f"[feasibility] {len(hs)} heights in {jobs} worker processes")
    order = sorted(range(len(hs)), key=lambda i: -hs[i])
    with ProcessPoolExecutor(max_workers=min(jobs, len(hs))) as pool:
        futures = {i: pool.submit(evaluate_height, hs[i], options, params, progress) for i in order}
        return [futures[i].result() for i in range(len(hs))]


def run(
    heights: Sequence[float],
    options: PlannerOptions,
    *,
    bisect: bool = True,
    bisect_range: tuple[float, float] = DEFAULT_BISECT_RANGE,
    tol: float = DEFAULT_TOL,
    params: TrussParams = DEFAULT_PARAMS,
    progress: Progress = quiet,
    jobs: int = 1,
    paper: FeasibilityReference | None = None,
) -> Report:
    """The sweep over ``heights`` and, with ``bisect``, the bisection (sharing plan checks).

    ``jobs`` > 1 runs the sweep's heights in that many worker processes (the solvers are
    single-threaded; ``progress`` must then be picklable, a module-level function); the
    bisection is sequential by nature and runs in this process.  ``paper``: the paper's numbers
    the report shows beside ours."""
    hs = tuple(check_height(h) for h in heights)
    if not (isinstance(jobs, int) and jobs >= 1):
        raise TrussModelError(f"jobs must be an integer >= 1, got {jobs!r}")
    if bisect:  # validate before the (long) sweep starts
        check_bisection_range(bisect_range[0], bisect_range[1], tol)
    t0 = time.perf_counter()
    rep = Report(options, hs, paper=paper)
    rep.results.extend(sweep(hs, options, params, progress, jobs))
    rep.sweep_time_s = time.perf_counter() - t0
    if bisect:
        lo, hi = bisect_range
        done = {round(x.height, 9): x for x in rep.results}
        progress(
            f"[bisect] highest step with every support phase in M, in "
            f"[{lo:.3f}, {hi:.3f}] m, tol {tol * 1e3:.1f} mm"
        )
        rep.bisection = bisect_max_support_height(lo, hi, tol, options, params, progress, done)
        plans: dict[float, PlanCheck] = {k: x.plan for k, x in done.items()}
        progress("[bisect] highest step with every knot of the plan in M")
        rep.plan_bisection = bisect_max_height(lo, hi, tol, options, params, progress, plans)
    rep.total_time_s = time.perf_counter() - t0
    return rep
