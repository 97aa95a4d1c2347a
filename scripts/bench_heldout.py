#!/usr/bin/env python3
"""Held-out transfer sweep: Primitive against Full at its best and the paper-style Full, in one
run, on heights that tuned nothing.

    .venv/bin/python scripts/bench_heldout.py [--sources 0.10 0.20] [--lo 0.05] [--hi 0.28]
        [--step 0.005] [--json docs/data/heldout_sweep.json]

For each source height the source library (source plan and, where a target needs it, its
alternates: the other rear-recovery outcome) is solved ahead of time; its cost is reported on
its own and amortised over the transfers that used it, never added to a transfer.  Each target
is then planned by

* Primitive: projection of the source (failed projections, recomputed and widened phases
  counted);
* Full at its best (``core.plan_full_best``): every phase from the nominal morphology, each knot
  warm-started from the previous one (primal and dual, secant predictor, the projection's
  barrier and bound pushes, same tolerances);
* Full, paper-style (``core.plan_full``): the same, each knot cold from the previous primal point.

Full does not depend on the source, so each Full plan is solved once per target and compared
with every source's Primitive plan.  Times are wall times in this process, the three methods one
after the other per target.  The summary covers held-out transfers (target not a tuning height,
TUNING_HEIGHTS) that Primitive plans: median and worst evaluation and time ratios against each
Full wherever that Full plans too, and the share of phases projected.  The paper's two transfers
(0.10 -> 0.075 m; 0.20 -> 0.30 m at a 1.5 cm support distance, with the alternates' cost both
amortised and as paid by a first request) are rows beside it (``--paper-rows``, default on).
A sample of plans (every ``--sample-every``-th held-out transfer) is written with every knot's
nodes and lengths, for tests/planner/test_heldout_plans.py to re-check independently.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from geotruss_planner.figures import log, short_failure
from geotruss_planner.planning.core import (
    PlannerOptions,
    SolvedPlan,
    full_best_options,
    needs_alternates,
    plan_full,
    plan_full_best,
    plan_source,
    project_plan,
    with_alternates,
)

ROOT = Path(__file__).resolve().parents[1]
#: heights the planner's settings were chosen on (tests/planner/test_core.py): never judged here
TUNING_HEIGHTS = (0.075, 0.10, 0.20, 0.30)
METHODS = ("primitive", "full_best", "full")


def is_tuning(h: float) -> bool:
    return any(abs(h - t) < 1e-9 for t in TUNING_HEIGHTS)


class Library:
    """Source libraries by height, solved ahead of the transfers, with their cost and uses."""

    def __init__(self, opt: PlannerOptions, skip_alternates: Sequence[float] = ()) -> None:
        self.opt = opt
        self.skip_alternates = {round(h, 6) for h in skip_alternates}
        self.plans: dict[float, SolvedPlan] = {}
        self.uses: dict[float, int] = {}
        self.alternate_uses: dict[float, int] = {}

    def prepare(self, h0: float, targets: Sequence[float]) -> SolvedPlan:
        """Solve the library at ``h0`` ahead of the transfers: the source plan and, when any
        target lies across the rear-recovery switch, its alternates."""
        key = round(h0, 6)
        log(f"library: source solve at {key:.3f} m ...")
        plan = plan_source(key, self.opt)
        if key not in self.skip_alternates and any(needs_alternates(plan, h) for h in targets):
            log(f"library: alternates at {key:.3f} m ...")
            plan = with_alternates(plan)
        self.plans[key] = plan
        self.uses[key] = 0
        self.alternate_uses[key] = 0
        return plan

    def get(self, h0: float, target: float) -> SolvedPlan:
        """The library at ``h0`` for one transfer to ``target`` (counted as a use)."""
        key = round(h0, 6)
        plan = self.plans[key]
        self.uses[key] += 1
        self.alternate_uses[key] += int(_uses_alternates(plan, target))
        return plan

    def to_json(self) -> list[dict[str, Any]]:
        out = []
        for h, p in self.plans.items():
            n, na = self.uses[h], self.alternate_uses[h]
            alt_ev = p.alternate_stats.objective_evaluations
            alt_t = sum(ph.stats.time_s for ph in p.alternates)
            out.append(
                {
                    "height": h,
                    "feasible": p.feasible,
                    "failure": short_failure(p),
                    "source_objective_evaluations": p.stats.objective_evaluations,
                    "source_time_s": p.time_s - alt_t if p.alternates else p.time_s,
                    "alternates": [
                        {
                            "name": ph.name,
                            "feasible": ph.feasible,
                            "objective_evaluations": ph.stats.objective_evaluations,
                        }
                        for ph in p.alternates
                    ],
                    "alternates_objective_evaluations": alt_ev,
                    "alternates_solve_time_s": alt_t,
                    "transfers_served": n,
                    "transfers_served_by_alternates": na,
                    "amortised_objective_evaluations_per_transfer": (
                        p.stats.objective_evaluations + alt_ev
                    )
                    / max(n, 1),
                }
            )
        return out


def _uses_alternates(source: SolvedPlan, target: float) -> bool:
    from geotruss_planner.planning.core import crosses_outcome

    alt = source.alternates
    return bool(alt) and crosses_outcome(source, target) and all(ph.feasible for ph in alt)


def method_json(plan: SolvedPlan) -> dict[str, Any]:
    s = plan.stats
    knots = [k for ph in plan.phases for k in ph.knots]
    return {
        "feasible": plan.feasible,
        "failure": short_failure(plan),
        "objective_evaluations": s.objective_evaluations,
        "iterations": s.iterations,
        "solves": s.solves,
        "time_s": plan.time_s,
        "phase_methods": {ph.name: ph.method for ph in plan.phases},
        "phase_reasons": {ph.name: ph.reason for ph in plan.phases if ph.reason},
        "phase_objective_evaluations": {
            ph.name: ph.stats.objective_evaluations for ph in plan.phases
        },
        "knots": len(knots),
        "knots_in_M": sum(1 for k in knots if k.solution.success and k.membership.ok),
    }


def plan_knots(plan: SolvedPlan) -> list[dict[str, Any]]:
    """Every knot of a plan: phase, progress, support surfaces, nodes (9, 3) and lengths (21,)."""
    return [
        {
            "phase": ph.name,
            "s": k.spec.s,
            "surfaces": [int(v) for v in k.spec.surfaces],
            "nodes": np.round(k.solution.nodes, 12).tolist(),
            "lengths": np.round(k.solution.lengths, 12).tolist(),
        }
        for ph in plan.phases
        for k in ph.knots
    ]


def ratios(prim: SolvedPlan, base: SolvedPlan) -> dict[str, float]:
    return {
        "evaluation_ratio": prim.stats.objective_evaluations
        / max(base.stats.objective_evaluations, 1),
        "time_ratio": prim.time_s / max(base.time_s, 1e-12),
    }


def summarise(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Median and worst ratios over held-out transfers that Primitive plans."""
    held = [r for r in rows if r["held_out"] and r["primitive"]["feasible"]]
    out: dict[str, Any] = {
        "held_out_transfers": sum(1 for r in rows if r["held_out"]),
        "held_out_transfers_primitive_plans": len(held),
        "held_out_targets_primitive_plans": sorted({r["target_height"] for r in held}),
    }
    phases = [m for r in held for m in r["primitive"]["phase_methods"].values()]
    out["share_of_phases_projected"] = phases.count("projected") / max(len(phases), 1)
    out["transfers_all_projected"] = sum(
        1 for r in held if set(r["primitive"]["phase_methods"].values()) == {"projected"}
    )
    out["knots_in_M"] = {
        m: [
            sum(r[m]["knots_in_M"] for r in rows if r[m]["feasible"]),
            sum(r[m]["knots"] for r in rows if r[m]["feasible"]),
        ]
        for m in METHODS
    }
    for r in held:  # the cheaper feasible Full at each target: Full with the better setting
        fulls = [r[m] for m in ("full_best", "full") if r[m]["feasible"]]
        if fulls:
            best = min(fulls, key=lambda f: f["objective_evaluations"])
            r["full_better"] = {
                "feasible": True,
                "objective_evaluations": best["objective_evaluations"],
                "time_s": best["time_s"],
            }
            r["vs_full_better"] = {
                "evaluation_ratio": r["primitive"]["objective_evaluations"]
                / max(best["objective_evaluations"], 1),
                "time_ratio": r["primitive"]["time_s"] / max(best["time_s"], 1e-12),
            }
        else:
            r["full_better"] = {"feasible": False}
    for base in ("full_best", "full", "full_better"):
        both = [r for r in held if r[base]["feasible"]]
        ev = [r[f"vs_{base}"]["evaluation_ratio"] for r in both]
        tr = [r[f"vs_{base}"]["time_ratio"] for r in both]
        out[f"vs_{base}"] = {
            "transfers_both_plan": len(both),
            "transfers_baseline_fails": len(held) - len(both),
            "evaluation_ratio_median": statistics.median(ev) if ev else None,
            "evaluation_ratio_worst": max(ev) if ev else None,
            "time_ratio_median": statistics.median(tr) if tr else None,
            "time_ratio_worst": max(tr) if tr else None,
        }
    return out


def transfer_row(
    h0: float, h: float, src: SolvedPlan, prim: SolvedPlan, fulls: dict[str, SolvedPlan]
) -> dict[str, Any]:
    row: dict[str, Any] = {
        "source_height": h0,
        "target_height": h,
        "height_gap": round(h - h0, 6),
        "held_out": not is_tuning(h),
        "uses_alternates": _uses_alternates(src, h),
        "primitive": method_json(prim),
    }
    for m, plan in fulls.items():
        row[m] = method_json(plan)
        row[f"vs_{m}"] = ratios(prim, plan)
    return row


def print_rows(rows: Sequence[dict[str, Any]]) -> None:
    hdr = (
        f"{'src':>5} {'target':>6} {'held':>4} | {'prim':>6} {'best':>6} {'paper':>6} | "
        f"{'ev/best':>7} {'ev/pap':>7} | {'t/best':>6} {'t/pap':>6} | feasible P/B/F | "
        "Primitive's phases"
    )
    print(hdr)
    print("-" * len(hdr))
    for r in rows:
        p, b, f = r["primitive"], r["full_best"], r["full"]
        rec = [n.split("_")[0] for n, m in p["phase_methods"].items() if m != "projected"]
        ok = "/".join("y" if x["feasible"] else "n" for x in (p, b, f))
        print(
            f"{r['source_height']:5.3f} {r['target_height']:6.3f} "
            f"{'yes' if r['held_out'] else 'TUNE':>4} | {p['objective_evaluations']:6d} "
            f"{b['objective_evaluations']:6d} {f['objective_evaluations']:6d} | "
            f"{r['vs_full_best']['evaluation_ratio']:7.3f} {r['vs_full']['evaluation_ratio']:7.3f}"
            f" | {r['vs_full_best']['time_ratio']:6.3f} {r['vs_full']['time_ratio']:6.3f} | "
            f"{ok:>14} | {'recomputed ' + ','.join(rec) if rec else 'all projected'}"
        )


def print_summary(s: dict[str, Any]) -> None:
    print(
        f"held-out transfers: {s['held_out_transfers']}, Primitive plans "
        f"{s['held_out_transfers_primitive_plans']} "
        f"({len(s['held_out_targets_primitive_plans'])} distinct targets); phases projected "
        f"{100 * s['share_of_phases_projected']:.1f} %; all projected in "
        f"{s['transfers_all_projected']}"
    )
    for base, name in (
        ("full_best", "Full at its best (headline)"),
        ("full", "paper-style Full"),
        ("full_better", "the cheaper feasible Full at each target"),
    ):
        v = s[f"vs_{base}"]
        if v["evaluation_ratio_median"] is None:
            print(f"  vs {name}: no transfer where both plan")
            continue
        print(
            f"  vs {name}: {v['transfers_both_plan']} transfers where both plan "
            f"({v['transfers_baseline_fails']} where only Primitive plans); evaluation ratio "
            f"median {v['evaluation_ratio_median']:.3f}, worst {v['evaluation_ratio_worst']:.3f};"
            f" time ratio median {v['time_ratio_median']:.3f}, worst "
            f"{v['time_ratio_worst']:.3f}"
        )
    print(
        "  knots in M (feasible plans): "
        + ", ".join(f"{m} {a}/{b}" for m, (a, b) in s["knots_in_M"].items())
    )


def paper_rows(opt: PlannerOptions) -> list[dict[str, Any]]:
    """The paper's two transfers, each with its own library (0.30 m at a 1.5 cm support)."""
    out = []
    for h0, h, dist in ((0.10, 0.075, None), (0.20, 0.30, 0.015)):
        o = opt if dist is None else replace(opt, support_distance=dist)
        log(f"paper row {h0:.2f} -> {h:.3f} m (support distance {o.support_distance} m) ...")
        src = plan_source(h0, o)
        alt_ev, alt_t = 0, 0.0
        if needs_alternates(src, h):
            t0 = time.perf_counter()
            src = with_alternates(src)
            alt_ev, alt_t = src.alternate_stats.objective_evaluations, time.perf_counter() - t0
        prim = project_plan(src, h, o)
        fulls = {"full_best": plan_full_best(h, o), "full": plan_full(h, o)}
        row = transfer_row(h0, h, src, prim, fulls)
        row["support_distance"] = o.support_distance
        row["alternates_objective_evaluations"] = alt_ev
        row["alternates_time_s"] = alt_t
        paid = prim.stats.objective_evaluations + alt_ev
        row["first_request_paying_alternates"] = {
            "objective_evaluations": paid,
            "time_s": prim.time_s + alt_t,
            **{
                f"vs_{m}": {
                    "evaluation_ratio": paid / max(p.stats.objective_evaluations, 1),
                    "time_ratio": (prim.time_s + alt_t) / max(p.time_s, 1e-12),
                }
                for m, p in fulls.items()
            },
        }
        out.append(row)
        log(
            f"  Primitive {prim.stats.objective_evaluations} (+ alternates {alt_ev}), Full at "
            f"its best {fulls['full_best'].stats.objective_evaluations}, Full "
            f"{fulls['full'].stats.objective_evaluations}"
        )
    return out


def merge(paths: Sequence[Path], out: Path) -> int:
    """One document from sweep chunks run as separate processes (each with its own libraries,
    solved ahead of its transfers; the libraries of the first chunk that has them are kept,
    every chunk's in ``chunk_libraries``).  Transfers sorted by target and source; the
    sample plans re-picked every ``sample_every``-th held-out transfer is not possible after
    the fact, so the chunks' samples are concatenated."""
    docs = [json.loads(p.read_text()) for p in paths]
    rows = sorted(
        (r for d in docs for r in d["transfers"]),
        key=lambda r: (r["target_height"], r["source_height"]),
    )
    libs: dict[float, Any] = {}
    for d in docs:
        for lb in d["libraries"]:
            libs.setdefault(lb["height"], lb)
    for h, lb in libs.items():
        mine = [r for r in rows if abs(r["source_height"] - h) < 1e-9]
        if not lb["alternates"]:
            for r in mine:
                r["uses_alternates"] = False
        lb["transfers_served"] = len(mine)
        lb["transfers_served_by_alternates"] = sum(r["uses_alternates"] for r in mine)
        total = lb["source_objective_evaluations"] + lb["alternates_objective_evaluations"]
        lb["amortised_objective_evaluations_per_transfer"] = total / max(len(mine), 1)
        lb["note"] = (
            "every chunk solved this library once before its transfers; served and "
            "amortised counts are over all chunks' transfers"
        )
    paper = [r for d in docs for r in d["paper_rows"]]
    doc = {
        **{
            k: docs[0][k] for k in ("description", "tuning_heights", "options", "full_best_options")
        },
        "generated_by": [d["generated_by"] for d in docs],
        "merged_by": "scripts/bench_heldout.py --merge " + " ".join(str(p) for p in paths),
        "generated_at": [d["generated_at"] for d in docs],
        "host": [d["host"] for d in docs],
        "libraries": list(libs.values()),
        "chunk_libraries": [d["libraries"] for d in docs],
        "summary": summarise(rows),
        "paper_rows": paper,
        "transfers": rows,
        "sample_plans": [s for d in docs for s in d["sample_plans"]],
        "total_time_s": [d["total_time_s"] for d in docs],
    }
    print_rows(rows)
    print()
    print_summary(doc["summary"])
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=1) + "\n")
    log(f"wrote {out}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--sources", type=float, nargs="+", default=[0.10, 0.20])
    ap.add_argument("--lo", type=float, default=0.05)
    ap.add_argument("--hi", type=float, default=0.28)
    ap.add_argument("--step", type=float, default=0.005)
    ap.add_argument(
        "--sample-every",
        type=int,
        default=6,
        help="keep every knot of every N-th held-out transfer (default 6)",
    )
    ap.add_argument("--no-paper-rows", action="store_true")
    ap.add_argument(
        "--skip-alternates",
        type=float,
        nargs="*",
        default=[],
        help="sources whose alternates are not solved (a known infeasible one: its "
        "transfers across the switch recompute P4 with or without it)",
    )
    ap.add_argument("--paper-only", action="store_true", help="only the paper's two rows")
    ap.add_argument(
        "--targets",
        type=float,
        nargs="+",
        default=None,
        help="these targets instead of --lo/--hi/--step (one chunk of a sweep)",
    )
    ap.add_argument(
        "--merge",
        type=Path,
        nargs="+",
        default=None,
        help="merge chunk JSON files (same sources) into --json, summary recomputed",
    )
    ap.add_argument("--json", type=Path, default=ROOT / "docs/data/heldout_sweep.json")
    args = ap.parse_args(argv)
    if not (0 < args.lo <= args.hi and args.step > 0 and args.sample_every >= 1):
        ap.error("need 0 < --lo <= --hi, --step > 0, --sample-every >= 1")
    if args.merge:
        return merge(args.merge, args.json)
    n = int(round((args.hi - args.lo) / args.step)) + 1
    targets = [round(args.lo + i * args.step, 6) for i in range(n)]
    if args.targets:
        targets = sorted(round(h, 6) for h in args.targets)
    if args.paper_only:
        targets = []
    opt = PlannerOptions()
    lib = Library(opt, args.skip_alternates)
    t_run = time.perf_counter()
    for h0 in args.sources if targets else ():  # the libraries first: ahead of every transfer
        lib.prepare(h0, targets)
    rows, samples = [], []
    n_held = 0
    for h in targets:
        fulls: dict[str, SolvedPlan] = {}
        for h0 in args.sources:
            src = lib.get(h0, h)
            log(f"{h0:.3f} -> {h:.3f} m: Primitive ...")
            prim = project_plan(src, h, opt)
            if not fulls:  # once per target, after the first source's Primitive
                log(f"{h:.3f} m: Full at its best, then paper-style Full ...")
                fulls = {"full_best": plan_full_best(h, opt), "full": plan_full(h, opt)}
            row = transfer_row(h0, h, src, prim, fulls)
            rows.append(row)
            if row["held_out"]:
                if n_held % args.sample_every == 0:
                    samples.append(
                        {
                            "source_height": h0,
                            "target_height": h,
                            "support_distance": opt.support_distance,
                            "force_limit": opt.force_limit,
                            "friction": opt.friction,
                            "wall_x": opt.wall_x,
                            **{
                                m: {"feasible": p.feasible, "knots": plan_knots(p)}
                                for m, p in (("primitive", prim), ("full_best", fulls["full_best"]))
                            },
                        }
                    )
                n_held += 1
            p, b, f = (row[m] for m in METHODS)
            log(
                f"  evaluations {p['objective_evaluations']} / {b['objective_evaluations']} / "
                f"{f['objective_evaluations']}, feasible {p['feasible']} / {b['feasible']} / "
                f"{f['feasible']}"
            )
    paper = [] if args.no_paper_rows else paper_rows(opt)
    summary = summarise(rows)
    if rows:
        print_rows(rows)
        print()
        print_summary(summary)
    for r in paper:
        fr = r["first_request_paying_alternates"]
        print(
            f"paper row {r['source_height']:.2f} -> {r['target_height']:.3f} m "
            f"(support {r['support_distance']} m): Primitive "
            f"{r['primitive']['objective_evaluations']} / Full at its best "
            f"{r['full_best']['objective_evaluations']} / Full {r['full']['objective_evaluations']}"
            f" = {r['vs_full_best']['evaluation_ratio']:.3f} / "
            f"{r['vs_full']['evaluation_ratio']:.3f}; with the alternates paid in the request "
            f"({r['alternates_objective_evaluations']}): {fr['objective_evaluations']} = "
            f"{fr['vs_full_best']['evaluation_ratio']:.3f} / "
            f"{fr['vs_full']['evaluation_ratio']:.3f}"
        )
    for s in lib.to_json():
        print(
            f"library {s['height']:.3f} m: source {s['source_objective_evaluations']} "
            f"evaluations, alternates {s['alternates_objective_evaluations']} "
            f"({'feasible' if all(a['feasible'] for a in s['alternates']) else 'infeasible'} "
            f"at the source height), served {s['transfers_served']} transfers "
            f"({s['transfers_served_by_alternates']} from the alternates): "
            f"{s['amortised_objective_evaluations_per_transfer']:.0f} evaluations per "
            "transfer amortised"
        )
    doc = {
        "description": __doc__,
        "generated_by": "scripts/bench_heldout.py "
        + " ".join(sys.argv[1:] if argv is None else argv),
        "generated_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "host": {
            "python": platform.python_version(),
            "machine": platform.machine(),
            "cpus": os.cpu_count(),
            "load_average": os.getloadavg(),
        },
        "tuning_heights": TUNING_HEIGHTS,
        "options": {k: getattr(opt, k) for k in opt.__dataclass_fields__},
        "full_best_options": {
            k: getattr(full_best_options(opt), k) for k in opt.__dataclass_fields__
        },
        "libraries": lib.to_json(),
        "summary": summary,
        "paper_rows": paper,
        "transfers": rows,
        "sample_plans": samples,
        "total_time_s": time.perf_counter() - t_run,
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(doc, indent=1) + "\n")
    log(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
