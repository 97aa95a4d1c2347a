"""Objective evaluations of the paper's two transfers (0.10 -> 0.075 m; 0.20 -> 0.30 m at the
1.5 cm support distance, the source with its alternates), Primitive and Full, as the planner
tests run them (tests/planner/test_core.py), without and (``--edge-clearance``) with the
member-to-step-edge row of truss.constraints:

    .venv/bin/python scripts/transfer_counts.py --label NAME [--edge-clearance] --json OUT.json
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import geotruss_core.truss.constraints as constraints
from geotruss_planner.planning.core import (
    PlannerOptions,
    SolvedPlan,
    plan_full,
    plan_source,
    project_plan,
    with_alternates,
)


def _row(plan: SolvedPlan, wall: float) -> dict[str, object]:
    return {
        "feasible": plan.feasible,
        "objective_evaluations": plan.stats.objective_evaluations,
        "methods": [ph.method for ph in plan.phases],
        "failure": [ph.failure() for ph in plan.phases if not ph.feasible],
        "wall_s": round(wall, 2),
    }


def _timed(fn, *args):  # type: ignore[no-untyped-def]
    t0 = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--label", required=True)
    ap.add_argument("--edge-clearance", action="store_true")
    ap.add_argument("--json", type=Path, required=True)
    a = ap.parse_args()
    constraints.MEMBER_EDGE_CLEARANCE = a.edge_clearance
    out: dict[str, object] = {
        "label": a.label,
        "constraints_module": constraints.__file__,
        "member_edge_clearance": constraints.MEMBER_EDGE_CLEARANCE,
        "edge_clearance_cap_m": constraints.EDGE_CLEARANCE_CAP,
        "transfers": {},
    }
    low = PlannerOptions()
    high = PlannerOptions(support_distance=0.015)
    for name, h0, h, opt, alternates in (
        ("0.10->0.075", 0.10, 0.075, low, False),
        ("0.20->0.30", 0.20, 0.30, high, True),
    ):
        src, t_src = _timed(plan_source, h0, opt)
        if alternates:
            src, t_alt = _timed(with_alternates, src)
            t_src += t_alt
        prim, t_prim = _timed(project_plan, src, h, opt)
        full, t_full = _timed(plan_full, h, opt)
        p, f = prim.stats.objective_evaluations, full.stats.objective_evaluations
        out["transfers"][name] = {  # type: ignore[index]
            "source": _row(src, t_src)
            | {"alternate_evaluations": src.alternate_stats.objective_evaluations},
            "primitive": _row(prim, t_prim),
            "full": _row(full, t_full),
            "primitive_over_full": p / f if f else None,
        }
        print(name, json.dumps(out["transfers"][name]), flush=True)  # type: ignore[index]
    a.json.write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
