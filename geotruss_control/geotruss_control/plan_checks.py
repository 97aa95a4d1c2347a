"""Checks of a step plan before the controller tracks it, and the surface under each wheel.

A plan that arrives over ROS may be malformed or inconsistent (lengths that do not close on the
nodes, lengths beyond the stroke, progress values out of order); :func:`validate_plan` names the
first such reason, so the node can reject the plan and keep the last good one.
"""

from __future__ import annotations

import numpy as np

from geotruss_core.step_plan import PHASE_ORDER, StepPlan
from geotruss_core.truss.contact import Step, Surface, wheel_surface_gap
from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    N_MEMBERS,
    N_NODES,
    N_WHEELS,
    WHEEL_NODES,
    FloatArray,
    TrussModelError,
    TrussParams,
)
from geotruss_core.truss.kinematics import member_lengths

from .errors import PlanError

__all__ = [
    "N_PHASES",
    "PLAN_CLOSURE_TOL",
    "PLAN_STROKE_TOL",
    "classify_wheel",
    "plan_knot_surfaces",
    "validate_plan",
]

#: Plan consistency: max |member_lengths(nodes) - lengths| of a knot [m].
PLAN_CLOSURE_TOL = 0.002
#: Plan stroke tolerance: lengths may exceed the stroke by at most this [m].
PLAN_STROKE_TOL = 0.001
N_PHASES = len(PHASE_ORDER)


def classify_wheel(
    nodes: FloatArray, wheel: int, step: Step, threshold: float, params: TrussParams
) -> Surface:
    """Surface a wheel of a configuration touches (rim gap below ``threshold``), else NONE."""
    c = np.asarray(nodes, dtype=float).reshape(N_NODES, 3)[WHEEL_NODES[wheel]]
    r = params.wheel_radius
    best, gap_best = Surface.NONE, threshold
    candidates = []
    if c[0] <= step.wall_x:
        candidates.append(Surface.GROUND)
    if c[0] >= step.wall_x - r * 0.5:
        candidates.append(Surface.TOP)
    if c[2] - r < step.height and c[0] <= step.wall_x:
        candidates.append(Surface.WALL)
    for s in candidates:
        gap = abs(wheel_surface_gap(nodes, wheel, s, step, params))
        if gap < gap_best:
            best, gap_best = s, gap
    return best


def plan_knot_surfaces(
    plan: StepPlan, threshold: float, params: TrussParams = DEFAULT_PARAMS
) -> list[tuple[Surface, ...]]:
    """Per flattened knot the surface under each wheel: the plan's knot_surfaces when given,
    else classified from the knot geometry and the plan's step (rim gap < ``threshold``)."""
    out: list[tuple[Surface, ...]] = []
    step = None
    for ph in plan.phases:
        if ph.knot_surfaces:
            out.extend(tuple(Surface(int(v)) for v in ks) for ks in ph.knot_surfaces)
            continue
        if step is None:
            try:
                step = Step(plan.target_height, plan.step_distance)
            except TrussModelError as err:
                raise PlanError(f"plan step is invalid: {err}") from err
        for k in ph.knots:
            out.append(
                tuple(classify_wheel(k.nodes, w, step, threshold, params) for w in range(N_WHEELS))
            )
    return out


def validate_plan(plan: StepPlan, params: TrussParams = DEFAULT_PARAMS) -> None:
    """Raise :class:`PlanError` naming the first reason a plan cannot be tracked.

    Checks: five phases in PHASE_ORDER; every phase has >= 1 knot, as many knot_progress values,
    finite and strictly increasing in (0, 1]; knot_surfaces empty or one 4-tuple of valid Surface
    values per knot; every configuration (nominal, endpoints, knots) finite, (9, 3)/(21,), within
    the stroke (+-1 mm) and closed (|member_lengths(nodes) - lengths| <= 2 mm); primitives
    (21, 4) finite.
    """
    if not isinstance(plan, StepPlan):
        raise PlanError(f"expected a StepPlan, got {type(plan).__name__}")
    b = np.asarray(plan.primitives)
    if b.shape != (N_MEMBERS, 4) or not np.all(np.isfinite(b)):
        raise PlanError(f"primitives must be a finite (21, 4) array, got shape {b.shape}")
    if len(plan.phases) != N_PHASES:
        raise PlanError(
            f"plan must have {N_PHASES} phases ({', '.join(PHASE_ORDER)}), got {len(plan.phases)}"
        )
    lo, hi = params.length_min - PLAN_STROKE_TOL, params.length_max + PLAN_STROKE_TOL

    def check_config(where: str, nodes: FloatArray, lengths: FloatArray) -> None:
        n = np.asarray(nodes, dtype=float)
        ln = np.asarray(lengths, dtype=float)
        if n.shape != (N_NODES, 3) or ln.shape != (N_MEMBERS,):
            raise PlanError(
                f"{where}: nodes/lengths must have shapes (9, 3)/(21,), got {n.shape}/{ln.shape}"
            )
        if not (np.all(np.isfinite(n)) and np.all(np.isfinite(ln))):
            raise PlanError(f"{where}: non-finite node positions or lengths")
        bad = np.flatnonzero((ln < lo) | (ln > hi))
        if bad.size:
            i = int(bad[0])
            raise PlanError(
                f"{where}: member {i} length {ln[i]:.4f} m outside the stroke "
                f"[{params.length_min:.4f}, {params.length_max:.4f}] m"
            )
        gap = float(np.max(np.abs(member_lengths(n) - ln)))
        if gap > PLAN_CLOSURE_TOL:
            raise PlanError(
                f"{where}: lengths do not match the node positions "
                f"(max mismatch {gap * 1e3:.1f} mm > {PLAN_CLOSURE_TOL * 1e3:.0f} mm)"
            )

    check_config("nominal", plan.nominal.nodes, plan.nominal.lengths)
    for p, ph in enumerate(plan.phases):
        where = f"phase {p} ({ph.name})"
        if ph.name != PHASE_ORDER[p]:
            raise PlanError(f"{where}: expected phase name {PHASE_ORDER[p]!r}")
        nk = len(ph.knots)
        if nk == 0:
            raise PlanError(f"{where}: no knots")
        s = np.asarray(ph.knot_progress, dtype=float)
        if s.shape != (nk,):
            raise PlanError(f"{where}: {nk} knots but knot_progress has shape {s.shape}")
        if (
            not np.all(np.isfinite(s))
            or s[0] <= 0.0
            or s[-1] > 1.0 + 1e-9
            or np.any(np.diff(s) <= 0.0)
        ):
            raise PlanError(
                f"{where}: knot_progress must be finite, strictly increasing, "
                f"in (0, 1]; got {np.round(s, 4).tolist()}"
            )
        if ph.knot_surfaces:
            if len(ph.knot_surfaces) != nk:
                raise PlanError(f"{where}: {nk} knots but {len(ph.knot_surfaces)} knot_surfaces")
            for i, ks in enumerate(ph.knot_surfaces):
                if len(ks) != N_WHEELS or any(int(v) not in (0, 1, 2, 3) for v in ks):
                    raise PlanError(f"{where}: knot {i} surfaces {ks!r} are not 4 Surface values")
        check_config(f"{where} endpoint", ph.endpoint.nodes, ph.endpoint.lengths)
        for i, k in enumerate(ph.knots):
            check_config(f"{where} knot {i}", k.nodes, k.lengths)
