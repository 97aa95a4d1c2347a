#!/usr/bin/env python3
"""IPOPT options tried on the knot NLPs of one projected transfer, replayed on the same inputs.

    .venv/bin/python scripts/replay_knot_solves.py [--source 0.10] [--target 0.08] [--reps 3]
        [--json docs/data/knot_solve_replay.json]

Records every solve_configuration call of one projection (problem and initial point, the
secant-predicted warm start as the planner made it), then solves exactly those problems again
with each option set below (fresh NLP instances), best of ``--reps`` CPU times
(time.process_time), and counts evaluations, iterations and successes.  Replaying the same
inputs isolates the per-iteration cost of an option from its effect on the knot chain: a real
projection feeds each knot's solution into the next knot's start, so an option can also change
how many iterations the chain takes (run the planner itself for that).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import geotruss_core.truss.phase_solve as ps
import geotruss_planner.planning.core as core

ROOT = Path(__file__).resolve().parents[1]
NOSCALE = {"ipopt.mumps_permuting_scaling": 0, "ipopt.mumps_scaling": 0}
TRIALS: dict[str, dict[str, Any]] = {
    "default (the planner's)": {},
    "MUMPS scaling off": NOSCALE,
    "MUMPS scaling off, AMF ordering": {**NOSCALE, "ipopt.mumps_pivot_order": 2},
    "MUMPS scaling off, PORD ordering": {**NOSCALE, "ipopt.mumps_pivot_order": 4},
    "tol 1e-8, constr_viol_tol 1e-9": {"ipopt.tol": 1e-8, "ipopt.constr_viol_tol": 1e-9},
    "SPRAL linear solver": {"ipopt.linear_solver": "spral"},
}


def record(source: float, target: float) -> list[tuple[Any, Any, dict[str, Any]]]:
    src = core.plan_source(source)
    calls: list[tuple[Any, Any, dict[str, Any]]] = []
    solve = ps.solve_configuration

    def rec(prob: Any, init: Any, **k: Any) -> Any:
        calls.append((prob, init, k))
        return solve(prob, init, **k)

    core.solve_configuration = rec
    core.project_plan(src, target)
    core.solve_configuration = solve
    return calls


def replay(
    calls: Sequence[tuple[Any, Any, dict[str, Any]]], extra: dict[str, Any], reps: int
) -> dict[str, Any]:
    saved = dict(ps._IPOPT_COMMON)
    ps._IPOPT_COMMON.update(extra)
    ps._CACHE.clear()
    try:
        for prob, _, k in calls:
            ps._compiled(prob, k.get("params", ps.DEFAULT_PARAMS))
        best = float("inf")
        for _ in range(reps):
            c0 = time.process_time()
            sols = [ps.solve_configuration(prob, init, **k) for prob, init, k in calls]
            best = min(best, time.process_time() - c0)
    finally:
        ps._IPOPT_COMMON.clear()
        ps._IPOPT_COMMON.update(saved)
        ps._CACHE.clear()
    return {
        "options": extra,
        "cpu_s_best": best,
        "objective_evaluations": sum(s.stats.objective_evaluations for s in sols),
        "iterations": sum(s.stats.iterations for s in sols),
        "successes": sum(s.success for s in sols),
        "solves": len(sols),
    }


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--source", type=float, default=0.10)
    ap.add_argument("--target", type=float, default=0.08)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--json", type=Path, default=ROOT / "docs/data/knot_solve_replay.json")
    args = ap.parse_args(argv)
    calls = record(args.source, args.target)
    rows = {}
    for name, extra in TRIALS.items():
        rows[name] = replay(calls, extra, args.reps)
        r = rows[name]
        print(
            f"{name:36s} CPU {r['cpu_s_best']:.3f} s, {r['objective_evaluations']} evaluations, "
            f"{r['iterations']} iterations, {r['successes']}/{r['solves']} solved",
            flush=True,
        )
    doc = {
        "description": __doc__,
        "generated_by": "scripts/replay_knot_solves.py "
        + " ".join(sys.argv[1:] if argv is None else argv),
        "generated_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "host": {
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "load_average": os.getloadavg(),
        },
        "transfer": [args.source, args.target],
        "trials": rows,
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(doc, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
