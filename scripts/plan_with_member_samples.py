"""Plan with denser member clearance samples (an experiment, not the planner's setting):
``geotruss-plan --target H`` with ``truss.constraints.MEMBER_SAMPLES`` set to k / N, k = 1..N-1,
in this process only.  Then report each phase's member axis closest to the step edge.

    .venv/bin/python scripts/plan_with_member_samples.py N H --json OUT.json
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from member_clearance import closest_to_edge_by_phase

import geotruss_core.truss.constraints as constraints
from geotruss_planner import plan_cli


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("n", type=int)
    ap.add_argument("height", type=float)
    ap.add_argument("--json", type=Path, required=True)
    a = ap.parse_args()
    constraints.MEMBER_SAMPLES = tuple(k / a.n for k in range(1, a.n))
    plan_json = a.json.with_suffix(".plan.json")
    t0 = time.time()
    rc = plan_cli.main(["--target", str(a.height), "--json", str(plan_json)])
    wall = time.time() - t0
    d = json.loads(plan_json.read_text())
    edge = closest_to_edge_by_phase(d, a.height)
    out = {
        "member_samples": a.n - 1,
        "target_height": a.height,
        "exit_code": rc,
        "feasible": d.get("feasible"),
        "evaluations": d.get("evaluations"),
        "planning_wall_s": wall,
        "closest_member_to_step_edge_by_phase": edge,
    }
    a.json.write_text(json.dumps(out, indent=1) + "\n")
    plan_json.unlink()
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
