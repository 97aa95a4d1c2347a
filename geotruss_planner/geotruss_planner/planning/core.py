"""Source solve, primitive extraction, physics projection and the full-recomputation baseline.

* :func:`plan_source` solves the semantic sequence at H0 (eq. source_solve): knot after knot,
  each from the previous one (continuation), cold IPOPT.  Its endpoints give B^0
  (eq. primitive_extract).
* :func:`project_plan` adapts a source plan to H (eq. projection): every knot is re-solved with
  the source knot as reference and warm start (primal and dual), the targets at H enforced to
  eps_y.  Each projected knot is tested against M_{sigma,H}; a phase with a failing knot is
  recomputed at H with the source formulation, starting from the previous endpoint (and so is
  a phase whose outcome at H is another knot sequence, and the restoration after a recomputed
  rear recovery).
* :func:`plan_full` is the baseline: the source procedure run at H from the nominal morphology,
  with the same solver, tolerances and membership tests.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from geotruss_core.step_plan import Configuration, PhasePlan, PlanStats, StepPlan
from geotruss_core.truss.contact import ContactPhase, Step, Surface, check_height
from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    N_COORDS,
    N_MEMBERS,
    N_WHEELS,
    WHEEL_NODES,
    FloatArray,
    TrussModelError,
    TrussParams,
)
from geotruss_core.truss.morphology import MembershipResult, check_membership
from geotruss_core.truss.outcomes import (
    HIGH_STEP_HEIGHT,
    PHASES,
    KnotSpec,
    is_high_step,
    knot_surfaces_of_phase,
    phase_knots,
    phase_segments,
    start_nodes,
)
from geotruss_core.truss.phase_solve import (
    BARRIER_STRATEGIES,
    BETA_REQUIRED,
    ConfigProblem,
    ConfigSolution,
    SolveStats,
    accepts_warm_start,
    solve_configuration,
    target_value,
    wheel_normals,
)

RECOMPUTE_POLICIES = ("auto", "never", "always")
RESTORATION = len(PHASES) - 1  # index of the restoration phase (after the four primitives)
REAR_RECOVERY = RESTORATION - 1  # index of P4, the phase whose outcome depends on the height


class PlannerError(TrussModelError):
    """Root of planner errors (bad request, no feasible plan)."""


@dataclass(frozen=True)
class PlannerOptions:
    """Planner settings (YAML ``planner`` node parameters).

    eps_y: target tolerance of the projection [m]; w_y, lam, mu_q: source-solve weights;
    proj_wq, proj_lam: projection weights on (q - q^0) and (l - l^0); recompute_policy: "auto"
    (recompute failing phases), "never", "always" (recompute every phase: the full method);
    force_limit [N]; friction [-]; wall_x [m]; trust_radius [m]: no node moves further than
    this between two consecutive knots (a trust region about the previous knot; the real truss
    moves members at 6.5 mm/s, so a long jump between knots would be a long unplanned motion;
    0.12 m: with the step corner kept, 0.24 m let the 0.195 m source fail in P3 at s = 0.60 from
    the -0.21 m stance).
    continuation_barrier: IPOPT's barrier strategy in the knot-after-knot solves of the source
    and of Full, "monotone" or "adaptive" (the projection's warm starts always use the adaptive
    one; this option lets the baseline use it too).
    continuation_warm: each knot of a knot-after-knot solve (the source formulation) whose NLP
    has the previous knot's shape (same support and constraints) first tries IPOPT's warm-start
    instance from the previous knot's primal and dual values, with the projection's barrier,
    bound pushes and tolerances; on failure the knot falls back to the near-start and cold
    solves (and their bisection), every attempt counted.  Off for the source library and the
    paper-style Full; on for "Full at its best" (:func:`plan_full_best`).
    """

    eps_y: float = 1e-3
    w_y: float = 1.0e4
    lam: float = 1.0
    mu_q: float = 1.0e-2
    proj_wq: float = 1.0
    proj_lam: float = 1.0
    recompute_policy: str = "auto"
    force_limit: float = DEFAULT_PARAMS.member_force_max
    friction: float = DEFAULT_PARAMS.friction
    wall_x: float = 0.0
    trust_radius: float = 0.12
    #: [m] the centre of mass stays this far inside a three-wheel support on the ground or the
    #: top (SUPPORT_DISTANCE, from the sim; lower it only knowing that the sim rocked at 1.7 cm)
    support_distance: float = 0.035
    continuation_barrier: str = "monotone"
    continuation_warm: bool = False
    #: [rad] largest turn of a rolling axle from one knot to the next (ConfigProblem.axle_yaw_step;
    #: inf = no bound, the planner's setting)
    axle_yaw_step: float = float("inf")

    def __post_init__(self) -> None:
        for name in (
            "eps_y",
            "w_y",
            "lam",
            "mu_q",
            "proj_wq",
            "proj_lam",
            "force_limit",
            "trust_radius",
        ):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise PlannerError(f"planner option {name} must be finite and > 0, got {v!r}")
        if not (np.isfinite(self.support_distance) and 0 <= self.support_distance <= 0.2):
            raise PlannerError(
                f"support_distance must be in [0, 0.2] m, got {self.support_distance!r}"
            )
        if not (np.isfinite(self.friction) and 0 < self.friction <= 3):
            raise PlannerError(f"friction must be in (0, 3], got {self.friction!r}")
        if self.continuation_barrier not in BARRIER_STRATEGIES:
            raise PlannerError(
                f"continuation_barrier must be one of {BARRIER_STRATEGIES}, "
                f"got {self.continuation_barrier!r}"
            )
        if self.recompute_policy not in RECOMPUTE_POLICIES:
            raise PlannerError(
                f"recompute_policy must be one of {RECOMPUTE_POLICIES}, "
                f"got {self.recompute_policy!r}"
            )
        if not self.axle_yaw_step > 0:
            raise PlannerError(
                f"axle_yaw_step must be > 0 rad (inf: off), got {self.axle_yaw_step!r}"
            )
        if not np.isfinite(self.wall_x):
            raise PlannerError(f"wall_x must be finite, got {self.wall_x!r}")


@dataclass(frozen=True)
class SolvedKnot:
    """A solved knot: its specification, the solver result and the membership test."""

    spec: KnotSpec
    solution: ConfigSolution
    membership: MembershipResult


@dataclass(frozen=True)
class SolvedPhase:
    """A solved phase: name, endpoint support phase, method, reason, knots, solver cost."""

    name: str
    contact_phase: ContactPhase
    method: str
    reason: str
    knots: tuple[SolvedKnot, ...]
    stats: SolveStats

    @property
    def endpoint(self) -> SolvedKnot:
        return self.knots[-1]

    @property
    def feasible(self) -> bool:
        return all(k.solution.success and k.membership.ok for k in self.knots)

    def knot_surfaces(self) -> tuple[tuple[int, int, int, int], ...]:
        """Support surfaces of each knot (the form of outcomes.knot_surfaces_of_phase)."""
        return tuple(tuple(int(v) for v in k.spec.surfaces) for k in self.knots)  # type: ignore[misc]

    def failure(self) -> str:
        """First failing knot and why, '' when feasible."""
        for k in self.knots:
            if not k.solution.success:
                return f"knot s={k.spec.s:.2f}: solver {k.solution.message}"
            if not k.membership.ok:
                return f"knot s={k.spec.s:.2f}: {k.membership.summary()}"
        return ""


@dataclass(frozen=True)
class SolvedPlan:
    """A solved semantic sequence at one height, with its solver cost and wall time."""

    height: float
    options: PlannerOptions
    start: FloatArray  # (9, 3) m
    phases: tuple[SolvedPhase, ...]
    stats: SolveStats
    time_s: float
    params: TrussParams = field(default=DEFAULT_PARAMS, repr=False)
    #: a source plan's P4 and restoration solved with the other rear-recovery outcome at the
    #: same height, from the same P3 endpoint (:func:`with_alternates`), so that a target
    #: on the other side of HIGH_STEP_HEIGHT has a P4 to project; their cost is not in ``stats``
    alternates: tuple[SolvedPhase, ...] = ()

    @property
    def feasible(self) -> bool:
        return all(p.feasible for p in self.phases)

    @property
    def alternate_stats(self) -> SolveStats:
        """Solver cost of the alternates (part of the source solve, done once)."""
        out = SolveStats()
        for ph in self.alternates:
            out = out + ph.stats
        return out

    def primitives(self) -> FloatArray:
        """B = [b_1 .. b_4] (21, 4) m, b_k = l_k - l_{k-1}, l_0 = l_nom (eq. primitive_extract)."""
        ends = [self.phases[k].endpoint.solution.lengths for k in range(4)]
        prev = [nominal_lengths_at(self.start)] + ends[:3]
        return np.column_stack([e - p for e, p in zip(ends, prev, strict=True)])


def nominal_lengths_at(nodes: FloatArray) -> FloatArray:
    from geotruss_core.truss.kinematics import member_lengths

    return member_lengths(nodes)


def _fixed_y(prev: FloatArray, surfaces: tuple[Surface, ...]) -> FloatArray:
    """Lateral position each supporting wheel keeps from the previous configuration."""
    y = np.full(N_WHEELS, np.nan)
    for w in range(N_WHEELS):
        if surfaces[w] != Surface.NONE:
            y[w] = prev[WHEEL_NODES[w], 1]
    return y


def _check(
    sol: ConfigSolution, spec: KnotSpec, step: Step, opt: PlannerOptions, params: TrussParams
) -> MembershipResult:
    return check_membership(
        sol.nodes,
        sol.lengths,
        spec.surfaces,
        step,
        params,
        force_limit=opt.force_limit,
        friction=opt.friction,
    )


#: Support margin: every supporting wheel carries at least this fraction of the weight in the
#: planned equilibrium (the sim tipped over the diagonal of a three-wheel support without it).
SUPPORT_MARGIN = 0.08


#: Support margin as a distance: on a three-wheel support on the ground or the top the centre
#: of mass stays this far inside every edge of the support triangle.  The sim's 0.10 m climb
#: passes with 3.5-3.9 cm at RL's lift; at 0.195 m the load margin alone left 1.7 cm, and the
#: sim rocked onto RL and off FL at RL's lift-off.  PlannerOptions.support_distance.
SUPPORT_DISTANCE = PlannerOptions.support_distance
#: Gap between a ground wheel's rim and the wall in every planned knot (see
#: ConfigProblem.wall_gap): the rolling plans put FL and RL on the wall face at 0.10 m in the sim.
GROUND_WALL_GAP = 0.01


def _min_normal(params: TrussParams) -> float:
    return SUPPORT_MARGIN * params.total_mass * params.gravity


def _planning_margins(params: TrussParams, opt: PlannerOptions) -> dict[str, Any]:
    """The ConfigProblem fields every planned knot shares, source solve and projection alike:
    rolling without lateral slip and the support, centre-of-mass and wall margins."""
    return {
        "min_normal": _min_normal(params),
        "com_margin": opt.support_distance,
        "rolling": True,
        "wall_gap": GROUND_WALL_GAP,
        "axle_yaw_step": opt.axle_yaw_step,
    }


def _load_cap(spec: KnotSpec, params: TrussParams) -> FloatArray | None:
    """Normal-force caps [N] of a weight-shift knot (None when no wheel is being unloaded):
    ``spec.unload`` and ``spec.load_fractions`` together, the smaller cap where both name a
    wheel."""
    pairs = ([spec.unload] if spec.unload is not None else []) + list(spec.load_fractions)
    if not pairs:
        return None
    caps = np.full(N_WHEELS, np.inf)
    for wheel, frac in pairs:
        caps[wheel] = min(caps[wheel], frac * BETA_REQUIRED * params.total_mass * params.gravity)
    return caps


def _source_problem(
    spec: KnotSpec,
    prev: ConfigSolution | None,
    prev_nodes: FloatArray,
    l_start: FloatArray,
    l_nom: FloatArray,
    height: float,
    opt: PlannerOptions,
    params: TrussParams,
    anchor: FloatArray | None = None,
) -> ConfigProblem:
    """eq. source_solve for one knot: targets y*(H), l_ref = l_nom (or the restoration blend)."""
    if spec.length_blend is None:
        l_ref, lam = l_nom, opt.lam
    else:
        b = spec.length_blend
        l_ref, lam = (1 - b) * l_start + b * l_nom, 1.0e3 * opt.lam
    return ConfigProblem(
        surfaces=spec.surfaces,
        targets=spec.targets,
        height=height,
        wall_x=opt.wall_x,
        q_ref=prev_nodes.reshape(-1),
        l_ref=l_ref,
        fixed_y=_fixed_y(prev_nodes, spec.surfaces),
        eps_y=opt.eps_y,
        w_y=opt.w_y,
        lam=lam,
        mu_q=opt.mu_q,
        force_limit=opt.force_limit,
        friction=opt.friction,
        load_cap=_load_cap(spec, params),
        **_planning_margins(params, opt),
        q_anchor=(prev_nodes if anchor is None else anchor).reshape(-1),
        trust_radius=opt.trust_radius,
    )


def _half_step(
    spec: KnotSpec, cur: ConfigSolution | None, cur_nodes: FloatArray, params: TrussParams
) -> KnotSpec:
    """The knot half-way from the current configuration to ``spec``: every point target at the
    mid-point of its current and its target value, and every load cap at the mid-point of the
    wheel's current load and its cap (a weight shift is continued in load as a motion is in
    space; a cap the wheel already meets stays as it is)."""
    targets = tuple(
        replace(t, value=0.5 * (t.value + target_value(cur_nodes, t, params))) for t in spec.targets
    )
    if cur is None or (spec.unload is None and not spec.load_fractions):
        return replace(spec, targets=targets)
    try:
        load = wheel_normals(cur, spec.surfaces) / (
            BETA_REQUIRED * params.total_mass * params.gravity
        )
    except TrussModelError:  # the current solution has another support: no load to start from
        return replace(spec, targets=targets)

    def mid(wheel: int, frac: float) -> tuple[int, float]:
        now = float(load[wheel])
        return (wheel, 0.5 * (frac + now)) if np.isfinite(now) and now > frac else (wheel, frac)

    return replace(
        spec,
        targets=targets,
        unload=None if spec.unload is None else mid(*spec.unload),
        load_fractions=tuple(mid(w, f) for w, f in spec.load_fractions),
    )


MAX_BISECTIONS = 3  # adaptive continuation depth: up to 2**3 sub-steps between two knots


def _solve_continued(
    spec: KnotSpec,
    cur: ConfigSolution | None,
    cur_nodes: FloatArray,
    l_start: FloatArray,
    l_nom: FloatArray,
    height: float,
    opt: PlannerOptions,
    params: TrussParams,
    depth: int = 0,
    anchor: FloatArray | None = None,
) -> tuple[ConfigSolution, SolveStats]:
    """Solve a knot from the current configuration; if IPOPT fails, bisect the step: solve the
    half-way targets first and continue from there (adaptive continuation).  The intermediate
    solves are not knots, but their cost is counted.  The trust region stays anchored at the
    previous knot (``anchor``), so the returned knot is within it whatever the sub-steps.
    With ``opt.continuation_warm`` a warm start from ``cur`` (primal and dual) comes first."""
    anchor = cur_nodes if anchor is None else anchor
    prob = _source_problem(spec, cur, cur_nodes, l_start, l_nom, height, opt, params, anchor)
    init = cur if cur is not None else (cur_nodes, nominal_lengths_at(cur_nodes))
    spent = SolveStats()
    if opt.continuation_warm and cur is not None and accepts_warm_start(prob, cur, params):
        warm = solve_configuration(prob, cur, warm=True, params=params)
        if warm.success:
            return warm, warm.stats
        spent = warm.stats
    # a start that stays near the current configuration first (continuation), then IPOPT's
    # default cold start, which explores further from it
    barrier = opt.continuation_barrier
    sol = solve_configuration(prob, init, warm=False, params=params, local=True, barrier=barrier)
    sol = replace(sol, stats=spent + sol.stats)
    if not sol.success:
        far = solve_configuration(prob, init, warm=False, params=params, barrier=barrier)
        far = replace(far, stats=sol.stats + far.stats)
        if far.success:
            return far, far.stats
        sol = far
    if sol.success or depth >= MAX_BISECTIONS or not spec.targets:
        return sol, sol.stats
    half = _half_step(spec, cur, cur_nodes, params)
    mid, st_mid = _solve_continued(
        half, cur, cur_nodes, l_start, l_nom, height, opt, params, depth + 1, anchor
    )
    if not mid.success:
        return sol, sol.stats + st_mid
    fin, st_fin = _solve_continued(
        spec, mid, mid.nodes, l_start, l_nom, height, opt, params, depth + 1, anchor
    )
    return fin, sol.stats + st_mid + st_fin


def _solve_phase_source(
    k: int,
    prev: ConfigSolution | None,
    prev_nodes: FloatArray,
    l_nom: FloatArray,
    height: float,
    opt: PlannerOptions,
    params: TrussParams,
    method: str,
    reason: str,
    high_step: bool | None = None,
    stop_at_failure: bool = False,
) -> SolvedPhase:
    """Solve phase k at ``height`` with the source formulation, knot after knot (cold IPOPT);
    ``high_step`` selects the rear-recovery outcome (outcomes.is_high_step).  With
    ``stop_at_failure`` the phase ends at its first failing knot (it is then shorter than its
    sequence, and infeasible)."""
    step = Step(height, opt.wall_x)
    knots: list[SolvedKnot] = []
    stats = SolveStats()
    l_start = prev.lengths if prev is not None else nominal_lengths_at(prev_nodes)
    cur, cur_nodes = prev, prev_nodes
    failed = False
    for seg in range(phase_segments(k, height, high_step)):
        for spec in phase_knots(k, cur_nodes, height, opt.wall_x, params, seg, high_step):
            sol, st = _solve_continued(spec, cur, cur_nodes, l_start, l_nom, height, opt, params)
            stats = stats + st
            knots.append(SolvedKnot(spec, sol, _check(sol, spec, step, opt, params)))
            cur, cur_nodes = sol, sol.nodes
            failed = stop_at_failure and not (sol.success and knots[-1].membership.ok)
            if failed:
                break
        if failed:
            break
    name, cphase = PHASES[k]
    return SolvedPhase(name, cphase, method, reason, tuple(knots), stats)


def plan_source(
    height: float,
    options: PlannerOptions | None = None,
    params: TrussParams = DEFAULT_PARAMS,
    *,
    method: str = "source",
) -> SolvedPlan:
    """Solve the whole semantic sequence at ``height`` from the nominal morphology."""
    opt = options or PlannerOptions()
    h = check_height(height)
    t0 = time.perf_counter()
    start = start_nodes(opt.wall_x, params)
    l_nom = nominal_lengths_at(start)
    phases: list[SolvedPhase] = []
    prev: ConfigSolution | None = None
    prev_nodes = start
    stats = SolveStats()
    for k in range(len(PHASES)):
        ph = _solve_phase_source(k, prev, prev_nodes, l_nom, h, opt, params, method, "")
        phases.append(ph)
        stats = stats + ph.stats
        prev, prev_nodes = ph.endpoint.solution, ph.endpoint.solution.nodes
    return SolvedPlan(h, opt, start, tuple(phases), stats, time.perf_counter() - t0, params)


def with_alternates(source: SolvedPlan) -> SolvedPlan:
    """The source plan with its alternates: P4 and the restoration solved a second time from
    its P3 endpoint, with the other rear-recovery outcome (RL first below HIGH_STEP_HEIGHT, RR
    first from it on), so that the primitive library holds a P4 for targets on either side of
    the switch.  An alternate stops at its first failing knot (an infeasible one serves no
    projection).  A one-time part of the source solve, like the source itself: its cost is
    ``SolvedPlan.alternate_stats``, not in ``stats``, and its time is added to ``time_s``.
    Returns ``source`` itself when it has them already."""
    if source.alternates:
        return source
    t0 = time.perf_counter()
    opt, params, h = source.options, source.params, source.height
    l_nom = nominal_lengths_at(source.start)
    other_high = not is_high_step(h)
    why = f"the {'high' if other_high else 'low'}-step rear recovery, for projection"
    method = source.phases[REAR_RECOVERY].method
    prev = source.phases[REAR_RECOVERY - 1].endpoint.solution
    other: list[SolvedPhase] = []
    for k in (REAR_RECOVERY, RESTORATION):
        ph = _solve_phase_source(
            k,
            prev,
            prev.nodes,
            l_nom,
            h,
            opt,
            params,
            method,
            why,
            other_high,
            stop_at_failure=True,
        )
        other.append(ph)
        if not ph.feasible:
            break
        prev = ph.endpoint.solution
    return replace(source, alternates=tuple(other), time_s=source.time_s + time.perf_counter() - t0)


def crosses_outcome(source: SolvedPlan, height: float) -> bool:
    """Whether P4 at ``height`` is another knot sequence than the source's own P4 (the two
    heights lie on either side of HIGH_STEP_HEIGHT): a projection there needs the source's
    alternates (:func:`with_alternates`)."""
    own = source.phases[REAR_RECOVERY].knot_surfaces()
    return own != knot_surfaces_of_phase(REAR_RECOVERY, check_height(height))


def needs_alternates(source: SolvedPlan, height: float) -> bool:
    """Whether a projection of ``source`` to ``height`` wants :func:`with_alternates` first: the
    source is feasible, ``height`` crosses the rear-recovery switch, and they are not solved."""
    return source.feasible and not source.alternates and crosses_outcome(source, height)


def _source_sequence(source: SolvedPlan, height: float) -> tuple[tuple[SolvedPhase, ...], str]:
    """The source phases to project to ``height``: the source's own, or with P4 and the
    restoration taken from its alternates when those have the knot sequence of ``height`` and
    are feasible.  Also says why no alternate serves when the sequences differ ('' otherwise)."""
    if not crosses_outcome(source, height):
        return source.phases, ""
    if not source.alternates:
        return source.phases, "the source plan holds no other rear-recovery outcome"
    if not all(ph.feasible for ph in source.alternates):
        bad = next(ph for ph in source.alternates if not ph.feasible)
        return source.phases, (
            f"the source's other rear recovery is infeasible at "
            f"{source.height:g} m ({bad.name}: {bad.failure()})"
        )
    if source.alternates[0].knot_surfaces() != knot_surfaces_of_phase(REAR_RECOVERY, height):
        return source.phases, "the source's other rear recovery has another knot sequence too"
    return source.phases[:REAR_RECOVERY] + source.alternates, ""


def plan_full(
    height: float, options: PlannerOptions | None = None, params: TrussParams = DEFAULT_PARAMS
) -> SolvedPlan:
    """Full-recomputation baseline (paper-style): every phase solved at H from the nominal
    morphology, each knot from the previous one with the source's cold starts."""
    return plan_source(height, options, params, method="recomputed")


def full_best_options(options: PlannerOptions | None = None) -> PlannerOptions:
    """The options of "Full at its best": Primitive's solver advantages that are not a
    primitive.  Each knot warm-starts IPOPT from the previous knot (primal and dual values)
    with the projection's warm-start instance (adaptive barrier, mu_init, bound pushes) and the
    same tolerances, wherever the previous knot's NLP has its shape; its fallbacks use the
    adaptive barrier too.  No secant predictor along the knot sequence: it made Full dearer at
    the tuning height 0.075 m (2034 against 1614 evaluations)."""
    opt = options or PlannerOptions()
    return replace(opt, continuation_warm=True, continuation_barrier="adaptive")


def plan_full_best(
    height: float, options: PlannerOptions | None = None, params: TrussParams = DEFAULT_PARAMS
) -> SolvedPlan:
    """Full at its best: the Full baseline with :func:`full_best_options`."""
    return plan_source(height, full_best_options(options), params, method="recomputed")


@dataclass(frozen=True)
class _Projection:
    """What every phase of one projection shares: the source, its phase sequence at the target
    (own P4 or the alternates, :func:`_source_sequence`), the target and the options."""

    source: SolvedPlan
    src_phases: tuple[SolvedPhase, ...]
    no_alternate: str
    height: float
    step: Step
    opt: PlannerOptions
    l_nom: FloatArray

    @property
    def params(self) -> TrussParams:
        return self.source.params


@dataclass(frozen=True)
class _Attempt:
    """One forward pass of a projection: the phases kept before ``first``, the phases
    ``together`` recomputed as a block (a widened recomputation, empty at first), and the cost
    of the phases a widening discarded (carried by the block's first phase)."""

    kept: tuple[SolvedPhase, ...] = ()
    together: range = range(0)
    discarded: SolveStats = field(default_factory=SolveStats)

    @property
    def first(self) -> int:
        return len(self.kept)


def project_plan(
    source: SolvedPlan,
    height: float,
    options: PlannerOptions | None = None,
) -> SolvedPlan:
    """Project a source plan to ``height`` (eq. projection); recompute only failing phases.

    With recompute_policy "auto" a phase whose projection fails is recomputed at ``height``
    from the endpoint before it; if that recomputation fails too, the phase before it is
    recomputed with it (and so on back, while the phase before is a projected one), since the
    projected endpoint it starts from may be the cause.  A P4 whose outcome is another knot
    sequence at ``height`` than at the source height (across outcomes.HIGH_STEP_HEIGHT) is
    projected from the source's alternates (:func:`with_alternates`) when they hold
    that sequence; otherwise it has nothing to project from and is recomputed ("never"
    refuses), and the restoration after a recomputed P4 is solved from that P4's endpoint.
    Every solve's cost is counted, the discarded attempts' included."""
    t0 = time.perf_counter()
    ctx = _projection(source, height, options)
    attempt: _Attempt | tuple[SolvedPhase, ...] = _Attempt()
    while isinstance(attempt, _Attempt):  # each pass starts further back than the one before
        attempt = _forward_pass(ctx, attempt)
    phases = attempt
    stats = sum((ph.stats for ph in phases), SolveStats())
    return SolvedPlan(
        ctx.height, ctx.opt, source.start, phases, stats, time.perf_counter() - t0, source.params
    )


def _projection(source: SolvedPlan, height: float, options: PlannerOptions | None) -> _Projection:
    h = check_height(height)
    opt = options or source.options
    src_phases, no_alternate = _source_sequence(source, h)
    return _Projection(
        source,
        src_phases,
        no_alternate,
        h,
        Step(h, opt.wall_x),
        opt,
        nominal_lengths_at(source.start),
    )


def _forward_pass(ctx: _Projection, attempt: _Attempt) -> _Attempt | tuple[SolvedPhase, ...]:
    """Solve the phases from ``attempt.first`` on, in order.  Returns every phase of the plan,
    or the next, wider attempt when a recomputed phase fails from a projected one before it."""
    phases = list(attempt.kept)
    delta: FloatArray | None = None  # the last projected knot's correction (x - x_source)
    for k in range(attempt.first, len(ctx.src_phases)):
        ph, delta = _next_phase(ctx, k, phases, attempt.together, delta)
        if k == attempt.first and attempt.together:  # the block's first phase carries them
            ph = replace(ph, stats=ph.stats + attempt.discarded)
        wider = _widened(ctx, k, ph, phases, attempt.together)
        if wider is not None:
            return wider
        if ph.method != "projected":
            delta = None  # no source knot to measure a correction against
        phases.append(ph)
    return tuple(phases)


def _widened(
    ctx: _Projection, k: int, ph: SolvedPhase, phases: list[SolvedPhase], together: range
) -> _Attempt | None:
    """The wider attempt after phase ``k`` failed: its block (or itself) grows one phase back
    when the phase before it was projected (the paper recomputes load transfer and rear
    recovery together at 0.30 m).  None when the phase stands as it is."""
    first = together.start if k in together else k
    if (
        ph.feasible
        or ctx.opt.recompute_policy != "auto"
        or first == 0
        or phases[first - 1].method != "projected"
    ):
        return None
    dropped = sum((p.stats for p in phases[first - 1 :]), SolveStats()) + ph.stats
    return _Attempt(
        tuple(phases[: first - 1]), range(first - 1, max(together.stop, k + 1)), dropped
    )


def _next_phase(
    ctx: _Projection,
    k: int,
    phases: list[SolvedPhase],
    together: range,
    delta: FloatArray | None,
) -> tuple[SolvedPhase, FloatArray | None]:
    """Phase ``k`` after ``phases``: recomputed when the policy, a widened block, another knot
    sequence at H or a recomputed P4 (for the restoration) says so, projected otherwise (and
    recomputed when that fails, with "auto").  Also returns the secant predictor's state."""
    opt, h = ctx.opt, ctx.height
    if opt.recompute_policy == "always":
        return _recompute(ctx, k, phases, "recompute_policy=always"), delta
    if k in together:
        return _recompute(
            ctx,
            k,
            phases,
            f"recomputed together with {PHASES[together[-1]][0]}: "
            "its recomputation failed from the projected phases before it",
        ), delta
    if ctx.src_phases[k].knot_surfaces() != knot_surfaces_of_phase(k, h):
        return _recompute_other_sequence(ctx, k, phases), delta
    if (
        k == RESTORATION
        and opt.recompute_policy == "auto"
        and phases
        and phases[-1].method == "recomputed"
    ):
        # restoration is no primitive (B holds P1-P4): it blends the lengths from the P4
        # endpoint to the nominal ones, so the source's restoration knots are references of
        # another motion once P4 was recomputed
        return _recompute(
            ctx, k, phases, "it starts from the recomputed rear recovery's endpoint"
        ), delta
    return _project_or_recompute(ctx, k, phases, delta)


def _recompute(ctx: _Projection, k: int, phases: list[SolvedPhase], why: str) -> SolvedPhase:
    """Phase ``k`` solved at H with the source formulation from the endpoint before it."""
    prev = phases[-1].endpoint.solution if phases else None
    prev_nodes = prev.nodes if prev is not None else ctx.source.start
    return _solve_phase_source(
        k, prev, prev_nodes, ctx.l_nom, ctx.height, ctx.opt, ctx.params, "recomputed", why
    )


def _recompute_other_sequence(ctx: _Projection, k: int, phases: list[SolvedPhase]) -> SolvedPhase:
    """Phase ``k`` whose outcome at H is another knot sequence (HIGH_STEP_HEIGHT lies between
    the source and the target) and the source holds no feasible one of it: there is no source
    knot to project each knot from, so it is recomputed ("never" refuses)."""
    h, src_h = ctx.height, ctx.source.height
    if ctx.opt.recompute_policy == "never":
        raise PlannerError(
            f"recompute_policy 'never' cannot plan {PHASES[k][0]} from {src_h:g} "
            f"to {h:g} m: its outcome is another knot sequence on each side of "
            f"{HIGH_STEP_HEIGHT} m and {ctx.no_alternate} (source and target must both be "
            "below it or both at or above it, or use 'auto')"
        )
    return _recompute(
        ctx,
        k,
        phases,
        f"the outcome at {h:g} m is another knot sequence than "
        f"at {src_h:g} m and {ctx.no_alternate}",
    )


def _project_or_recompute(
    ctx: _Projection, k: int, phases: list[SolvedPhase], delta: FloatArray | None
) -> tuple[SolvedPhase, FloatArray | None]:
    """Phase ``k`` projected from its source phase; with "auto", recomputed when that fails
    (the failed projection's cost kept)."""
    prev_nodes = phases[-1].endpoint.solution.nodes if phases else ctx.source.start
    src = ctx.src_phases[k]
    ph, delta = _project_phase(
        k, src, prev_nodes, ctx.source.height, ctx.height, ctx.step, ctx.opt, ctx.params, delta
    )
    if src is not ctx.source.phases[k]:
        kind = "high" if is_high_step(ctx.height) else "low"
        ph = replace(
            ph,
            reason=f"from the source's alternate (the {kind}-step rear "
            f"recovery solved at {ctx.source.height:g} m)",
        )
    if not ph.feasible and ctx.opt.recompute_policy == "auto":
        rec = _recompute(ctx, k, phases, f"projection failed: {ph.failure()}")
        ph = replace(rec, stats=rec.stats + ph.stats)
    return ph, delta


SLIP_TOL = 1e-6  # m of lateral wheel motion allowed between knots (rolling without slip)


def _rigid_transfer(
    ref: ConfigSolution, spec: KnotSpec, dh: float, prev_nodes: FloatArray
) -> ConfigSolution | None:
    """The source knot lifted by the height change, when that is an exact candidate: a knot with
    no point targets whose wheels all stand on the top (restoration), and whose supporting
    wheels then sit at the lateral positions they have now (no lateral slip between knots).
    Its shape, forces and contacts carry over unchanged; the caller still tests it against
    M_{sigma,H}."""
    if spec.targets or any(s != Surface.TOP for s in spec.surfaces):
        return None
    nodes = ref.nodes + np.array([0.0, 0.0, dh])
    wheels = list(WHEEL_NODES)
    if np.max(np.abs(nodes[wheels, 1] - prev_nodes[wheels, 1])) > SLIP_TOL:
        return None
    x = ref.x.copy()
    x[: nodes.size] = nodes.reshape(-1)
    return replace(ref, nodes=nodes, stats=SolveStats(), x=x)


#: Leading entries of an NLP vector that every support shares: nodes, lengths, member tensions
#: (the contact-force weights after them are as many as the supporting wheels).
SHAPE_VARIABLES = N_COORDS + 2 * N_MEMBERS


def _secant_start(ref: ConfigSolution, delta: FloatArray | None) -> ConfigSolution:
    """Initial point of a projected knot: the source knot plus the correction that the
    previous projected knot needed to go from H0 to H (a secant predictor: consecutive knots
    are a short motion apart).  Across a change of support the vectors differ in length; the
    correction then applies to the shape variables (SHAPE_VARIABLES), and the contact forces
    and every dual value start from the source knot."""
    if delta is None:
        return ref
    if delta.size == ref.x.size:
        return replace(ref, x=ref.x + delta)
    x = ref.x.copy()
    x[:SHAPE_VARIABLES] += delta[:SHAPE_VARIABLES]
    return replace(ref, x=x)


def _project_phase(
    k: int,
    src: SolvedPhase,
    prev_nodes: FloatArray,
    src_height: float,
    height: float,
    step: Step,
    opt: PlannerOptions,
    params: TrussParams,
    delta: FloatArray | None = None,
) -> tuple[SolvedPhase, FloatArray | None]:
    """Project the knots of source phase ``src`` to ``height`` one after the other (eq.
    projection).  ``delta``: the correction of the last knot projected before this phase (the
    secant predictor goes on across phases); returns the phase and its own last correction."""
    knots: list[SolvedKnot] = []
    stats = SolveStats()
    cur_nodes = prev_nodes
    i = 0
    for seg in range(phase_segments(k, height)):
        for spec in phase_knots(k, cur_nodes, height, opt.wall_x, params, seg):
            ref = src.knots[i].solution
            moved = _rigid_transfer(ref, spec, height - src_height, cur_nodes)
            if moved is not None:
                mem = _check(moved, spec, step, opt, params)
                if mem.ok:  # the translated source knot is already in M_{sigma,H}
                    knots.append(SolvedKnot(spec, moved, mem))
                    cur_nodes = moved.nodes
                    i += 1
                    continue
            prob = ConfigProblem(
                surfaces=spec.surfaces,
                targets=spec.targets,
                height=height,
                wall_x=opt.wall_x,
                q_ref=ref.nodes.reshape(-1),
                l_ref=ref.lengths,
                fixed_y=_fixed_y(cur_nodes, spec.surfaces),
                eps_y=opt.eps_y,
                w_y=0.0 if spec.targets else 1.0,
                lam=opt.proj_lam,
                mu_q=opt.proj_wq,
                force_limit=opt.force_limit,
                friction=opt.friction,
                load_cap=_load_cap(spec, params),
                **_planning_margins(params, opt),
                q_anchor=cur_nodes.reshape(-1),
                trust_radius=opt.trust_radius,
            )
            sol = solve_configuration(prob, _secant_start(ref, delta), warm=True, params=params)
            stats = stats + sol.stats
            if sol.success:
                delta = sol.x - ref.x
            knots.append(SolvedKnot(spec, sol, _check(sol, spec, step, opt, params)))
            cur_nodes = sol.nodes
            i += 1
    name, cphase = PHASES[k]
    return SolvedPhase(name, cphase, "projected", "", tuple(knots), stats), delta


@dataclass(frozen=True)
class MethodComparison:
    """Primitive (projection) against Full at one target, measured in the same run."""

    target: SolvedPlan
    full: SolvedPlan | None


def compare_methods(
    source: SolvedPlan,
    height: float,
    options: PlannerOptions | None = None,
    compare_full: bool = True,
) -> MethodComparison:
    """Run projection (ours) and, optionally, Full at ``height``, one after the other."""
    target = project_plan(source, height, options)
    full = plan_full(height, options or source.options, source.params) if compare_full else None
    return MethodComparison(target, full)


def _stats(plan: SolvedPlan | None) -> PlanStats:
    if plan is None:
        return PlanStats()
    s = plan.stats
    return PlanStats(
        True,
        s.objective_evaluations,
        s.constraint_evaluations,
        s.jacobian_evaluations,
        s.iterations,
        plan.time_s,
    )


def to_step_plan(
    target: SolvedPlan, source_height: float, full: SolvedPlan | None = None, cache_key: str = ""
) -> StepPlan:
    """Package a solved plan as the StepPlan value object (message-ready)."""
    phases = []
    for ph in target.phases:
        knots = tuple(Configuration(k.solution.nodes, k.solution.lengths) for k in ph.knots)
        phases.append(
            PhasePlan(
                name=ph.name,
                contact_phase=int(ph.contact_phase),
                method=ph.method,
                reason=ph.reason,
                endpoint=knots[-1],
                knots=knots,
                knot_progress=np.array([k.spec.s for k in ph.knots]),
                knot_surfaces=tuple(tuple(int(s) for s in k.spec.surfaces) for k in ph.knots),  # type: ignore[misc]
                min_load_multiplier=min(k.membership.beta for k in ph.knots),
                min_stroke_reserve=min(k.membership.stroke_reserve for k in ph.knots),
            )
        )
    return StepPlan(
        source_height=source_height,
        target_height=target.height,
        step_distance=target.options.wall_x,
        member_force_limit=target.options.force_limit,
        friction=target.options.friction,
        nominal=Configuration(target.start, nominal_lengths_at(target.start)),
        phases=tuple(phases),
        primitives=target.primitives(),
        primitive_stats=_stats(target),
        full_stats=_stats(full),
        cache_key=cache_key,
    )
