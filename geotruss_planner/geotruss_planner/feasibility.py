"""``geotruss-feasibility``: support-phase feasibility analysis (paper Section 4.1, Table theory).

For each step height H it solves the semantic sequence P1-P4 + restoration with
:func:`~geotruss_planner.planning.core.plan_source` and evaluates the five support-phase
configurations of the step:

=========== ==========================================================================
GROUND      the start: nominal morphology at the wall, all wheels on the ground
FRONT_WALL  both front wheels pressed on the wall face half-way up (solved with
            :func:`~geotruss_core.truss.outcomes.support_configuration_targets`,
            initialised from the start)
FRONT_TOP   the P2 endpoint (both front wheels seated on the top)
REAR_WALL   both rear wheels on the wall face half-way up (solved like FRONT_WALL,
            initialised from the P3 endpoint)
TOP         the restoration endpoint (nominal morphology, all wheels on the top)
=========== ==========================================================================

For each it reports alpha* for the wheel-only, shape-only and contact-augmented inputs
(:func:`~geotruss_core.truss.tasks.task_achievement`), beta*
(:func:`~geotruss_core.truss.statics.load_multiplier`), stroke reserve, rank R, closure
residual and membership of M_{sigma,H} (with the failed condition when not a member).  It prints
the paper's Table theory beside our mean alpha* per phase and input mode, and finds by bisection
two heights (:data:`CRITERIA`):

* the highest step at which all five support configurations are in their morphology sets,
  ``max_feasible_height``: the paper's criterion (its 0.46 m = 4.97 wheel radii are sampled
  support configurations, Section 4.1; its prototype climbs 0.195 m);
* the highest step at which every knot of the planned sequence is in its morphology set,
  ``max_plannable_height``: a connected, executable traversal, which is stricter.

The wall-support solve follows the planner's source problem (fixed lateral wheel positions from
the initial configuration, l_ref = nominal lengths, the plan's eps_y on the targets).  When that
hard-target problem fails, it is re-solved with the targets as a penalty only (eps_y = inf);
then with the lateral wheel positions free (from the P3 endpoint, then the P2 endpoint for the
rear wall).  The configuration records ``solve.mode`` and ``solve.lateral``: membership of
M_{sigma,H} depends on neither the target nor the stance, so each is still a wall support, but a
"free" one is not reached from the planned stance without a lateral re-stance.

Exit codes: 0 every requested height has a feasible plan and five support configurations in
their morphology sets; 1 some height or configuration is infeasible (reported, not crashed on);
2 bad input (the message names the valid range).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from geotruss_core.truss.contact import (
    GEOMETRIC_HEIGHT_LIMIT,
    PHASE_NAMES,
    PHASE_SURFACES,
    ContactPhase,
    Step,
    Surface,
    check_height,
)
from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    MEMBER_NAMES,
    MEMBERS,
    NODE_NAMES,
    WHEEL_NAMES,
    WHEEL_NODES,
    FloatArray,
    TrussModelError,
    TrussParams,
)
from geotruss_core.truss.kinematics import member_lengths
from geotruss_core.truss.morphology import check_membership
from geotruss_core.truss.outcomes import start_nodes, support_configuration_targets
from geotruss_core.truss.phase_solve import ConfigProblem, ConfigSolution, solve_configuration
from geotruss_core.truss.tasks import InputMode, task_achievement

from .planning.core import PlannerError, PlannerOptions, SolvedPlan, plan_source

DEFAULT_HEIGHTS: tuple[float, ...] = (0.10, 0.15, 0.20, 0.25, 0.46)
DEFAULT_BISECT_RANGE: tuple[float, float] = (0.10, GEOMETRIC_HEIGHT_LIMIT)
DEFAULT_TOL = 0.005  # m, width of the final bisection bracket
FRICTION_RANGE = (0.0, 3.0)  # (lo, hi], as PlannerOptions accepts

#: Gravity scales a wall-support solve is re-solved at, each from the last success, once it has
#: found a configuration at the planner's beta_req (1.05): the configuration evaluated is the one
#: with the largest load margin found, so beta* reports the phase's load margin, not the bound.
LOAD_MARGIN_LADDER: tuple[float, ...] = (1.25, 1.5, 1.75, 2.0, 2.5, 3.0)

MODES: tuple[InputMode, ...] = (InputMode.WHEEL, InputMode.SHAPE, InputMode.AUGMENTED)
PHASE_ORDER: tuple[ContactPhase, ...] = (
    ContactPhase.GROUND,
    ContactPhase.FRONT_WALL,
    ContactPhase.FRONT_TOP,
    ContactPhase.REAR_WALL,
    ContactPhase.TOP,
)

#: The paper's Table theory: mean alpha* (wheel only, shape only, augmented) per phase.
PAPER_TABLE: dict[ContactPhase, tuple[float, float, float]] = {
    ContactPhase.GROUND: (1.0, 0.32, 1.0),
    ContactPhase.FRONT_WALL: (0.53, 0.049, 0.82),
    ContactPhase.FRONT_TOP: (1.0, 0.32, 1.0),
    ContactPhase.REAR_WALL: (0.41, 0.049, 0.74),
    ContactPhase.TOP: (1.0, 0.32, 1.0),
}
PAPER_MIN_BETA = 1.72  # -, min beta* over the sampled configurations
PAPER_STROKE_RESERVE_046 = 0.00936  # m, member travel retained at 0.46 m
PAPER_MAX_HEIGHT = 0.46  # m, highest tested step (4.97 wheel radii)

#: Where each support configuration comes from.
CONFIG_SOURCES: dict[ContactPhase, str] = {
    ContactPhase.GROUND: "start (nominal at the wall)",
    ContactPhase.FRONT_WALL: "wall solve from the start",
    ContactPhase.FRONT_TOP: "P2 endpoint",
    ContactPhase.REAR_WALL: "wall solve from the P3 endpoint (free lateral: also the P2 one)",
    ContactPhase.TOP: "restoration endpoint",
}

Progress = Callable[[str], None]


def _quiet(_: str) -> None:
    return None


def _stderr(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _num(x: float | None) -> float | None:
    """JSON-safe float: None for NaN/inf, -0.0 folded to 0.0."""
    if x is None or not math.isfinite(x):
        return None
    return float(x) + 0.0


def _arr(a: FloatArray) -> list[Any]:
    """JSON-safe nested list (9 decimals), None where a value is not finite."""
    r = np.round(np.asarray(a, dtype=float), 9)
    if r.ndim == 0:
        return [_num(float(r))]
    if r.ndim == 1:
        return [_num(float(v)) for v in r]
    return [_arr(row) for row in r]


@dataclass(frozen=True)
class WallSolve:
    """How a support configuration was solved: a wall support (solve_wall_configuration), or
    the TOP support re-solved from a restoration endpoint off its set (solve_top_configuration,
    mode "top re-solve")."""

    success: bool
    message: str
    mode: str  # "hard-target" (eps_y), "soft-target" (penalty), "free-lateral ..", "top re-solve"
    target_error: float  # m, max |y - y*|
    time_s: float
    attempts: tuple[str, ...]
    #: "fixed": the wheels keep the lateral positions of the configuration the solve started
    #: from (the planned stance); "free": found only with the lateral wheel positions free
    lateral: str = "fixed"
    #: the largest gravity scale the solve was asked to carry (LOAD_MARGIN_LADDER)
    beta_req: float = float("nan")


@dataclass(frozen=True)
class PhaseEvaluation:
    """One support-phase configuration and everything measured on it.

    nodes (9, 3) m; lengths (21,) m; alpha: InputMode value -> alpha* (None: LP failed);
    beta [-]; stroke_reserve [m]; closure_residual [m]; reason: '' when in M, else what failed.
    """

    height: float
    phase: ContactPhase
    source: str
    surfaces: tuple[Surface, ...]
    nodes: FloatArray
    lengths: FloatArray
    alpha: dict[str, float | None]
    beta: float
    stroke_reserve: float
    rank: int
    closure_residual: float
    contact_error: float
    min_clearance: float
    in_morphology_set: bool
    reason: str
    solve: WallSolve | None
    eval_time_s: float
    #: True when every knot of the plan up to the configuration's source (P2, P3 endpoint,
    #: restoration endpoint) is in its morphology set; the start and the front wall solve from
    #: it are reached trivially.  None: no plan.
    reached_by_feasible_plan: bool | None = None

    def to_json(self) -> dict[str, Any]:
        return {
            "height": self.height,
            "phase": self.phase.name,
            "phase_label": PHASE_NAMES[self.phase],
            "source": self.source,
            "surfaces": [s.name for s in self.surfaces],
            "alpha": {k: _num(v) for k, v in self.alpha.items()},
            "beta": _num(self.beta),
            "stroke_reserve": _num(self.stroke_reserve),
            "rank": self.rank,
            "closure_residual": _num(self.closure_residual),
            "contact_error": _num(self.contact_error),
            "min_clearance": _num(self.min_clearance),
            "nodes": _arr(self.nodes),
            "lengths": _arr(self.lengths),
            "in_morphology_set": self.in_morphology_set,
            "reason": self.reason,
            "solve": None if self.solve is None else {
                "success": self.solve.success, "message": self.solve.message,
                "mode": self.solve.mode, "target_error": _num(self.solve.target_error),
                "time_s": self.solve.time_s, "attempts": list(self.solve.attempts),
                "lateral": self.solve.lateral, "beta_req": _num(self.solve.beta_req),
            },
            "eval_time_s": self.eval_time_s,
            "reached_by_feasible_plan": self.reached_by_feasible_plan,
        }  # fmt: skip


@dataclass(frozen=True)
class PlanCheck:
    """Whether every knot of a planned sequence is in its morphology set; the first failure."""

    height: float
    feasible: bool
    failing_phase: str | None
    failing_knot: int | None
    failing_s: float | None
    reason: str
    min_beta: float
    min_stroke_reserve: float
    n_knots: int
    solver_failures: int
    time_s: float

    def to_json(self) -> dict[str, Any]:
        return {
            "height": self.height, "feasible": self.feasible,
            "failing_phase": self.failing_phase, "failing_knot": self.failing_knot,
            "failing_s": self.failing_s, "reason": self.reason,
            "min_beta": _num(self.min_beta), "min_stroke_reserve": _num(self.min_stroke_reserve),
            "n_knots": self.n_knots, "solver_failures": self.solver_failures,
            "time_s": self.time_s,
        }  # fmt: skip


def check_plan(plan: SolvedPlan) -> PlanCheck:
    """Membership of every knot of ``plan`` (the bisection criterion), first failing knot.

    A knot counts as feasible when its configuration is in M_{sigma,H}; an IPOPT status other
    than success is reported in ``solver_failures`` and, for a failing knot, in the reason.
    """
    first: tuple[str, int, float, str] | None = None
    betas, reserves, n, solver_fail = [], [], 0, 0
    for ph in plan.phases:
        for i, k in enumerate(ph.knots):
            n += 1
            betas.append(k.membership.beta)
            reserves.append(k.membership.stroke_reserve)
            if not k.solution.success:
                solver_fail += 1
            if first is None and not k.membership.ok:
                why = k.membership.summary()
                if not k.solution.success:
                    why = f"IPOPT {k.solution.message}; {why}"
                first = (ph.name, i, float(k.spec.s), why)
    return PlanCheck(
        height=plan.height, feasible=first is None,
        failing_phase=first[0] if first else None, failing_knot=first[1] if first else None,
        failing_s=first[2] if first else None, reason=first[3] if first else "",
        min_beta=float(min(betas)), min_stroke_reserve=float(min(reserves)), n_knots=n,
        solver_failures=solver_fail, time_s=plan.time_s,
    )  # fmt: skip


def _fixed_y(nodes: FloatArray, surfaces: tuple[Surface, ...]) -> FloatArray:
    y = np.full(len(WHEEL_NODES), np.nan)
    for w, n in enumerate(WHEEL_NODES):
        if surfaces[w] != Surface.NONE:
            y[w] = nodes[n, 1]
    return y


def solve_wall_configuration(
    phase: ContactPhase,
    height: float,
    init_nodes: FloatArray,
    init_lengths: FloatArray,
    l_nom: FloatArray,
    options: PlannerOptions,
    params: TrussParams = DEFAULT_PARAMS,
    *,
    alternatives: Sequence[tuple[str, FloatArray, FloatArray]] = (),
) -> tuple[ConfigSolution, WallSolve]:
    """Wall-support configuration (FRONT_WALL or REAR_WALL) at ``height``.

    The problem is the planner's source problem for the targets of
    :func:`~geotruss_core.truss.outcomes.support_configuration_targets`: q_ref and fixed_y
    from ``init_nodes``, l_ref = ``l_nom``, eps_y = options.eps_y.  Attempts, first success
    wins (each recorded in ``WallSolve.attempts``):

    1. the wheels keep the lateral positions of ``init_nodes`` (the stance the plan reached),
       targets within eps_y ("hard-target"), then as a penalty only ("soft-target");
    2. the same with the lateral wheel positions free ("free-lateral ..."), from ``init_nodes``
       and then from each of ``alternatives`` (label, nodes (9, 3), lengths (21,));
    3. from the solution, the same problem at each gravity scale of LOAD_MARGIN_LADDER in turn
       while IPOPT solves it: the returned configuration has the largest load margin found.

    Membership of M_{sigma,H} does not depend on the targets or on the lateral stance: a
    configuration found in step 2 is a wall support of the phase, but not one the planned
    stance reaches without a lateral re-stance (``WallSolve.lateral`` says which).
    """
    spec = support_configuration_targets(phase, height, options.wall_x, params)
    nodes0 = np.asarray(init_nodes, dtype=float).reshape(9, 3)
    prob = ConfigProblem(
        surfaces=spec.surfaces, targets=spec.targets, height=height, wall_x=options.wall_x,
        q_ref=nodes0.reshape(-1), l_ref=np.asarray(l_nom, dtype=float),
        fixed_y=_fixed_y(nodes0, spec.surfaces), eps_y=options.eps_y, w_y=options.w_y,
        lam=options.lam, mu_q=options.mu_q, force_limit=options.force_limit,
        friction=options.friction,
    )  # fmt: skip
    free = np.full(len(WHEEL_NODES), np.nan)
    inits = [("", nodes0, np.asarray(init_lengths, dtype=float))]
    inits += [(f" from {lab}", np.asarray(n, dtype=float).reshape(9, 3),
               np.asarray(ell, dtype=float)) for lab, n, ell in alternatives]  # fmt: skip
    tries: list[tuple[str, str, ConfigProblem, tuple[FloatArray, FloatArray]]] = [
        ("fixed", "hard-target", prob, inits[0][1:]),
        ("fixed", "soft-target", replace(prob, eps_y=float("inf")), inits[0][1:]),
    ]
    for lab, n, ell in inits:
        loose = replace(prob, fixed_y=free, q_ref=n.reshape(-1))
        tries += [
            ("free", f"free-lateral hard-target{lab}", loose, (n, ell)),
            ("free", f"free-lateral soft-target{lab}", replace(loose, eps_y=float("inf")),
             (n, ell)),
        ]  # fmt: skip
    t0 = time.perf_counter()
    attempts: list[str] = []
    sol: ConfigSolution | None = None
    lateral, mode, chosen = "fixed", "hard-target", prob
    for lat, label, pr, init in tries:
        cand = solve_configuration(pr, init, params=params)
        attempts.append(f"{label}: {cand.message}")
        if sol is None or cand.success:
            sol, lateral, mode, chosen = cand, lat, label, pr
        if cand.success:
            break
    assert sol is not None
    beta_req = prob.beta_req
    if sol.success:  # the largest load margin near it: raise beta_req while IPOPT still solves
        for b in LOAD_MARGIN_LADDER:
            cand = solve_configuration(replace(chosen, beta_req=b), (sol.nodes, sol.lengths),
                                       params=params)  # fmt: skip
            if not cand.success:
                break
            sol, beta_req = cand, b
        attempts.append(f"load margin: beta_req {beta_req:g}")
    info = WallSolve(sol.success, sol.message, mode, float(sol.target_error),
                     time.perf_counter() - t0, tuple(attempts), lateral, beta_req)  # fmt: skip
    return sol, info


def solve_top_configuration(
    height: float,
    init_nodes: FloatArray,
    init_lengths: FloatArray,
    l_nom: FloatArray,
    options: PlannerOptions,
    params: TrussParams = DEFAULT_PARAMS,
) -> tuple[ConfigSolution, WallSolve]:
    """TOP support configuration solved directly at ``height``: all four wheels on the top, the
    lengths as close to ``l_nom`` as the stance allows, from ``init_nodes`` (9, 3) /
    ``init_lengths`` (21,) (the restoration endpoint), the wheels first at their lateral
    positions there, then free.  Used when the restoration endpoint itself is not in M: its
    plan failed before it, so it ends near but not on a TOP configuration (session 6: at
    0.46 m, closure off by 4e-6 m).  Membership does not depend on how the plan got there."""
    surfaces = (Surface.TOP,) * len(WHEEL_NODES)
    nodes0 = np.asarray(init_nodes, dtype=float).reshape(9, 3)
    prob = ConfigProblem(
        surfaces=surfaces, targets=(), height=height, wall_x=options.wall_x,  # type: ignore[arg-type]
        q_ref=nodes0.reshape(-1), l_ref=np.asarray(l_nom, dtype=float),
        fixed_y=_fixed_y(nodes0, surfaces), lam=options.lam, mu_q=options.mu_q,
        force_limit=options.force_limit, friction=options.friction,
    )  # fmt: skip
    t0 = time.perf_counter()
    attempts: list[str] = []
    init = (nodes0, np.asarray(init_lengths, dtype=float))
    sol = solve_configuration(prob, init, params=params)
    attempts.append(f"top re-solve: {sol.message}")
    lateral = "fixed"
    if not sol.success:
        free = replace(prob, fixed_y=np.full(len(WHEEL_NODES), np.nan))
        cand = solve_configuration(free, init, params=params)
        attempts.append(f"top re-solve, free lateral: {cand.message}")
        if cand.success:
            sol, lateral = cand, "free"
    info = WallSolve(sol.success, sol.message, "top re-solve", 0.0, time.perf_counter() - t0,
                     tuple(attempts), lateral, prob.beta_req)  # fmt: skip
    return sol, info


def evaluate_configuration(
    nodes: FloatArray,
    lengths: FloatArray,
    phase: ContactPhase,
    height: float,
    options: PlannerOptions,
    params: TrussParams = DEFAULT_PARAMS,
    *,
    source: str = "",
    solve: WallSolve | None = None,
) -> PhaseEvaluation:
    """alpha* (three input modes), beta*, stroke reserve, rank, closure and membership of one
    support-phase configuration (its surfaces are those of ``phase``)."""
    t0 = time.perf_counter()
    surfaces = PHASE_SURFACES[phase]
    p = np.asarray(nodes, dtype=float).reshape(9, 3)
    ell = np.asarray(lengths, dtype=float)
    step = Step(height, options.wall_x)
    mem = check_membership(p, ell, surfaces, step, params, force_limit=options.force_limit,
                           friction=options.friction)  # fmt: skip
    alpha: dict[str, float | None] = {}
    notes: list[str] = []
    for mode in MODES:
        try:
            alpha[mode.value] = float(task_achievement(p, phase, mode, params)) + 0.0
        except TrussModelError as err:
            alpha[mode.value] = None
            notes.append(f"alpha[{mode.value}]: {err}")
    beta = mem.beta  # the LP of statics.load_multiplier, run by the membership test
    reason = "" if mem.ok else mem.summary()
    if solve is not None and not solve.success:
        reason = f"wall solve failed ({'; '.join(solve.attempts)}); {reason}".rstrip("; ")
    if notes:
        reason = "; ".join([reason, *notes]) if reason else "; ".join(notes)
    return PhaseEvaluation(
        height=height, phase=phase, source=source or CONFIG_SOURCES[phase], surfaces=surfaces,
        nodes=p.copy(), lengths=ell.copy(), alpha=alpha, beta=float(beta) + 0.0,
        stroke_reserve=mem.stroke_reserve, rank=mem.rank, closure_residual=mem.closure_residual,
        contact_error=mem.contact_error, min_clearance=mem.min_clearance,
        in_morphology_set=bool(mem.ok), reason=reason, solve=solve,
        eval_time_s=time.perf_counter() - t0,
    )  # fmt: skip


def failed_evaluation(phase: ContactPhase, height: float, reason: str) -> PhaseEvaluation:
    """A support configuration that could not be produced or evaluated (reported, not raised)."""
    nan = float("nan")
    return PhaseEvaluation(
        height=height, phase=phase, source=CONFIG_SOURCES[phase], surfaces=PHASE_SURFACES[phase],
        nodes=np.full((9, 3), nan), lengths=np.full(21, nan),
        alpha={m.value: None for m in MODES}, beta=nan, stroke_reserve=nan, rank=0,
        closure_residual=nan, contact_error=nan, min_clearance=nan, in_morphology_set=False,
        reason=reason, solve=None, eval_time_s=0.0,
    )  # fmt: skip


def _guarded(phase: ContactPhase, height: float,
             make: Callable[[], PhaseEvaluation]) -> PhaseEvaluation:  # fmt: skip
    try:
        return make()
    except (TrussModelError, ValueError) as err:
        return failed_evaluation(phase, height, f"evaluation failed: {err}")


def support_configurations(
    plan: SolvedPlan | None,
    options: PlannerOptions,
    params: TrussParams = DEFAULT_PARAMS,
    *,
    height: float | None = None,
) -> list[PhaseEvaluation]:
    """The five support-phase configurations of a planned step, evaluated (PHASE_ORDER).

    With ``plan`` None (plan_source raised), GROUND and FRONT_WALL, which need no plan, are
    still evaluated at ``height``; the three plan-derived configurations are reported missing.
    """
    h = plan.height if plan is not None else check_height(height)  # type: ignore[arg-type]
    start = plan.start if plan is not None else start_nodes(options.wall_x, params)
    l_nom = member_lengths(start)
    G, FW, FT, RW, T = PHASE_ORDER  # noqa: N806

    def wall(
        phase: ContactPhase,
        nodes: FloatArray,
        lengths: FloatArray,
        alternatives: Sequence[tuple[str, FloatArray, FloatArray]] = (),
    ) -> PhaseEvaluation:
        sol, info = solve_wall_configuration(phase, h, nodes, lengths, l_nom, options, params,
                                             alternatives=alternatives)  # fmt: skip
        return evaluate_configuration(sol.nodes, sol.lengths, phase, h, options, params,
                                      solve=info)  # fmt: skip

    out = [
        _guarded(G, h, lambda: evaluate_configuration(start, l_nom, G, h, options, params)),
        _guarded(FW, h, lambda: wall(FW, start, l_nom)),
    ]
    if plan is None:
        out += [failed_evaluation(ph, h, "no plan (plan_source raised)") for ph in (FT, RW, T)]
        return out

    def top(rest: ConfigSolution) -> PhaseEvaluation:
        ev = evaluate_configuration(rest.nodes, rest.lengths, T, h, options, params)
        if ev.in_morphology_set:
            return ev
        sol, info = solve_top_configuration(h, rest.nodes, rest.lengths, l_nom, options, params)
        return evaluate_configuration(sol.nodes, sol.lengths, T, h, options, params,
                                      source=f"top re-solve from the restoration endpoint "
                                      f"(that endpoint: {ev.reason})", solve=info)  # fmt: skip

    by_name = {ph.name: ph for ph in plan.phases}
    p2 = by_name["P2_front_left_seating"].endpoint.solution
    p3 = by_name["P3_edge_clearance"].endpoint.solution
    rest = by_name["restoration"].endpoint.solution
    out += [
        _guarded(
            FT, h, lambda: evaluate_configuration(p2.nodes, p2.lengths, FT, h, options, params)
        ),  # fmt: skip
        _guarded(
            RW,
            h,
            lambda: wall(RW, p3.nodes, p3.lengths, [("the P2 endpoint", p2.nodes, p2.lengths)]),
        ),
        _guarded(T, h, lambda: top(rest)),
    ]
    prefix: dict[str, bool] = {}
    ok = True
    for ph in plan.phases:
        ok = ok and all(k.membership.ok for k in ph.knots)
        prefix[ph.name] = ok
    reached = (True, True, prefix["P2_front_left_seating"], prefix["P3_edge_clearance"],
               prefix["restoration"])  # fmt: skip
    return [replace(c, reached_by_feasible_plan=r) for c, r in zip(out, reached, strict=True)]


def _plan_error(height: float, err: Exception, t: float) -> PlanCheck:
    nan = float("nan")
    return PlanCheck(height, False, None, None, None, f"plan_source raised: {err}", nan, nan, 0,
                     0, t)  # fmt: skip


@dataclass(frozen=True)
class HeightResult:
    """Sweep result at one height: the plan check and the five support configurations."""

    height: float
    plan: PlanCheck
    configurations: tuple[PhaseEvaluation, ...]
    time_s: float

    @property
    def support_feasible(self) -> bool:
        """All five support-phase configurations in their morphology sets (paper criterion)."""
        return all(c.in_morphology_set for c in self.configurations)

    @property
    def feasible(self) -> bool:
        """support_feasible and every knot of the plan in its morphology set."""
        return self.plan.feasible and self.support_feasible

    def to_json(self) -> dict[str, Any]:
        valid = [c for c in self.configurations if c.in_morphology_set]
        return {
            "height": self.height,
            "height_wheel_radii": self.height / DEFAULT_PARAMS.wheel_radius,
            "feasible": self.feasible,
            "support_feasible": self.support_feasible,
            "plan": self.plan.to_json(),
            "configurations_in_morphology_set": len(valid),
            "min_beta": _num(min((c.beta for c in valid), default=float("nan"))),
            "min_stroke_reserve": _num(min((c.stroke_reserve for c in valid),
                                           default=float("nan"))),
            "time_s": self.time_s,
        }  # fmt: skip


def evaluate_height(
    height: float,
    options: PlannerOptions,
    params: TrussParams = DEFAULT_PARAMS,
    progress: Progress = _quiet,
    plans: dict[float, PlanCheck] | None = None,
) -> HeightResult:
    """Solve the semantic sequence at ``height`` and evaluate its five support configurations.

    Infeasible plans and configurations are reported, not raised; only bad input raises
    (TrussModelError naming the valid range).  ``plans`` caches the plan check per height.
    """
    h = check_height(height)
    t0 = time.perf_counter()
    plan: SolvedPlan | None
    try:
        plan = plan_source(h, options, params)
        chk = check_plan(plan)
    except TrussModelError as err:  # the height was valid: a solver-level failure, reported
        plan, chk = None, _plan_error(h, err, time.perf_counter() - t0)
    if plans is not None:
        plans[round(h, 9)] = chk
    state = "all knots in M" if chk.feasible else (
        f"INFEASIBLE at {chk.failing_phase} knot {chk.failing_knot} (s={_fmt(chk.failing_s)}): "
        f"{chk.reason}")  # fmt: skip
    progress(f"[feasibility] H={h:.3f} m: plan {chk.time_s:.1f} s, {chk.n_knots} knots, "
             f"{state}")  # fmt: skip
    confs = support_configurations(plan, options, params, height=h)
    for c in confs:
        a = c.alpha
        progress(
            f"[feasibility]   {c.phase.name:10s} alpha w/s/a "
            f"{_fmt(a['wheel'])}/{_fmt(a['shape'])}/{_fmt(a['augmented'])}  "
            f"beta* {_fmt(_num(c.beta))}  stroke {_fmt(_num(1e3 * c.stroke_reserve), '.1f')} mm  "
            f"{'in M' if c.in_morphology_set else 'NOT in M: ' + c.reason}"
        )
    return HeightResult(h, chk, tuple(confs), time.perf_counter() - t0)


def _fmt(x: float | None, spec: str = ".2f") -> str:
    """format(x, spec), or 'n/a' padded to the same width when x is None."""
    if x is None:
        return "n/a".rjust(len(format(0.0, spec)))
    return format(x, spec)


def plan_check_at(
    height: float,
    options: PlannerOptions,
    params: TrussParams = DEFAULT_PARAMS,
    plans: dict[float, PlanCheck] | None = None,
) -> PlanCheck:
    """Plan check at ``height``, from the cache when already solved."""
    key = round(check_height(height), 9)
    if plans is not None and key in plans:
        return plans[key]
    t0 = time.perf_counter()
    try:
        chk = check_plan(plan_source(key, options, params))
    except TrussModelError as err:
        chk = _plan_error(key, err, time.perf_counter() - t0)
    if plans is not None:
        plans[key] = chk
    return chk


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
            "criterion": self.criterion, "criterion_meaning": CRITERIA[self.criterion],
            "range": [self.lo, self.hi], "tol": self.tol,
            "max_feasible_height": m,
            "max_feasible_height_wheel_radii": None if m is None else m / r,
            "bracket": list(self.bracket),
            "steps": [s._asdict() for s in self.steps],
            "note": self.note, "time_s": self.time_s,
        }  # fmt: skip


NON_MONOTONE_NOTE = (
    "feasibility is not guaranteed monotone in H (each height is a separate non-convex "
    "solve), so the bracket is one feasible/infeasible transition found by bisection, not a "
    "proof that every lower step is feasible or every higher one infeasible"
)


def _bisect(lo: float, hi: float, tol: float, probe_at: Callable[[float], Probe],
            criterion: str, progress: Progress) -> Bisection:  # fmt: skip
    lo, hi = check_height(lo), check_height(hi)
    if not lo < hi:
        raise TrussModelError(f"bisection range must have lo < hi, got [{lo}, {hi}] m")
    if not (math.isfinite(tol) and tol > 0):
        raise TrussModelError(f"bisection tolerance must be finite and > 0 m, got {tol!r}")
    t0 = time.perf_counter()
    steps: list[Probe] = []
    n_max = max(1, math.ceil(math.log2((hi - lo) / tol)))

    def probe(h: float, label: str) -> bool:
        p = probe_at(h)
        steps.append(p)
        knot = "" if p.failing_knot is None else f" knot {p.failing_knot}"
        why = "" if p.feasible else f" ({p.failing_phase}{knot}: {p.reason[:90]})"
        progress(f"[bisect {criterion} {label}] H={h:.4f} m: "
                 f"{'feasible' if p.feasible else 'infeasible'}{why}")  # fmt: skip
        return p.feasible

    def done(best: float | None, bracket: tuple[float | None, float | None],
             note: str) -> Bisection:  # fmt: skip
        return Bisection(lo, hi, tol, best, bracket, tuple(steps), note,
                         time.perf_counter() - t0, criterion)  # fmt: skip

    if not probe(lo, "lo"):
        return done(None, (None, lo), f"the lower end {lo:.3f} m is already infeasible; "
                    + NON_MONOTONE_NOTE)  # fmt: skip
    if probe(hi, "hi"):
        return done(hi, (hi, None), f"the upper end {hi:.3f} m is feasible (a lower bound "
                    "only); " + NON_MONOTONE_NOTE)  # fmt: skip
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
    progress: Progress = _quiet,
    plans: dict[float, PlanCheck] | None = None,
) -> Bisection:
    """Highest step in [lo, hi] at which every knot of plan_source(H) is in M_{sigma,H}."""
    cache = {} if plans is None else plans

    def probe_at(h: float) -> Probe:
        c = plan_check_at(h, options, params, cache)
        return Probe(c.height, c.feasible, c.failing_phase, c.failing_knot, c.reason)

    return _bisect(lo, hi, tol, probe_at, "plan", progress)


def bisect_max_support_height(
    lo: float,
    hi: float,
    tol: float,
    options: PlannerOptions,
    params: TrussParams = DEFAULT_PARAMS,
    progress: Progress = _quiet,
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
        r = cache[key]
        bad = [c for c in r.configurations if not c.in_morphology_set]
        return Probe(key, not bad, bad[0].phase.name if bad else None, None,
                     bad[0].reason if bad else "")  # fmt: skip

    return _bisect(lo, hi, tol, probe_at, "support", progress)


def build_table(results: Sequence[HeightResult]) -> dict[str, Any]:
    """Mean alpha* per phase and input mode over the configurations in their morphology set,
    beside the paper's Table theory; also the mean over all configurations (including those
    outside M) for reference."""
    table: dict[str, Any] = {}
    for phase in PHASE_ORDER:
        confs = [c for r in results for c in r.configurations if c.phase == phase]
        valid = [c for c in confs if c.in_morphology_set]
        ours: dict[str, float | None] = {}
        ours_all: dict[str, float | None] = {}
        for mode in MODES:
            vals = [c.alpha[mode.value] for c in valid if c.alpha[mode.value] is not None]
            allv = [c.alpha[mode.value] for c in confs if c.alpha[mode.value] is not None]
            ours[mode.value] = _num(float(np.mean(vals))) if vals else None  # type: ignore[arg-type]
            ours_all[mode.value] = _num(float(np.mean(allv))) if allv else None  # type: ignore[arg-type]
        paper = dict(zip([m.value for m in MODES], PAPER_TABLE[phase], strict=True))
        table[phase.name] = {
            "label": PHASE_NAMES[phase],
            "ours": ours,
            "paper": paper,
            "n": len(valid),
            "n_total": len(confs),
            "heights": [c.height for c in valid],
            "ours_all_configurations": ours_all,
        }
    return table


def claims(table: dict[str, Any]) -> dict[str, Any]:
    """The paper's qualitative claims checked on our table (None: no data)."""

    def cmp(phase: str) -> bool | None:
        o = table[phase]["ours"]
        if any(o[m] is None for m in ("wheel", "shape", "augmented")):
            return None
        return bool(o["augmented"] > o["wheel"] + 1e-9 and o["augmented"] > o["shape"] + 1e-9)

    def wheel_does(phase: str) -> bool | None:
        w = table[phase]["ours"]["wheel"]
        return None if w is None else bool(w >= 1.0 - 1e-6)

    return {
        "augmented_beats_each_at_front_wall": cmp("FRONT_WALL"),
        "augmented_beats_each_at_rear_wall": cmp("REAR_WALL"),
        "wheel_alone_does_task_on_ground": wheel_does("GROUND"),
        "wheel_alone_does_task_on_front_top": wheel_does("FRONT_TOP"),
        "wheel_alone_does_task_on_top": wheel_does("TOP"),
    }


def summary(results: Sequence[HeightResult]) -> dict[str, Any]:
    """min beta* and stroke reserve over the configurations in M, per height and overall."""
    valid = [c for r in results for c in r.configurations if c.in_morphology_set]
    worst = min(valid, key=lambda c: c.beta, default=None)
    return {
        "min_beta": _num(worst.beta) if worst else None,
        "min_beta_at": None if worst is None else {"height": worst.height,
                                                   "phase": worst.phase.name},
        "min_stroke_reserve": _num(min((c.stroke_reserve for c in valid), default=float("nan"))),
        "stroke_reserve_by_height": {
            f"{r.height:.3f}": _num(min((c.stroke_reserve for c in r.configurations
                                         if c.in_morphology_set), default=float("nan")))
            for r in results
        },
        "plan_min_beta_by_height": {f"{r.height:.3f}": _num(r.plan.min_beta) for r in results},
        "plan_min_stroke_reserve_by_height": {f"{r.height:.3f}": _num(r.plan.min_stroke_reserve)
                                              for r in results},
        "paper": {"min_beta": PAPER_MIN_BETA, "stroke_reserve_0.46": PAPER_STROKE_RESERVE_046},
        "n_configurations": sum(len(r.configurations) for r in results),
        "n_in_morphology_set": len(valid),
    }  # fmt: skip


@dataclass
class Report:
    """Everything one run produced (the JSON document is :meth:`to_json`)."""

    options: PlannerOptions
    heights: tuple[float, ...]
    results: list[HeightResult] = field(default_factory=list)
    #: highest step with all five support configurations in M (the paper's criterion)
    bisection: Bisection | None = None
    #: highest step with every knot of the plan in M (a connected traversal)
    plan_bisection: Bisection | None = None
    sweep_time_s: float = 0.0
    total_time_s: float = 0.0

    def to_json(self) -> dict[str, Any]:
        table = build_table(self.results)
        r = DEFAULT_PARAMS.wheel_radius
        mfh = self.bisection.max_feasible_height if self.bisection else None
        mph = self.plan_bisection.max_feasible_height if self.plan_bisection else None
        n_conf = sum(len(x.configurations) for x in self.results)
        return {
            "members": MEMBERS.tolist(),
            "member_names": list(MEMBER_NAMES),
            "node_names": list(NODE_NAMES),
            "wheel_names": list(WHEEL_NAMES),
            "wheel_nodes": list(WHEEL_NODES),
            "wheel_radius": r,
            "settings": {"heights": list(self.heights), "force_limit": self.options.force_limit,
                         "friction": self.options.friction, "eps_y": self.options.eps_y,
                         "wall_x": self.options.wall_x,
                         "geometric_height_limit": GEOMETRIC_HEIGHT_LIMIT},
            "max_feasible_height": mfh,
            "max_feasible_height_wheel_radii": None if mfh is None else mfh / r,
            "max_feasible_height_criterion": CRITERIA["support"],
            "max_plannable_height": mph,
            "max_plannable_height_wheel_radii": None if mph is None else mph / r,
            "max_plannable_height_criterion": CRITERIA["plan"],
            "bisection": None if self.bisection is None else self.bisection.to_json(),
            "plan_bisection": None if self.plan_bisection is None
            else self.plan_bisection.to_json(),
            "table": table,
            "claims": claims(table),
            "summary": summary(self.results),
            "heights": [x.to_json() for x in self.results],
            "configurations": [c.to_json() for x in self.results for c in x.configurations],
            "timing": {
                "sweep_s": self.sweep_time_s, "total_s": self.total_time_s,
                "per_height_s": {f"{x.height:.3f}": x.time_s for x in self.results},
                "per_configuration_s": self.sweep_time_s / n_conf if n_conf else None,
            },
        }  # fmt: skip


def available_cores() -> int:
    """CPU cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _sweep(
    hs: Sequence[float], options: PlannerOptions, params: TrussParams, progress: Progress,
    jobs: int,
) -> list[HeightResult]:  # fmt: skip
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
        futures = {i: pool.submit(evaluate_height, hs[i], options, params, progress)
                   for i in order}  # fmt: skip
        return [futures[i].result() for i in range(len(hs))]


def run(
    heights: Sequence[float],
    options: PlannerOptions,
    *,
    bisect: bool = True,
    bisect_range: tuple[float, float] = DEFAULT_BISECT_RANGE,
    tol: float = DEFAULT_TOL,
    params: TrussParams = DEFAULT_PARAMS,
    progress: Progress = _quiet,
    jobs: int = 1,
) -> Report:
    """The sweep over ``heights`` and, with ``bisect``, the bisection (sharing plan checks).

    ``jobs`` > 1 runs the sweep's heights in that many worker processes (the solvers are
    single-threaded; ``progress`` must then be picklable, a module-level function); the
    bisection is sequential by nature and runs in this process."""
    hs = tuple(check_height(h) for h in heights)
    if not (isinstance(jobs, int) and jobs >= 1):
        raise TrussModelError(f"jobs must be an integer >= 1, got {jobs!r}")
    if bisect:  # validate before the (long) sweep starts
        lo, hi = (check_height(v) for v in bisect_range)
        if not lo < hi:
            raise TrussModelError(f"bisection range must have lo < hi, got [{lo}, {hi}] m")
        if not (math.isfinite(tol) and tol > 0):
            raise TrussModelError(f"bisection tolerance must be finite and > 0 m, got {tol!r}")
    t0 = time.perf_counter()
    rep = Report(options, hs)
    rep.results.extend(_sweep(hs, options, params, progress, jobs))
    rep.sweep_time_s = time.perf_counter() - t0
    if bisect:
        done = {round(x.height, 9): x for x in rep.results}
        progress(
            f"[bisect] highest step with every support phase in M, in "
            f"[{bisect_range[0]:.3f}, {bisect_range[1]:.3f}] m, tol {tol * 1e3:.1f} mm"
        )
        rep.bisection = bisect_max_support_height(
            bisect_range[0], bisect_range[1], tol, options, params, progress, done
        )
        plans: dict[float, PlanCheck] = {k: x.plan for k, x in done.items()}
        progress("[bisect] highest step with every knot of the plan in M")
        rep.plan_bisection = bisect_max_height(bisect_range[0], bisect_range[1], tol, options,
                                               params, progress, plans)  # fmt: skip
    rep.total_time_s = time.perf_counter() - t0
    return rep


def format_report(rep: Report) -> str:
    """Human-readable report: the table beside the paper's, beta*/stroke, bisection, timing."""
    doc = rep.to_json()
    table, summ = doc["table"], doc["summary"]
    lines = [
        "Mean task-achievement ratio alpha* per support phase (ours over configurations in "
        "their morphology set | paper Table theory)",
        f"{'contact phase':24s} {'n':>3s}   {'wheel':>6s} {'shape':>6s} {'augm.':>6s}   |"
        f" {'wheel':>6s} {'shape':>6s} {'augm.':>6s}",
    ]
    for phase in PHASE_ORDER:
        row = table[phase.name]
        o, p = row["ours"], row["paper"]
        lines.append(
            f"{row['label']:24s} {row['n']:>3d}   {_fmt(o['wheel'], '6.3f')} "
            f"{_fmt(o['shape'], '6.3f')} {_fmt(o['augmented'], '6.3f')}   | "
            f"{p['wheel']:6.3g} {p['shape']:6.3g} {p['augmented']:6.3g}"
        )
    mb = summ["min_beta"]
    at = summ["min_beta_at"]
    lines.append("")
    lines.append(
        f"min beta* over configurations in M: {_fmt(mb, '.3f')}"
        + (f" ({at['phase']} at {at['height']:.3f} m)" if at else "")
        + f"   (paper {PAPER_MIN_BETA})"
    )
    lines.append("per height: plan (all knots)          | five support configurations")
    for x in rep.results:
        conf_sr = doc["summary"]["stroke_reserve_by_height"][f"{x.height:.3f}"]
        valid = [c for c in x.configurations if c.in_morphology_set]
        bad = [c for c in x.configurations if not c.in_morphology_set]
        plan_s = "feasible  " if x.plan.feasible else "INFEASIBLE"
        mbc = min((c.beta for c in valid), default=None)
        lines.append(
            f"  H={x.height:.3f} m ({x.height / DEFAULT_PARAMS.wheel_radius:4.2f} r): {plan_s} "
            f"min beta* {x.plan.min_beta:5.2f}, stroke {1e3 * x.plan.min_stroke_reserve:5.2f} mm"
            f" | {len(valid)}/5 in M, min beta* {_fmt(mbc)}, stroke "
            f"{_fmt(None if conf_sr is None else 1e3 * conf_sr)} mm"
            + (f"   (paper 0.46 m: {1e3 * PAPER_STROKE_RESERVE_046:.2f} mm)"
               if abs(x.height - 0.46) < 1e-9 else "")
        )  # fmt: skip
        if not x.plan.feasible:
            lines.append(f"      plan fails at {x.plan.failing_phase} knot {x.plan.failing_knot} "
                         f"(s={_fmt(x.plan.failing_s)}): {x.plan.reason}")  # fmt: skip
        for c in bad:
            lines.append(f"      {c.phase.name} not in M: {c.reason}")
        detached = [c.phase.name for c in valid if c.reached_by_feasible_plan is False]
        if detached:
            lines.append(f"      in M but derived from the plan after its failing knot: "
                         f"{', '.join(detached)} (counted in the table)")  # fmt: skip
    cl = doc["claims"]
    lines.append("")
    lines.append("paper claims on our model:")
    for k, v in cl.items():
        lines.append(f"  {k:40s} {'n/a (no data)' if v is None else ('yes' if v else 'NO')}")
    r = DEFAULT_PARAMS.wheel_radius
    for b, title in (
        (rep.bisection, "max feasible height, every support phase in M"),
        (rep.plan_bisection, "max plannable height, every plan knot in M"),
    ):
        if b is None:
            continue
        lines.append("")
        lo_b, hi_b = b.bracket
        if b.max_feasible_height is None:
            lines.append(f"{title}: none in [{b.lo:.3f}, {b.hi:.3f}] m "
                         f"({b.lo:.3f} m already infeasible)")  # fmt: skip
        else:
            m = b.max_feasible_height
            br = f"[{lo_b:.4f}, {hi_b:.4f}] m" if hi_b is not None else f"[{lo_b:.4f}, -]"
            lines.append(f"{title} (bisection): {m:.4f} m = {m / r:.2f} wheel radii; "
                         f"bracket {br}   (paper: {PAPER_MAX_HEIGHT} m = "
                         f"{PAPER_MAX_HEIGHT / r:.2f} r, support phases)")  # fmt: skip
        lines.append(f"  criterion: {CRITERIA[b.criterion]}")
        lines.append(f"  note: {b.note}")
        ok = (lambda x: x.support_feasible) if b.criterion == "support" else (
            lambda x: x.plan.feasible)  # fmt: skip
        above = [x.height for x in rep.results if ok(x) and hi_b is not None and x.height > hi_b]
        if above:
            lines.append(
                "  non-monotone: the sweep found feasible heights above the bracket at "
                + ", ".join(f"{h:.3f}" for h in above)
                + " m"
            )
        lines.append(f"  bisection time {b.time_s:.1f} s, {len(b.steps)} heights probed")
    t = doc["timing"]
    n = summ["n_configurations"]
    lines.append(f"timing: sweep {t['sweep_s']:.1f} s for {len(rep.results)} heights, {n} "
                 f"configurations ({_fmt(t['per_configuration_s'])} s per configuration incl. "
                 f"its share of the plan); total {t['total_s']:.1f} s")  # fmt: skip
    return "\n".join(lines)


def _height_arg(text: str) -> float:
    try:
        v = float(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(
            f"step height must be a number in (0, {GEOMETRIC_HEIGHT_LIMIT:.3f}] m, got {text!r}"
        ) from err
    try:
        return check_height(v)
    except TrussModelError as err:
        raise argparse.ArgumentTypeError(str(err)) from err


def _positive_arg(name: str, unit: str) -> Callable[[str], float]:
    def conv(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            v = float("nan")
        if not (math.isfinite(v) and v > 0):
            raise argparse.ArgumentTypeError(
                f"{name} must be finite and in (0, inf) {unit}, got {text!r}"
            )
        return v

    return conv


def _friction_arg(text: str) -> float:
    lo, hi = FRICTION_RANGE
    try:
        v = float(text)
    except ValueError:
        v = float("nan")
    if not (math.isfinite(v) and lo < v <= hi):
        raise argparse.ArgumentTypeError(f"friction must be finite and in ({lo:g}, {hi:g}], "
                                         f"got {text!r}")  # fmt: skip
    return v


def build_parser() -> argparse.ArgumentParser:
    r = DEFAULT_PARAMS.wheel_radius
    ap = argparse.ArgumentParser(
        prog="geotruss-feasibility",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=(
            "Support-phase feasibility analysis of GeoTrussRover (paper Section 4.1).\n\n"
            "For each step height H: solve the semantic sequence P1-P4 + restoration "
            "(plan_source), then\nevaluate the five support configurations GROUND (start), "
            "FRONT_WALL (wall solve),\nFRONT_TOP (P2 endpoint), REAR_WALL (wall solve from the "
            "P3 endpoint) and TOP (restoration\nendpoint): alpha* for wheel-only, shape-only "
            "and augmented inputs, beta*, stroke reserve,\nrank R, closure residual and "
            "membership of the morphology set M_{sigma,H}.\n\nPrints the paper's Table theory "
            "beside our mean alpha* (over configurations in M), min\nbeta* and stroke reserve, "
            "and (--bisect) two heights: the highest step at which all five\nsupport "
            "configurations are in their morphology sets (the paper's criterion), and the\n"
            "highest at which every knot of the plan is (a connected traversal). Progress goes "
            "to\nstderr, the report to stdout."
        ),
        epilog=(
            f"Valid heights: (0, {GEOMETRIC_HEIGHT_LIMIT:.3f}] m (the geometric limit); wheel "
            f"radius {r:.4f} m.\n"
            "Exit codes: 0 all feasible, 1 some height/configuration infeasible (reported), "
            "2 bad input.\n\n"
            "Examples:\n"
            "  geotruss-feasibility                               # the paper's sweep + "
            "bisection\n"
            "  geotruss-feasibility --heights 0.10 --no-bisect --json out.json\n"
            "  geotruss-feasibility --friction 0.5 --bisect-range 0.05 0.30 --tol 0.002"
        ),
    )
    ap.add_argument(
        "--heights",
        type=_height_arg,
        nargs="+",
        default=list(DEFAULT_HEIGHTS),
        metavar="H",
        help="step heights to sweep [m] (default: %(default)s)",
    )
    ap.add_argument(
        "--force-limit",
        type=_positive_arg("force limit", "N"),
        default=DEFAULT_PARAMS.member_force_max,
        metavar="N",
        help="member force limit F_max [N] (default: %(default)s)",
    )
    ap.add_argument(
        "--friction",
        type=_friction_arg,
        default=DEFAULT_PARAMS.friction,
        metavar="MU",
        help="wheel-terrain friction coefficient, in (0, 3] (default: %(default)s)",
    )
    ap.add_argument("--json", type=Path, metavar="FILE", help="write the full results here")
    ap.add_argument(
        "--bisect",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="find the highest feasible step by bisection (default: on)",
    )
    ap.add_argument(
        "--bisect-range",
        type=_height_arg,
        nargs=2,
        metavar=("LO", "HI"),
        default=list(DEFAULT_BISECT_RANGE),
        help="bisection bracket [m] (default: %(default)s)",
    )
    ap.add_argument(
        "--tol",
        type=_positive_arg("tol", "m"),
        default=DEFAULT_TOL,
        metavar="M",
        help="bisection stops when the bracket is narrower than this [m] (default: %(default)s)",
    )
    ap.add_argument(
        "--jobs",
        type=_jobs_arg,
        default=None,
        metavar="N",
        help="worker processes for the height sweep (default: the available cores, "
        f"here {available_cores()}; 1 = in this process)",
    )
    ap.add_argument("--quiet", action="store_true", help="no progress on stderr")
    return ap  # fmt: skip


def _jobs_arg(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"--jobs must be an integer >= 1, got {text!r}")
    return n


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    a = ap.parse_args(argv)
    if a.bisect and not a.bisect_range[0] < a.bisect_range[1]:
        ap.error(f"--bisect-range needs LO < HI within (0, {GEOMETRIC_HEIGHT_LIMIT:.3f}] m, got "
                 f"{a.bisect_range[0]} {a.bisect_range[1]}")  # fmt: skip
    progress: Progress = _quiet if a.quiet else _stderr
    try:
        opt = PlannerOptions(force_limit=a.force_limit, friction=a.friction)
        rep = run(a.heights, opt, bisect=a.bisect, bisect_range=tuple(a.bisect_range), tol=a.tol,
                  progress=progress, jobs=a.jobs or available_cores())  # fmt: skip
    except (PlannerError, TrussModelError) as err:
        print(f"geotruss-feasibility: error: {err}", file=sys.stderr)
        return 2
    print(format_report(rep))
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps(rep.to_json(), indent=1, allow_nan=False) + "\n")
        print(f"wrote {a.json}")
    return 0 if all(x.feasible for x in rep.results) else 1


if __name__ == "__main__":
    raise SystemExit(main())
