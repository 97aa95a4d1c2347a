#!/usr/bin/env python3
"""Where a projected transfer spends its time: NLP construction, NLP function evaluation,
IPOPT's own work (linear algebra and the rest of its iteration), the morphology-set checks,
Python around them, and the message conversion.

    .venv/bin/python scripts/profile_projection.py [--source 0.10] [--targets 0.085 0.09 ...]
        [--json docs/data/projection_profile.json]

In one fresh process: the source plan (which builds the NLPs of its problem structures, timed
as NLP construction), then each target projected once, with every solve, check and conversion
timed.  Function-evaluation time is CasADi's own per-solve accounting (t_proc_nlp_*); IPOPT's
share is the solver call minus it.  CPU times (time.process_time), since the machine is
shared; wall times beside them.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import geotruss_core.truss.phase_solve as ps
import geotruss_planner.planning.core as core
from geotruss_rclpy.msg_conversions import plan_to_msg

ROOT = Path(__file__).resolve().parents[1]
FUNCTION_STATS = ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l")


class Clock:
    """CPU and wall time of named sections."""

    def __init__(self) -> None:
        self.cpu: Counter[str] = Counter()
        self.wall: Counter[str] = Counter()
        self.calls: Counter[str] = Counter()

    def wrap(self, name: str, fn: Any) -> Any:
        def timed(*a: Any, **k: Any) -> Any:
            c0, w0 = time.process_time(), time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                self.cpu[name] += time.process_time() - c0
                self.wall[name] += time.perf_counter() - w0
                self.calls[name] += 1

        return timed


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--source", type=float, default=0.10)
    ap.add_argument("--targets", type=float, nargs="+", default=[0.085, 0.09, 0.115, 0.12])
    ap.add_argument("--json", type=Path, default=ROOT / "docs/data/projection_profile.json")
    args = ap.parse_args(argv)
    clock = Clock()
    ps._CompiledProblem.__init__ = clock.wrap("nlp_construction", ps._CompiledProblem.__init__)
    ps._CompiledProblem.build_solver = clock.wrap(  # IPOPT instances are built on first use
        "nlp_construction", ps._CompiledProblem.build_solver
    )
    fn_cpu: Counter[str] = Counter()
    solve = ps.solve_configuration

    def solve_and_account(prob: Any, init: Any, **k: Any) -> Any:
        sol = solve(prob, init, **k)
        comp = ps._compiled(prob, k.get("params", ps.DEFAULT_PARAMS))
        if k.get("warm"):
            st = comp.solver("warm").stats()
            for f in FUNCTION_STATS:
                fn_cpu[f] += float(st.get(f"t_proc_{f}", 0.0))
        return sol

    core.solve_configuration = clock.wrap("ipopt_call", solve_and_account)
    core.check_membership = clock.wrap("membership_check", core.check_membership)
    core._rigid_transfer = clock.wrap("rigid_transfer", core._rigid_transfer)
    c0 = time.process_time()
    src = core.plan_source(args.source)
    source_cpu = time.process_time() - c0
    construction_source = clock.cpu["nlp_construction"]
    rows = []
    for h in args.targets:
        clock.cpu.clear()
        clock.wall.clear()
        clock.calls.clear()
        fn_cpu.clear()
        c0, w0 = time.process_time(), time.perf_counter()
        plan = core.project_plan(src, h)
        proj_cpu, proj_wall = time.process_time() - c0, time.perf_counter() - w0
        c1 = time.process_time()
        msg = plan_to_msg(core.to_step_plan(plan, src.height))
        conv_cpu = time.process_time() - c1
        fn = sum(fn_cpu.values())
        ipopt_total = clock.cpu["ipopt_call"]
        row = {
            "target": h,
            "feasible": plan.feasible,
            "all_projected": all(ph.method == "projected" for ph in plan.phases),
            "objective_evaluations": plan.stats.objective_evaluations,
            "iterations": plan.stats.iterations,
            "solves": plan.stats.solves,
            "cpu_s": {
                "projection_total": proj_cpu,
                "nlp_construction": clock.cpu["nlp_construction"],
                "nlp_function_evaluation": fn,
                "nlp_function_evaluation_by_function": dict(fn_cpu),
                # the solve calls build any NLP or IPOPT instance they need first
                "ipopt_excluding_function_evaluation": ipopt_total
                - fn
                - clock.cpu["nlp_construction"],
                "membership_check": clock.cpu["membership_check"],
                "python_rest": proj_cpu - ipopt_total - clock.cpu["membership_check"],
                "message_conversion": conv_cpu,
            },
            "wall_s": {
                "projection_total": proj_wall,
                "ipopt_call": clock.wall["ipopt_call"],
                "membership_check": clock.wall["membership_check"],
            },
            "calls": dict(clock.calls),
            "message_knots": sum(len(p.knots) for p in msg.phases),
        }
        rows.append(row)
        c = row["cpu_s"]
        print(
            f"{args.source:.3f} -> {h:.3f} m: {proj_cpu:.3f} s CPU ({proj_wall:.3f} s wall), "
            f"{row['solves']} solves, {row['iterations']} iterations: construction "
            f"{c['nlp_construction']:.3f}, functions {fn:.3f}, IPOPT "
            f"{c['ipopt_excluding_function_evaluation']:.3f}, "
            f"membership {c['membership_check']:.3f}, Python {c['python_rest']:.3f}, "
            f"message {conv_cpu:.3f}"
        )
    doc = {
        "description": __doc__,
        "generated_by": "scripts/profile_projection.py "
        + " ".join(sys.argv[1:] if argv is None else argv),
        "generated_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "host": {
            "python": platform.python_version(),
            "cpus": os.cpu_count(),
            "load_average": os.getloadavg(),
        },
        "ipopt_options": {**ps._IPOPT_COMMON, **ps._IPOPT_WARM},
        "source": {
            "height": src.height,
            "cpu_s": source_cpu,
            "nlp_construction_cpu_s": construction_source,
            "structures": len(ps._CACHE),
        },
        "transfers": rows,
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(doc, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
