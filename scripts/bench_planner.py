#!/usr/bin/env python3
"""Benchmark: Primitive (projection + recompute of failing phases) against Full for a sweep of
target heights from each source height, evaluations and wall time measured in the same run.

    .venv/bin/python scripts/bench_planner.py [--repeat N] [--sweep SRC:LO:HI:STEP ...]

Prints one table row per transfer (ratios Primitive/Full, feasibility, recomputed phases and
why), writes docs/data/transfer_benchmark.json and docs/figures/transfer_cost.png (cost against
the height gap).  Progress goes to stderr.  Default sweeps: source 0.10 m to 0.05..0.15 m and
source 0.20 m to 0.15..0.30 m.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from geotruss_core.truss.phase_solve import BARRIER_STRATEGIES
from geotruss_planner.figures import (
    PlanCache,
    TransferMeasurement,
    fmt_height,
    log,
    measure_transfer,
    short_failure,
)
from geotruss_planner.planning.core import PlannerOptions, plan_full, project_plan

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SWEEPS = ("0.10:0.05:0.15:0.0125", "0.20:0.15:0.30:0.025")


def parse_sweep(text: str) -> tuple[float, list[float]]:
    try:
        src, lo, hi, step = (float(v) for v in text.split(":"))
    except ValueError as err:
        raise argparse.ArgumentTypeError(
            f"sweep must be SRC:LO:HI:STEP in m, got {text!r}"
        ) from err
    if not (step > 0 and hi >= lo > 0 and src > 0):
        raise argparse.ArgumentTypeError(f"sweep needs SRC > 0, 0 < LO <= HI, STEP > 0: {text!r}")
    n = int(round((hi - lo) / step)) + 1
    return src, [round(lo + i * step, 6) for i in range(n)]


def measure(
    cache: PlanCache,
    src_h: float,
    target: float,
    opt: PlannerOptions,
    repeat: int,
    full_opt: PlannerOptions | None = None,
) -> tuple[TransferMeasurement, float, float]:
    """One transfer; with ``repeat`` > 1 the wall times are the best of ``repeat`` runs of each
    method (evaluations are deterministic and taken from the first run).  ``full_opt``: Full's
    options (default ``opt``)."""
    full_opt = full_opt or opt
    src = cache.source_for(src_h, target)
    m = measure_transfer(src, target, opt, full_opt)
    tp, tf = m.primitive.time_s, m.full.time_s
    for _ in range(repeat - 1):
        tp = min(tp, project_plan(src, target, opt).time_s)
        tf = min(tf, plan_full(target, full_opt, src.params).time_s)
    return m, tp, tf


def row(m: TransferMeasurement, tp: float, tf: float) -> dict[str, Any]:
    d = m.to_json()
    d["primitive"]["time_best_s"] = tp
    d["full"]["time_best_s"] = tf
    d["time_ratio_best"] = tp / max(tf, 1e-12)
    d["primitive"]["short_failure"] = short_failure(m.primitive)
    d["full"]["short_failure"] = short_failure(m.full)
    return d


def print_table(rows: Sequence[dict[str, Any]]) -> None:
    hdr = (
        f"{'src':>5} {'target':>7} {'gap':>7} | {'prim ev':>7} {'full ev':>7} "
        f"{'ev ratio':>8} | {'prim s':>6} {'full s':>6} {'t ratio':>7} | "
        f"{'prim':>5} {'full':>5} | recomputed"
    )
    print(hdr)
    print("-" * len(hdr))
    for r in rows:
        p, f = r["primitive"], r["full"]
        rec = (
            "; ".join(
                f"{x['phase'].split('_')[0]} ({x['reason'].removeprefix('projection failed: ')})"
                for x in r["recomputed"]
            )
            or "-"
        )
        print(
            f"{r['source_height']:5.3f} {r['target_height']:7.4f} {r['height_gap']:+7.4f} | "
            f"{p['objective_evaluations']:7d} {f['objective_evaluations']:7d} "
            f"{r['evaluation_ratio']:8.3f} | {p['time_best_s']:6.2f} {f['time_best_s']:6.2f} "
            f"{r['time_ratio_best']:7.3f} | {'ok' if p['feasible'] else 'FAIL':>5} "
            f"{'ok' if f['feasible'] else 'FAIL':>5} | {rec}"
        )


def plot_cost(rows: Sequence[dict[str, Any]], path: Path) -> None:
    """Objective evaluations and Primitive/Full ratios against the signed height gap."""
    fig, (ax, axr) = plt.subplots(1, 2, figsize=(15.5, 5.2))
    sources = sorted({r["source_height"] for r in rows})
    colours = dict(zip(sources, ("#1f77b4", "#d62728", "#2ca02c", "#9467bd"), strict=False))
    for s in sources:
        rs = sorted((r for r in rows if r["source_height"] == s), key=lambda r: r["height_gap"])
        gap = np.array([r["height_gap"] for r in rs])
        c = colours[s]
        for key, ls, mk, name in (
            ("primitive", "-", "o", "Primitive"),
            ("full", "--", "s", "Full"),
        ):
            ev = np.array([r[key]["objective_evaluations"] for r in rs])
            ok = np.array([r[key]["feasible"] for r in rs])
            note = "" if rs[0]["source_feasible"] else " (source plan infeasible)"
            ax.plot(
                gap,
                ev,
                ls,
                color=c,
                lw=1.3,
                alpha=0.8,
                label=f"{name}, source {fmt_height(s)} m{note}",
            )
            ax.scatter(gap[ok], ev[ok], marker=mk, color=c, s=36, zorder=3)
            ax.scatter(
                gap[~ok],
                ev[~ok],
                marker=mk,
                facecolors="white",
                edgecolors=c,
                s=36,
                zorder=3,
                linewidths=1.4,
            )
        er = np.array([r["evaluation_ratio"] for r in rs])
        tr = np.array([r["time_ratio_best"] for r in rs])
        pok = np.array([r["primitive"]["feasible"] for r in rs])
        axr.plot(gap, er, "-o", color=c, ms=5, label=f"evaluations, source {fmt_height(s)} m")
        axr.plot(gap, tr, ":^", color=c, ms=5, label=f"wall time, source {fmt_height(s)} m")
        axr.scatter(gap[~pok], er[~pok], marker="x", color="k", s=60, zorder=4)
    ax.scatter(
        [], [], marker="o", facecolors="white", edgecolors="k", label="open marker: infeasible"
    )
    ax.set_xlabel("height gap H - H0 [m]")
    ax.set_ylabel("objective evaluations (all phases)")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Planning cost against the height gap", fontsize=11)
    axr.axhline(1.0, color="k", lw=0.8)
    axr.axhline(1 - 0.637, color="grey", lw=0.8, ls="--")
    axr.text(
        axr.get_xlim()[1],
        1 - 0.637,
        "issue target 0.363 ",
        va="bottom",
        ha="right",
        fontsize=7,
        color="grey",
    )
    axr.scatter([], [], marker="x", color="k", label="Primitive plan infeasible")
    axr.set_xlabel("height gap H - H0 [m]")
    axr.set_ylabel("Primitive / Full")
    axr.grid(True, alpha=0.3)
    axr.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    axr.set_title("Primitive / Full ratios (same run; < 1: Primitive cheaper)", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument(
        "--sweep",
        type=parse_sweep,
        nargs="+",
        default=None,
        metavar="SRC:LO:HI:STEP",
        help=f"sweeps (default {' '.join(DEFAULT_SWEEPS)})",
    )
    ap.add_argument("--repeat", type=int, default=1, help="best-of-N wall times (default 1)")
    ap.add_argument("--force-limit", type=float, default=None, help="member force limit [N]")
    ap.add_argument(
        "--support-distance",
        type=float,
        default=None,
        help="m the centre of mass stays inside a three-wheel support (default: the "
        "planner's, 0.035)",
    )
    ap.add_argument(
        "--full-barrier",
        choices=BARRIER_STRATEGIES,
        default=None,
        help="IPOPT barrier strategy of Full's knot-after-knot solves only "
        "(default: the planner's continuation_barrier, monotone; the source and "
        "Primitive keep it; projection warm starts always use adaptive)",
    )
    ap.add_argument("--json", type=Path, default=ROOT / "docs/data/transfer_benchmark.json")
    ap.add_argument("--plot", type=Path, default=ROOT / "docs/figures/transfer_cost.png")
    ap.add_argument(
        "--replot", action="store_true", help="only redraw the plot from the existing --json file"
    )
    args = ap.parse_args(argv)
    if args.replot:
        plot_cost(json.loads(args.json.read_text())["transfers"], args.plot)
        log(f"wrote {args.plot}")
        return 0
    if args.repeat < 1:
        ap.error("--repeat must be >= 1")
    sweeps = args.sweep or [parse_sweep(s) for s in DEFAULT_SWEEPS]
    opt = PlannerOptions()
    if args.force_limit is not None:
        opt = replace(opt, force_limit=args.force_limit)
    if args.support_distance is not None:
        opt = replace(opt, support_distance=args.support_distance)
    full_opt = opt
    if args.full_barrier is not None:
        full_opt = replace(opt, continuation_barrier=args.full_barrier)
    cache = PlanCache(opt)
    t0 = time.perf_counter()
    rows = []
    for src_h, targets in sweeps:
        for h in targets:
            log(f"transfer {src_h:.3f} -> {h:.4f} m ...")
            m, tp, tf = measure(cache, src_h, h, opt, args.repeat, full_opt)
            rows.append(row(m, tp, tf))
            log(
                f"  evaluations {m.primitive.stats.objective_evaluations} / "
                f"{m.full.stats.objective_evaluations}, time {tp:.2f} / {tf:.2f} s, feasible "
                f"{m.primitive.feasible} / {m.full.feasible}"
            )
    print_table(rows)
    sources = []
    for src_h, _ in sweeps:
        sp = cache.source(src_h)
        sources.append(
            {
                "height": sp.height,
                "feasible": sp.feasible,
                "failure": short_failure(sp),
                "objective_evaluations": sp.stats.objective_evaluations,
                "time_s": sp.time_s,
                "alternates": [
                    {
                        "name": ph.name,
                        "feasible": ph.feasible,
                        "failure": ph.failure(),
                        "objective_evaluations": ph.stats.objective_evaluations,
                    }
                    for ph in sp.alternates
                ],
            }
        )
        state = "feasible" if sp.feasible else f"INFEASIBLE ({short_failure(sp)})"
        alt = ""
        if sp.alternates:
            ok = all(ph.feasible for ph in sp.alternates)
            alt = (
                f"; the other rear recovery (for targets across the switch): "
                f"{'feasible' if ok else 'infeasible'}, "
                f"{sp.alternate_stats.objective_evaluations} evaluations"
            )
        print(
            f"source {sp.height:.3f} m: {state}, {sp.stats.objective_evaluations} evaluations{alt}"
        )
    doc = {
        "description": "Primitive (projection, failing phases recomputed) vs Full (every phase "
        "recomputed from the nominal morphology); objective evaluations are IPOPT's n_call_nlp_f "
        "summed over every solve (failed projections included); times are synthesis wall time "
        "(best of 'repeat'), both methods run one after the other in the same process.",
        "generated_by": "scripts/bench_planner.py",
        "generated_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "host": {
            "python": platform.python_version(),
            "machine": platform.machine(),
            "cpus": os.cpu_count(),
        },
        "repeat": args.repeat,
        "options": {k: getattr(opt, k) for k in opt.__dataclass_fields__},
        "full_options": {k: getattr(full_opt, k) for k in full_opt.__dataclass_fields__},
        "sources": sources,
        "transfers": rows,
        "total_time_s": time.perf_counter() - t0,
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(doc, indent=2) + "\n")
    args.plot.parent.mkdir(parents=True, exist_ok=True)
    plot_cost(rows, args.plot)
    log(f"wrote {args.json} and {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
