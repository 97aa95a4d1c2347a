"""The five support-phase configurations of a planned step and what is measured on each.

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
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from geotruss_core.truss.contact import (
    PHASE_NAMES,
    PHASE_SURFACES,
    ContactPhase,
    Step,
    Surface,
    check_height,
)
from geotruss_core.truss.geometry import DEFAULT_PARAMS, FloatArray, TrussModelError, TrussParams
from geotruss_core.truss.kinematics import member_lengths
from geotruss_core.truss.morphology import check_membership
from geotruss_core.truss.outcomes import start_nodes
from geotruss_core.truss.phase_solve import ConfigSolution
from geotruss_core.truss.tasks import InputMode, task_achievement

from ..planning.core import PlannerOptions, SolvedPlan
from .json_values import json_array, json_number
from .support_solve import SupportSolve, solve_top_configuration, solve_wall_configuration

MODES: tuple[InputMode, ...] = (InputMode.WHEEL, InputMode.SHAPE, InputMode.AUGMENTED)
PHASE_ORDER: tuple[ContactPhase, ...] = (
    ContactPhase.GROUND,
    ContactPhase.FRONT_WALL,
    ContactPhase.FRONT_TOP,
    ContactPhase.REAR_WALL,
    ContactPhase.TOP,
)

#: Where each support configuration comes from.
CONFIG_SOURCES: dict[ContactPhase, str] = {
    ContactPhase.GROUND: "start (nominal at the wall)",
    ContactPhase.FRONT_WALL: "wall solve from the start",
    ContactPhase.FRONT_TOP: "P2 endpoint",
    ContactPhase.REAR_WALL: "wall solve from the P3 endpoint (free lateral: also the P2 one)",
    ContactPhase.TOP: "restoration endpoint",
}

#: The plan phase whose endpoint each plan-derived configuration is taken from or solved from.
P2_PHASE = "P2_front_left_seating"
P3_PHASE = "P3_edge_clearance"
RESTORATION_PHASE = "restoration"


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
    solve: SupportSolve | None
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
            "alpha": {k: json_number(v) for k, v in self.alpha.items()},
            "beta": json_number(self.beta),
            "stroke_reserve": json_number(self.stroke_reserve),
            "rank": self.rank,
            "closure_residual": json_number(self.closure_residual),
            "contact_error": json_number(self.contact_error),
            "min_clearance": json_number(self.min_clearance),
            "nodes": json_array(self.nodes),
            "lengths": json_array(self.lengths),
            "in_morphology_set": self.in_morphology_set,
            "reason": self.reason,
            "solve": None if self.solve is None else _solve_json(self.solve),
            "eval_time_s": self.eval_time_s,
            "reached_by_feasible_plan": self.reached_by_feasible_plan,
        }


def _solve_json(solve: SupportSolve) -> dict[str, Any]:
    return {
        "success": solve.success,
        "message": solve.message,
        "mode": solve.mode,
        "target_error": json_number(solve.target_error),
        "time_s": solve.time_s,
        "attempts": list(solve.attempts),
        "lateral": solve.lateral,
        "beta_req": json_number(solve.beta_req),
    }


def evaluate_configuration(
    nodes: FloatArray,
    lengths: FloatArray,
    phase: ContactPhase,
    height: float,
    options: PlannerOptions,
    params: TrussParams = DEFAULT_PARAMS,
    *,
    source: str = "",
    solve: SupportSolve | None = None,
) -> PhaseEvaluation:
    """alpha* (three input modes), beta*, stroke reserve, rank, closure and membership of one
    support-phase configuration (its surfaces are those of ``phase``)."""
    t0 = time.perf_counter()
    surfaces = PHASE_SURFACES[phase]
    p = np.asarray(nodes, dtype=float).reshape(9, 3)
    ell = np.asarray(lengths, dtype=float)
    step = Step(height, options.wall_x)
    mem = check_membership(
        p, ell, surfaces, step, params, force_limit=options.force_limit, friction=options.friction
    )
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
        height=height,
        phase=phase,
        source=source or CONFIG_SOURCES[phase],
        surfaces=surfaces,
        nodes=p.copy(),
        lengths=ell.copy(),
        alpha=alpha,
        beta=float(beta) + 0.0,
        stroke_reserve=mem.stroke_reserve,
        rank=mem.rank,
        closure_residual=mem.closure_residual,
        contact_error=mem.contact_error,
        min_clearance=mem.min_clearance,
        in_morphology_set=bool(mem.ok),
        reason=reason,
        solve=solve,
        eval_time_s=time.perf_counter() - t0,
    )


def failed_evaluation(phase: ContactPhase, height: float, reason: str) -> PhaseEvaluation:
    """A support configuration that could not be produced or evaluated (reported, not raised)."""
    nan = float("nan")
    return PhaseEvaluation(
        height=height,
        phase=phase,
        source=CONFIG_SOURCES[phase],
        surfaces=PHASE_SURFACES[phase],
        nodes=np.full((9, 3), nan),
        lengths=np.full(21, nan),
        alpha={m.value: None for m in MODES},
        beta=nan,
        stroke_reserve=nan,
        rank=0,
        closure_residual=nan,
        contact_error=nan,
        min_clearance=nan,
        in_morphology_set=False,
        reason=reason,
        solve=None,
        eval_time_s=0.0,
    )


def _guarded(
    phase: ContactPhase, height: float, make: Callable[[], PhaseEvaluation]
) -> PhaseEvaluation:
    try:
        return make()
    except (TrussModelError, ValueError) as err:
        return failed_evaluation(phase, height, f"evaluation failed: {err}")


@dataclass(frozen=True)
class _SupportContext:
    """What every support configuration of one height is evaluated with."""

    height: float
    l_nom: FloatArray
    options: PlannerOptions
    params: TrussParams

    def evaluate(
        self, nodes: FloatArray, lengths: FloatArray, phase: ContactPhase, **kw: Any
    ) -> PhaseEvaluation:
        return evaluate_configuration(
            nodes, lengths, phase, self.height, self.options, self.params, **kw
        )

    def wall(
        self,
        phase: ContactPhase,
        nodes: FloatArray,
        lengths: FloatArray,
        alternatives: Sequence[tuple[str, FloatArray, FloatArray]] = (),
    ) -> PhaseEvaluation:
        sol, info = solve_wall_configuration(
            phase,
            self.height,
            nodes,
            lengths,
            self.l_nom,
            self.options,
            self.params,
            alternatives=alternatives,
        )
        return self.evaluate(sol.nodes, sol.lengths, phase, solve=info)

    def top(self, rest: ConfigSolution) -> PhaseEvaluation:
        """The restoration endpoint when it is in M, else the TOP support solved from it."""
        ev = self.evaluate(rest.nodes, rest.lengths, ContactPhase.TOP)
        if ev.in_morphology_set:
            return ev
        sol, info = solve_top_configuration(
            self.height, rest.nodes, rest.lengths, self.l_nom, self.options, self.params
        )
        return self.evaluate(
            sol.nodes,
            sol.lengths,
            ContactPhase.TOP,
            source=f"top re-solve from the restoration endpoint (that endpoint: {ev.reason})",
            solve=info,
        )


def _plan_prefix_feasible(plan: SolvedPlan) -> dict[str, bool]:
    """Per plan phase: every knot of it and of the phases before it is in its morphology set."""
    prefix: dict[str, bool] = {}
    ok = True
    for ph in plan.phases:
        ok = ok and all(k.membership.ok for k in ph.knots)
        prefix[ph.name] = ok
    return prefix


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
    ctx = _SupportContext(h, member_lengths(start), options, params)
    ground, front_wall, front_top, rear_wall, top = PHASE_ORDER
    out = [
        _guarded(ground, h, lambda: ctx.evaluate(start, ctx.l_nom, ground)),
        _guarded(front_wall, h, lambda: ctx.wall(front_wall, start, ctx.l_nom)),
    ]
    if plan is None:
        missing = (front_top, rear_wall, top)
        return out + [failed_evaluation(ph, h, "no plan (plan_source raised)") for ph in missing]
    by_name = {ph.name: ph for ph in plan.phases}
    p2 = by_name[P2_PHASE].endpoint.solution
    p3 = by_name[P3_PHASE].endpoint.solution
    rest = by_name[RESTORATION_PHASE].endpoint.solution
    p2_alternative = [("the P2 endpoint", p2.nodes, p2.lengths)]
    out += [
        _guarded(front_top, h, lambda: ctx.evaluate(p2.nodes, p2.lengths, front_top)),
        _guarded(rear_wall, h, lambda: ctx.wall(rear_wall, p3.nodes, p3.lengths, p2_alternative)),
        _guarded(top, h, lambda: ctx.top(rest)),
    ]
    prefix = _plan_prefix_feasible(plan)
    reached = (True, True, prefix[P2_PHASE], prefix[P3_PHASE], prefix[RESTORATION_PHASE])
    return [replace(c, reached_by_feasible_plan=r) for c, r in zip(out, reached, strict=True)]
