"""Bisection for the highest step that meets a feasibility criterion (:data:`CRITERIA`)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

from geotruss_core.truss.contact import check_height
from geotruss_core.truss.geometry import DEFAULT_PARAMS, TrussModelError, TrussParams

from ..planning.core import PlannerOptions
from .height import HeightResult, evaluate_height
from .plan_check import PlanCheck, plan_check_at
from .progress import Progress, quiet


class Probe(NamedTuple):
    """One height tried by a bisection: feasible or not, and where and why it failed."""

    height: float
    feasible: bool
    failing_phase: str | None
    failing_knot: int | None
    reason: str


#: What a bisection asks of a height (``Bisection.criterion``).
CRITERIA: dict[str, str] = {
    "support": "all five support-phase configurations in their morphology sets (the paper's "
    "Section 4.1 analysis: sampled configurations, not a connected traversal)",
    "plan": "every knot of the planned sequence P1-P4 + restoration in its morphology set "
    "(a connected, executable traversal: stricter than the paper's analysis)",
}

NON_MONOTONE_NOTE = (
    "feasibility is not guaranteed monotone in H (each height is a separate non-convex "
    "solve), so the bracket is one feasible/infeasible transition found by bisection, not a "
    "proof that every lower step is feasible or every higher one infeasible"
)


@dataclass(frozen=True)
class Bisection:
    """Bisection for the highest step that meets ``criterion`` (a key of :data:`CRITERIA`).

    max_feasible_height: the highest height found feasible (None if ``lo`` already fails);
    bracket: (last feasible, first infeasible) [m] (infeasible None: ``hi`` itself is feasible).
    steps: every height tried.  note: what the bracket means.
    """

    lo: float
    hi: float
    tol: float
    max_feasible_height: float | None
    bracket: tuple[float | None, float | None]
    steps: tuple[Probe, ...]
    note: str
    time_s: float
    criterion: str = "plan"

    def to_json(self) -> dict[str, Any]:
        r = DEFAULT_PARAMS.wheel_radius
        m = self.max_feasible_height
        return {
            "criterion": self.criterion,
            "criterion_meaning": CRITERIA[self.criterion],
            "range": [self.lo, self.hi],
            "tol": self.tol,
            "max_feasible_height": m,
            "max_feasible_height_wheel_radii": None if m is None else m / r,
            "bracket": list(self.bracket),
            "steps": [s._asdict() for s in self.steps],
            "note": self.note,
            "time_s": self.time_s,
        }


def check_bisection_range(lo: float, hi: float, tol: float) -> tuple[float, float]:
    """(lo, hi) as valid heights with lo < hi and a finite tol > 0, else TrussModelError."""
    lo, hi = check_height(lo), check_height(hi)
    if not lo < hi:
        raise TrussModelError(f"bisection range must have lo < hi, got [{lo}, {hi}] m")
    if not (math.isfinite(tol) and tol > 0):
        raise TrussModelError(f"bisection tolerance must be finite and > 0 m, got {tol!r}")
    return lo, hi


def bisect(
    lo: float,
    hi: float,
    tol: float,
    probe_at: Callable[[float], Probe],
    criterion: str,
    progress: Progress,
) -> Bisection:
    """Probe both ends, then halve the bracket until it is narrower than ``tol`` [m]."""
    lo, hi = check_bisection_range(lo, hi, tol)
    t0 = time.perf_counter()
    steps: list[Probe] = []
    n_max = max(1, math.ceil(math.log2((hi - lo) / tol)))

    def probe(h: float, label: str) -> bool:
        p = probe_at(h)
        steps.append(p)
        knot = "" if p.failing_knot is None else f" knot {p.failing_knot}"
        why = "" if p.feasible else f" ({p.failing_phase}{knot}: {p.reason[:90]})"
        verdict = "feasible" if p.feasible else "infeasible"
        progress(f"[bisect {criterion} {label}] H={h:.4f} m: {verdict}{why}")
        return p.feasible

    def done(
        best: float | None, bracket: tuple[float | None, float | None], note: str
    ) -> Bisection:
        elapsed = time.perf_counter() - t0
        return Bisection(lo, hi, tol, best, bracket, tuple(steps), note, elapsed, criterion)

    if not probe(lo, "lo"):
        note = f"the lower end {lo:.3f} m is already infeasible; " + NON_MONOTONE_NOTE
        return done(None, (None, lo), note)
    if probe(hi, "hi"):
        note = f"the upper end {hi:.3f} m is feasible (a lower bound only); " + NON_MONOTONE_NOTE
        return done(hi, (hi, None), note)
    a, b = lo, hi
    k = 0
    while b - a > tol:
        k += 1
        mid = 0.5 * (a + b)
        if probe(mid, f"{k}/{n_max}"):
            a = mid
        else:
            b = mid
    return done(a, (a, b), NON_MONOTONE_NOTE)


def bisect_max_height(
    lo: float,
    hi: float,
    tol: float,
    options: PlannerOptions,
    params: TrussParams = DEFAULT_PARAMS,
    progress: Progress = quiet,
    plans: dict[float, PlanCheck] | None = None,
) -> Bisection:
    """Highest step in [lo, hi] at which every knot of plan_source(H) is in M_{sigma,H}."""
    cache = {} if plans is None else plans

    def probe_at(h: float) -> Probe:
        c = plan_check_at(h, options, params, cache)
        return Probe(c.height, c.feasible, c.failing_phase, c.failing_knot, c.reason)

    return bisect(lo, hi, tol, probe_at, "plan", progress)


def bisect_max_support_height(
    lo: float,
    hi: float,
    tol: float,
    options: PlannerOptions,
    params: TrussParams = DEFAULT_PARAMS,
    progress: Progress = quiet,
    results: dict[float, HeightResult] | None = None,
) -> Bisection:
    """Highest step in [lo, hi] at which all five support-phase configurations are in their
    morphology sets (the paper's criterion).  ``results`` caches evaluate_height per height;
    their plan checks also feed :func:`bisect_max_height`."""
    cache = {} if results is None else results

    def probe_at(h: float) -> Probe:
        key = round(check_height(h), 9)
        if key not in cache:
            cache[key] = evaluate_height(key, options, params)
        bad = [c for c in cache[key].configurations if not c.in_morphology_set]
        if not bad:
            return Probe(key, True, None, None, "")
        return Probe(key, False, bad[0].phase.name, None, bad[0].reason)

    return bisect(lo, hi, tol, probe_at, "support", progress)
