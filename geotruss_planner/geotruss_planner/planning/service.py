"""The plan_step service core (ROS-free): request validation, plan cache, synthesis.

A request names a target height and optionally a source height and options.  Source plans are
solved once per (source height, parameters) and kept; target plans are cached by
(source, target, parameters).  Validation happens before any solve, so a bad request is
answered at once with a message naming the valid range.
"""

from __future__ import annotations

import hashlib
import json
import math
import threading
import time
from dataclasses import asdict, dataclass, replace

from geotruss_core.step_plan import StepPlan
from geotruss_core.truss.contact import GEOMETRIC_HEIGHT_LIMIT

from .core import (
    RECOMPUTE_POLICIES,
    PlannerError,
    PlannerOptions,
    SolvedPlan,
    needs_alternates,
    plan_full,
    plan_source,
    project_plan,
    to_step_plan,
    with_alternates,
)

FORCE_LIMIT_RANGE = (1.0, 1000.0)  # N
FRICTION_RANGE = (0.05, 3.0)


@dataclass(frozen=True)
class PlanRequest:
    """A validated plan request.  Heights in m; 0 for source/force/friction = configured value."""

    target_height: float
    source_height: float = 0.0
    compare_full: bool = False
    recompute_policy: str = "auto"
    member_force_limit: float = 0.0
    friction: float = 0.0


def _in_range(name: str, v: float, lo: float, hi: float, unit: str) -> float:
    if not isinstance(v, int | float) or not math.isfinite(v) or not lo <= v <= hi:
        raise PlannerError(f"{name} must be finite and in [{lo:g}, {hi:g}] {unit}, got {v!r}")
    return float(v)


def validate_request(
    req: PlanRequest, default_source: float, max_height: float, base: PlannerOptions
) -> tuple[float, float, PlannerOptions]:
    """(source height, target height, options) for a request, or PlannerError naming the range."""
    lo = 0.01
    t = req.target_height
    if not isinstance(t, int | float) or not math.isfinite(t) or not lo <= t <= max_height:
        raise PlannerError(
            f"target_height must be finite and in [{lo}, {max_height:.3f}] m (the planner's "
            f"feasibility boundary), got {t!r}"
        )
    s = default_source if req.source_height == 0 else req.source_height
    s = _in_range("source_height", s, lo, max_height, "m (0 = configured source)")
    policy = req.recompute_policy or "auto"
    if policy not in RECOMPUTE_POLICIES:
        raise PlannerError(
            f"recompute_policy must be one of {RECOMPUTE_POLICIES} or '', got {policy!r}"
        )
    opt = replace(base, recompute_policy=policy)
    if req.member_force_limit != 0:
        fl = _in_range("member_force_limit", req.member_force_limit, *FORCE_LIMIT_RANGE,
                       "N (0 = configured)")  # fmt: skip
        opt = replace(opt, force_limit=fl)
    if req.friction != 0:
        opt = replace(opt, friction=_in_range("friction", req.friction, *FRICTION_RANGE,
                                              "(0 = configured)"))  # fmt: skip
    return s, float(t), opt


def _key(*parts: object) -> str:
    text = json.dumps([asdict(p) if isinstance(p, PlannerOptions) else p for p in parts],
                      sort_keys=True, default=str)  # fmt: skip
    return hashlib.sha1(text.encode()).hexdigest()[:16]


class PlanCache:
    """Thread-safe cache of source plans and step plans keyed by heights and parameters."""

    def __init__(self, max_entries: int = 64) -> None:
        self._sources: dict[str, SolvedPlan] = {}
        self._plans: dict[str, StepPlan] = {}
        self._max = max_entries
        self.lock = threading.Lock()  # held while solving: CasADi solvers are not re-entrant

    @staticmethod
    def _source_key(height: float, opt: PlannerOptions) -> str:
        return _key("source", round(height, 6), replace(opt, recompute_policy="auto"))

    def source(self, height: float, opt: PlannerOptions) -> SolvedPlan:
        """The source plan at ``height`` (solved on first use)."""
        k = self._source_key(height, opt)
        if k not in self._sources:
            self._sources[k] = plan_source(height, opt)
        return self._sources[k]

    def source_for(self, height: float, opt: PlannerOptions, target: float) -> SolvedPlan:
        """The source plan at ``height`` for a projection to ``target``: with its alternates
        (solved on first need, then kept) when ``target`` is across the rear-recovery switch."""
        plan = self.source(height, opt)
        if needs_alternates(plan, target):
            plan = self._sources[self._source_key(height, opt)] = with_alternates(plan)
        return plan

    def get(self, key: str) -> StepPlan | None:
        return self._plans.get(key)

    def put(self, key: str, plan: StepPlan) -> None:
        if len(self._plans) >= self._max:
            self._plans.pop(next(iter(self._plans)))
        self._plans[key] = plan


@dataclass(frozen=True)
class PlanResult:
    """Outcome of plan_step: success, message, the plan (None on failure), time [s], cached."""

    success: bool
    message: str
    plan: StepPlan | None
    time_s: float
    cached: bool


def plan_step(
    req: PlanRequest, cache: PlanCache, *, default_source: float,
    max_height: float = GEOMETRIC_HEIGHT_LIMIT, base: PlannerOptions | None = None,
) -> PlanResult:  # fmt: skip
    """Serve one request: validate, look up the cache, else project (and optionally run Full)."""
    t0 = time.perf_counter()
    try:
        src_h, tgt_h, opt = validate_request(
            req, default_source, max_height, base or PlannerOptions()
        )
    except PlannerError as err:
        return PlanResult(False, str(err), None, time.perf_counter() - t0, False)
    key = _key("plan", round(src_h, 6), round(tgt_h, 6), opt, req.compare_full)
    with cache.lock:
        hit = cache.get(key)
        if hit is not None:
            return PlanResult(True, "cached plan", hit, time.perf_counter() - t0, True)
        try:
            source = cache.source_for(src_h, opt, tgt_h)
            if not source.feasible:
                bad = next(p for p in source.phases if not p.feasible)
                return PlanResult(False, f"source plan at {src_h:.3f} m is infeasible: "
                                  f"{bad.name}: {bad.failure()}", None,
                                  time.perf_counter() - t0, False)  # fmt: skip
            target = source if abs(tgt_h - src_h) < 1e-9 else project_plan(source, tgt_h, opt)
            full = plan_full(tgt_h, opt) if req.compare_full else None
        except PlannerError as err:
            return PlanResult(False, str(err), None, time.perf_counter() - t0, False)
        plan = to_step_plan(target, src_h, full, cache_key=key)
        if not target.feasible:
            bad = next(p for p in target.phases if not p.feasible)
            return PlanResult(False, f"no feasible plan at {tgt_h:.3f} m: {bad.name} "
                              f"({bad.method}): {bad.failure()}", plan,
                              time.perf_counter() - t0, False)  # fmt: skip
        cache.put(key, plan)
    rec = [p.name for p in target.phases if p.method == "recomputed"]
    msg = (f"plan {src_h:.3f} -> {tgt_h:.3f} m: "
           + (f"recomputed {', '.join(rec)}" if rec else "all phases projected"))  # fmt: skip
    return PlanResult(True, msg, plan, time.perf_counter() - t0, False)
