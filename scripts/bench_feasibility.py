#!/usr/bin/env python3
"""Benchmark of the feasibility sweep: time per configuration and total (target < 60 s, 2 cores).

    .venv/bin/python scripts/bench_feasibility.py [--heights H ...] [--jobs N] [--target-s 60]
                                                  [--strict]

Runs exactly what ``geotruss-feasibility --no-bisect`` runs for the heights (default: the
paper's five), with the heights spread over ``--jobs`` worker processes (default: the available
cores, as the CLI does), cold (each worker builds its CasADi solvers on first use and that cost
is included, as a user of the CLI pays it).  A configuration's time is its share of the height's
plan_source solve (1/5) plus its own wall-support solve (FRONT_WALL, REAR_WALL) plus its
evaluation (three alpha* LPs, beta* LP, membership test), in wall-clock seconds; the total CPU
time of the process is printed too.  ``--strict`` exits 1 when the wall total exceeds the target.
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import time

from geotruss_planner import feasibility as fz
from geotruss_planner.planning.core import PlannerOptions


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--heights",
        type=fz.height_arg,
        nargs="+",
        default=list(fz.DEFAULT_HEIGHTS),
        metavar="H",
        help="step heights [m] (default: the paper's five)",
    )
    ap.add_argument("--target-s", type=float, default=60.0, help="total time target [s]")
    ap.add_argument("--strict", action="store_true", help="exit 1 when over the target")
    ap.add_argument(
        "--jobs",
        type=fz.jobs_arg,
        default=None,
        metavar="N",
        help="worker processes, as geotruss-feasibility --jobs (default: the cores)",
    )
    a = ap.parse_args(argv)
    jobs = a.jobs or fz.available_cores()
    t0, c0 = time.perf_counter(), time.process_time()
    rep = fz.run(a.heights, PlannerOptions(), bisect=False, jobs=jobs)
    total = time.perf_counter() - t0
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = time.process_time() - c0 + kids.ru_utime + kids.ru_stime
    print(
        f"feasibility sweep benchmark: {len(rep.results)} heights, "
        f"{fz.available_cores()} core(s) available, {jobs} job(s), "
        f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')}"
    )
    print(
        f"{'height':>7s} {'phase':11s} {'plan/5':>7s} {'solve':>7s} {'eval':>7s} {'total':>7s}"
        f"  in M"
    )
    per_conf: list[float] = []
    for r in rep.results:
        share = r.plan.time_s / max(1, len(r.configurations))
        for c in r.configurations:
            solve = c.solve.time_s if c.solve is not None else 0.0
            t = share + solve + c.eval_time_s
            per_conf.append(t)
            print(
                f"{r.height:7.3f} {c.phase.name:11s} {share:7.3f} {solve:7.3f} "
                f"{c.eval_time_s:7.3f} {t:7.3f}  {'yes' if c.in_morphology_set else 'no'}"
            )
        print(
            f"{r.height:7.3f} {'(height)':11s} plan {r.plan.time_s:.2f} s "
            f"({r.plan.n_knots} knots), height total {r.time_s:.2f} s"
        )
    n = len(per_conf)
    print(f"configurations: {n}, mean {sum(per_conf) / n:.3f} s, max {max(per_conf):.3f} s")
    ok = total < a.target_s
    print(
        f"total: {total:.2f} s wall for the sweep (target < {a.target_s:.0f} s): "
        f"{'OK' if ok else 'OVER TARGET'}; {cpu:.2f} s CPU in this process and its workers "
        f"(single-threaded solvers: wall > CPU / jobs means the machine was shared)"
    )
    return 1 if a.strict and not ok else 0


if __name__ == "__main__":
    sys.exit(main())
