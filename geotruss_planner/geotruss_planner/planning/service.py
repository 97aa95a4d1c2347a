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
from dataclasses import asdict, dataclass, field, replace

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
        fl = _in_range(
            "member_force_limit", req.member_force_limit, *FORCE_LIMIT_RANGE, "N (0 = configured)"
        )
        opt = replace(opt, force_limit=fl)
    if req.friction != 0:
        opt = replace(
            opt, friction=_in_range("friction", req.friction, *FRICTION_RANGE, "(0 = configured)")
        )
    return s, float(t), opt


def _key(*parts: object) -> str:
    text = json.dumps(
        [asdict(p) if isinstance(p, PlannerOptions) else p for p in parts],
        sort_keys=True,
        default=str,
    )
    return hashlib.sha1(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class SolveCost:
    """Solver cost of some solves: IPOPT objective evaluations and wall time [s]."""

    objective_evaluations: int = 0
    time_s: float = 0.0

    def __add__(self, other: SolveCost) -> SolveCost:
        return SolveCost(
            self.objective_evaluations + other.objective_evaluations, self.time_s + other.time_s
        )


@dataclass
class _Library:
    """A source library: the source plan at one height (with its alternates once solved), what
    it cost, and how many transfers it has served."""

    plan: SolvedPlan
    source_cost: SolveCost
    alternates_cost: SolveCost = field(default_factory=SolveCost)
    uses: int = 0

    @property
    def cost(self) -> SolveCost:
        return self.source_cost + self.alternates_cost


@dataclass(frozen=True)
class LibraryUse:
    """The source library a request projected from.

    paid: what this request solved of it itself ("source", "alternates"), with its cost
    ``paid_cost`` (part of the request's own cost).  ahead: the library's cost solved before
    this request (ahead of time or by earlier requests), not paid by it; ``uses``: transfers
    served by the library so far, this one included; ``amortised``: ahead / uses."""

    plan: SolvedPlan
    paid: tuple[str, ...]
    paid_cost: SolveCost
    ahead: SolveCost
    uses: int

    @property
    def amortised(self) -> SolveCost:
        n = max(self.uses, 1)
        return SolveCost(round(self.ahead.objective_evaluations / n), self.ahead.time_s / n)


def _cost_of_source(plan: SolvedPlan) -> SolveCost:
    return SolveCost(plan.stats.objective_evaluations, plan.time_s)


class PlanCache:
    """Thread-safe cache of source libraries and step plans keyed by heights and parameters."""

    def __init__(self, max_entries: int = 64) -> None:
        self._libraries: dict[str, _Library] = {}
        self._plans: dict[str, StepPlan] = {}
        self._max = max_entries
        self.lock = threading.Lock()  # held while solving: CasADi solvers are not re-entrant

    @staticmethod
    def _source_key(height: float, opt: PlannerOptions) -> str:
        return _key("source", round(height, 6), replace(opt, recompute_policy="auto"))

    def _library(self, height: float, opt: PlannerOptions) -> tuple[_Library, tuple[str, ...]]:
        k = self._source_key(height, opt)
        if k in self._libraries:
            return self._libraries[k], ()
        plan = plan_source(height, opt)
        lib = self._libraries[k] = _Library(plan, _cost_of_source(plan))
        return lib, ("source",)

    def _add_alternates(self, lib: _Library) -> SolveCost:
        before = lib.plan.time_s
        lib.plan = with_alternates(lib.plan)
        lib.alternates_cost = SolveCost(
            lib.plan.alternate_stats.objective_evaluations, lib.plan.time_s - before
        )
        return lib.alternates_cost

    def adopt(self, plan: SolvedPlan) -> None:
        """Keep a source plan solved elsewhere, ahead of the requests, as the library at its
        height and options (its cost, alternates included, is then the library's)."""
        lib = _Library(plan, SolveCost(plan.stats.objective_evaluations, plan.time_s))
        if plan.alternates:
            alt = sum(ph.stats.time_s for ph in plan.alternates)
            lib.source_cost = SolveCost(plan.stats.objective_evaluations, plan.time_s - alt)
            lib.alternates_cost = SolveCost(plan.alternate_stats.objective_evaluations, alt)
        self._libraries[self._source_key(plan.height, plan.options)] = lib

    def source(self, height: float, opt: PlannerOptions) -> SolvedPlan:
        """The source plan at ``height`` (solved on first use)."""
        return self._library(height, opt)[0].plan

    def prepare(self, height: float, opt: PlannerOptions) -> SolvedPlan:
        """Solve the library at ``height`` ahead of time: the source plan and, when feasible,
        its alternates (both rear-recovery outcomes).  Requests that use it later do not pay
        for it; they report it as the library's amortised cost."""
        lib, _ = self._library(height, opt)
        if lib.plan.feasible and not lib.plan.alternates:
            self._add_alternates(lib)
        return lib.plan

    def use(self, height: float, opt: PlannerOptions, target: float) -> LibraryUse:
        """The source library at ``height`` for one transfer to ``target``: what this request
        solves of it (the source on first use, the alternates on first need across the
        rear-recovery switch) is its own cost; the rest was solved ahead."""
        lib, paid = self._library(height, opt)
        paid_cost = lib.source_cost if paid else SolveCost()
        ahead = SolveCost() if paid else lib.cost
        if needs_alternates(lib.plan, target):
            paid_cost = paid_cost + self._add_alternates(lib)
            paid = (*paid, "alternates")
        lib.uses += 1
        return LibraryUse(lib.plan, paid, paid_cost, ahead, lib.uses)

    def source_for(self, height: float, opt: PlannerOptions, target: float) -> SolvedPlan:
        """The source plan at ``height`` for a projection to ``target``: with its alternates
        (solved on first need, then kept) when ``target`` is across the rear-recovery switch."""
        return self.use(height, opt, target).plan

    def get(self, key: str) -> StepPlan | None:
        return self._plans.get(key)

    def put(self, key: str, plan: StepPlan) -> None:
        if len(self._plans) >= self._max:
            self._plans.pop(next(iter(self._plans)))
        self._plans[key] = plan


@dataclass(frozen=True)
class RequestCost:
    """What one plan_step request paid, and the library cost it did not pay.

    request: every solve of this request: the projection (failed attempts, recomputed phases
    and widened recomputations included) plus any part of the source library it had to solve
    itself (``paid``: "source", "alternates").  Full's cost (compare_full) is not in it.
    library: the source library's cost solved before this request (ahead of time at the node's
    start, or by earlier requests), shared by ``library_uses`` transfers; ``amortised`` is
    library / library_uses.  time_s: the request's wall time, validation to answer."""

    request: SolveCost = field(default_factory=SolveCost)
    paid: tuple[str, ...] = ()
    library: SolveCost = field(default_factory=SolveCost)
    library_uses: int = 0
    amortised: SolveCost = field(default_factory=SolveCost)


@dataclass(frozen=True)
class PlanResult:
    """Outcome of plan_step: success, message, the plan (None on failure), time [s], cached,
    and what the request paid (:class:`RequestCost`)."""

    success: bool
    message: str
    plan: StepPlan | None
    time_s: float
    cached: bool
    cost: RequestCost = field(default_factory=RequestCost)


def _request_cost(use: LibraryUse, target: SolvedPlan | None) -> RequestCost:
    own = SolveCost()
    if target is not None and target is not use.plan:
        own = SolveCost(target.stats.objective_evaluations, target.time_s)
    return RequestCost(own + use.paid_cost, use.paid, use.ahead, use.uses, use.amortised)


def plan_step(
    req: PlanRequest,
    cache: PlanCache,
    *,
    default_source: float,
    max_height: float = GEOMETRIC_HEIGHT_LIMIT,
    base: PlannerOptions | None = None,
) -> PlanResult:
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
            use = cache.use(src_h, opt, tgt_h)
            source = use.plan
            if not source.feasible:
                bad = next(p for p in source.phases if not p.feasible)
                return PlanResult(
                    False,
                    f"source plan at {src_h:.3f} m is infeasible: {bad.name}: {bad.failure()}",
                    None,
                    time.perf_counter() - t0,
                    False,
                    _request_cost(use, None),
                )
            target = source if abs(tgt_h - src_h) < 1e-9 else project_plan(source, tgt_h, opt)
            full = plan_full(tgt_h, opt) if req.compare_full else None
        except PlannerError as err:
            return PlanResult(False, str(err), None, time.perf_counter() - t0, False)
        cost = _request_cost(use, target)
        plan = to_step_plan(target, src_h, full, cache_key=key)
        if not target.feasible:
            bad = next(p for p in target.phases if not p.feasible)
            return PlanResult(
                False,
                f"no feasible plan at {tgt_h:.3f} m: {bad.name} ({bad.method}): {bad.failure()}",
                plan,
                time.perf_counter() - t0,
                False,
                cost,
            )
        cache.put(key, plan)
    rec = [p.name for p in target.phases if p.method == "recomputed"]
    msg = f"plan {src_h:.3f} -> {tgt_h:.3f} m: " + (
        f"recomputed {', '.join(rec)}" if rec else "all phases projected"
    )
    if cost.paid:
        msg += f" (this request also solved the source library's {' and '.join(cost.paid)})"
    return PlanResult(True, msg, plan, time.perf_counter() - t0, False, cost)
