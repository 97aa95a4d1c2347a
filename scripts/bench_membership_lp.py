#!/usr/bin/env python3
"""The membership LP of projected transfers: linprog against HiGHS directly, side by side.

    .venv/bin/python scripts/bench_membership_lp.py [--source 0.10] [--targets 0.08 0.125]
        [--reps 3] [--json docs/data/membership_lp.json]

Plans the source, projects it to each target and records every membership check the planner
makes (nodes, support, force limit, friction).  Then solves the LP of each recorded check
(statics.load_multiplier) with ``scipy.optimize.linprog(method="highs")`` and with
truss.lp_highs, alternating the two request set by request set ``--reps`` times, and reports
the CPU time (time.process_time) of each, their ratio, and whether beta* and the beta* >= 1
verdict are the same at every check.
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

import numpy as np
from scipy.optimize import linprog

import geotruss_planner.planning.core as core
from geotruss_core.truss.geometry import DEFAULT_PARAMS, N_COORDS
from geotruss_core.truss.statics import _lp_data, load_multiplier

ROOT = Path(__file__).resolve().parents[1]


def record(source: float, targets: Sequence[float]) -> list[dict[str, Any]]:
    """Every membership check of the projections of ``source``'s plan to ``targets``."""
    src = core.plan_source(source)
    checks: list[dict[str, Any]] = []
    check = core.check_membership

    def rec(nodes: Any, lengths: Any, surfaces: Any, step: Any, params: Any, **k: Any) -> Any:
        checks.append(
            {
                "nodes": np.array(nodes),
                "surfaces": surfaces,
                "params": params,
                "force_limit": k.get("force_limit"),
                "friction": k.get("friction"),
            }
        )
        return check(nodes, lengths, surfaces, step, params, **k)

    core.check_membership = rec
    try:
        for h in targets:
            core.project_plan(src, h)
    finally:
        core.check_membership = check
    return checks


def beta_linprog(c: dict[str, Any]) -> float:
    params = c["params"] or DEFAULT_PARAMS
    fl = params.member_force_max if c["force_limit"] is None else c["force_limit"]
    mu = params.friction if c["friction"] is None else c["friction"]
    _, _, a_eq, bounds, cost = _lp_data(c["nodes"], c["surfaces"], params, fl, mu, 8)
    res = linprog(cost, A_eq=a_eq, b_eq=np.zeros(N_COORDS), bounds=bounds, method="highs")
    return float(res.x[-1]) if res.status == 0 else 0.0


def beta_direct(c: dict[str, Any]) -> float:
    params = c["params"] or DEFAULT_PARAMS
    return load_multiplier(
        c["nodes"], c["surfaces"], params, force_limit=c["force_limit"], mu=c["friction"]
    ).beta


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--source", type=float, default=0.10)
    ap.add_argument("--targets", type=float, nargs="+", default=[0.08, 0.125])
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--json", type=Path, default=ROOT / "docs/data/membership_lp.json")
    args = ap.parse_args(argv)
    checks = record(args.source, args.targets)
    cpu: dict[str, list[float]] = {"linprog": [], "direct": []}
    betas: dict[str, list[float]] = {}
    for rep in range(args.reps):
        order = ("linprog", "direct") if rep % 2 == 0 else ("direct", "linprog")
        for name in order:
            fn = beta_linprog if name == "linprog" else beta_direct
            c0 = time.process_time()
            betas[name] = [fn(c) for c in checks]
            cpu[name].append(time.process_time() - c0)
    diff = float(np.max(np.abs(np.subtract(betas["linprog"], betas["direct"]))))
    same_verdicts = all(
        (a >= 1.0) == (b >= 1.0) for a, b in zip(betas["linprog"], betas["direct"], strict=True)
    )
    med = {k: float(np.median(v)) for k, v in cpu.items()}
    doc = {
        "description": __doc__,
        "generated_by": "scripts/bench_membership_lp.py "
        + " ".join(sys.argv[1:] if argv is None else argv),
        "generated_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "host": {
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "load_average_at_end": os.getloadavg(),
        },
        "transfers": [[args.source, h] for h in args.targets],
        "checks": len(checks),
        "cpu_s": cpu,
        "cpu_s_median": med,
        "linprog_over_direct": med["linprog"] / med["direct"],
        "max_beta_difference": diff,
        "same_verdicts": same_verdicts,
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(doc, indent=1) + "\n")
    print(
        f"{len(checks)} checks: linprog {med['linprog']:.3f} s, direct {med['direct']:.3f} s CPU "
        f"(ratio {doc['linprog_over_direct']:.2f}); max |beta difference| {diff:.2e}; "
        f"same verdicts: {same_verdicts}"
    )
    return 0 if same_verdicts else 1


if __name__ == "__main__":
    sys.exit(main())
