"""``geotruss-plan``: plan a step from the command line (no ROS needed)."""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from geotruss_core.step_plan import StepPlan
from geotruss_core.truss.conditioning import plan_conditioning
from geotruss_core.truss.contact import GEOMETRIC_HEIGHT_LIMIT
from geotruss_core.truss.geometry import MEMBERS, TrussModelError

from .planning.core import (
    RECOMPUTE_POLICIES,
    PlannerError,
    PlannerOptions,
    needs_alternates,
    plan_full,
    plan_source,
    project_plan,
    to_step_plan,
    with_alternates,
)


def _height(text: str) -> float:
    try:
        v = float(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from err
    if not math.isfinite(v) or not 0 < v <= GEOMETRIC_HEIGHT_LIMIT:
        raise argparse.ArgumentTypeError(
            f"height must be finite and in (0, {GEOMETRIC_HEIGHT_LIMIT}] m, got {text}"
        )
    return v


def plan_to_json(plan: StepPlan, full_evals: int | None, full_time: float | None) -> dict[str, Any]:
    """The JSON document of a plan: phases, knots, membership, counts, times."""

    def conf(c: Any) -> dict[str, Any]:
        return {"nodes": np.round(c.nodes, 9).tolist(), "lengths": np.round(c.lengths, 9).tolist()}

    return {
        "source_height": plan.source_height,
        "target_height": plan.target_height,
        "step_distance": plan.step_distance,
        "member_force_limit": plan.member_force_limit,
        "friction": plan.friction,
        "members": MEMBERS.tolist(),
        "nominal": conf(plan.nominal),
        "primitives": np.round(plan.primitives, 9).tolist(),
        "phases": [
            {
                "name": ph.name,
                "contact_phase": ph.contact_phase,
                "method": ph.method,
                "reason": ph.reason,
                "endpoint": conf(ph.endpoint),
                "knots": [
                    conf(k) | {"s": float(s), "surfaces": list(sf)}
                    for k, s, sf in zip(ph.knots, ph.knot_progress, ph.knot_surfaces, strict=True)
                ],
                "min_load_multiplier": ph.min_load_multiplier,
                "min_stroke_reserve": ph.min_stroke_reserve,
            }
            for ph in plan.phases
        ],
        "evaluations": {
            "primitive": plan.primitive_stats.objective_evaluations,
            "full": full_evals,
        },
        "constraint_evaluations": {
            "primitive": plan.primitive_stats.constraint_evaluations,
            "full": plan.full_stats.constraint_evaluations if plan.full_stats.computed else None,
        },
        "jacobian_evaluations": {
            "primitive": plan.primitive_stats.jacobian_evaluations,
            "full": plan.full_stats.jacobian_evaluations if plan.full_stats.computed else None,
        },
        "iterations": {
            "primitive": plan.primitive_stats.iterations,
            "full": plan.full_stats.iterations if plan.full_stats.computed else None,
        },
        "time_s": {"primitive": plan.primitive_stats.synthesis_time_s, "full": full_time},
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="geotruss-plan",
        description="Solve the source traversal at H0, project its primitives to H (recomputing "
        "only phases that fail the morphology-set test), optionally run the full-recomputation "
        "baseline in the same run, and write the plan as JSON.",
        epilog="Example: geotruss-plan --source 0.10 --target 0.075 --compare-full --json p.json",
    )
    ap.add_argument("--source", type=_height, default=0.10, help="source height H0 [m]")
    ap.add_argument("--target", type=_height, required=True, help="target height H [m]")
    ap.add_argument("--compare-full", action="store_true", help="also run Full and compare")
    ap.add_argument("--json", type=Path, help="write the plan here")
    ap.add_argument("--force-limit", type=float, default=54.0, help="member force limit [N]")
    ap.add_argument("--friction", type=float, default=0.8, help="friction coefficient")
    ap.add_argument(
        "--support-distance",
        type=float,
        default=PlannerOptions.support_distance,
        help="m the centre of mass stays inside a three-wheel support (default "
        "%(default)s, from the sim, which rocked off a wheel at 0.017)",
    )
    ap.add_argument(
        "--policy",
        choices=RECOMPUTE_POLICIES,
        default="auto",
        help="recompute policy for phases that fail projection",
    )
    a = ap.parse_args(argv)
    if a.json:  # before the solve: a bad path fails now, not after it
        try:
            a.json.parent.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            ap.error(f"--json {a.json}: cannot create its directory: {err}")
    try:
        opt = PlannerOptions(
            force_limit=a.force_limit,
            friction=a.friction,
            recompute_policy=a.policy,
            support_distance=a.support_distance,
        )
        print(f"source solve at {a.source:.3f} m ...", file=sys.stderr, flush=True)
        src = plan_source(a.source, opt)
        if not src.feasible:
            bad = next(p for p in src.phases if not p.feasible)
            print(
                f"error: source plan at {a.source:.3f} m infeasible: {bad.name}: {bad.failure()}",
                file=sys.stderr,
            )
            return 1
        print(
            f"  {src.stats.objective_evaluations} objective evaluations, {src.time_s:.2f} s",
            file=sys.stderr,
        )
        library = {
            "source_objective_evaluations": src.stats.objective_evaluations,
            "source_time_s": src.time_s,
            "alternates_objective_evaluations": 0,
            "alternates_time_s": 0.0,
        }
        if needs_alternates(src, a.target):
            print(
                f"  {a.target:.3f} m has the other rear-recovery outcome: solving it at "
                f"{a.source:.3f} m too ...",
                file=sys.stderr,
                flush=True,
            )
            t_src = src.time_s
            src = with_alternates(src)
            alt = src.alternates
            library["alternates_objective_evaluations"] = src.alternate_stats.objective_evaluations
            library["alternates_time_s"] = src.time_s - t_src
            state = "feasible" if all(p.feasible for p in alt) else "infeasible"
            print(
                f"  {src.alternate_stats.objective_evaluations} objective evaluations, {state}",
                file=sys.stderr,
            )
        t0 = time.perf_counter()
        tgt = project_plan(src, a.target, opt)
        print(
            f"primitive (projection) to {a.target:.3f} m: "
            f"{tgt.stats.objective_evaluations} evaluations, {time.perf_counter() - t0:.2f} s",
            file=sys.stderr,
        )
        full = plan_full(a.target, opt) if a.compare_full else None
    except (PlannerError, TrussModelError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    plan = to_step_plan(tgt, a.source, full)
    for ph in tgt.phases:
        why = f"  ({ph.reason})" if ph.reason else ""
        ok = "ok" if ph.feasible else f"INFEASIBLE: {ph.failure()}"
        print(f"  {ph.name:24s} {ph.method:10s} {ok}{why}")
    if full is not None:
        ep, ef = tgt.stats.objective_evaluations, full.stats.objective_evaluations
        print(
            f"objective evaluations: primitive {ep}, full {ef} "
            f"({100 * (1 - ep / ef):.1f}% fewer); time: primitive {tgt.time_s:.2f} s, full "
            f"{full.time_s:.2f} s ({100 * (1 - tgt.time_s / full.time_s):.1f}% less); "
            f"full feasible: {full.feasible}"
        )
    print(f"plan feasible: {tgt.feasible}")
    cond = plan_conditioning([k.nodes for ph in plan.phases for k in ph.knots])
    for w in cond.warnings():
        print(f"warning: {w}", file=sys.stderr)
    if a.json:
        doc = plan_to_json(
            plan, full.stats.objective_evaluations if full else None, full.time_s if full else None
        )
        doc["feasible"] = {"primitive": tgt.feasible, "full": full.feasible if full else None}
        # the source library this run solved before the projection: its cost is not in
        # evaluations.primitive (the transfer's own solves, failed attempts included); a
        # planner node solves it once at start-up and shares it between requests
        doc["library"] = library
        doc["conditioning"] = asdict(cond)
        a.json.write_text(json.dumps(doc, indent=1))
        print(f"wrote {a.json}")
    return 0 if tgt.feasible else 1


if __name__ == "__main__":
    raise SystemExit(main())
