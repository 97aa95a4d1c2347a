"""Static check of a plan in MuJoCo: every knot placed, members held, settled; what happens?

    python -m geotruss_sim.knot_check PLAN.json [--scenario NAME] [--settle 1.0] [--json OUT]

``PLAN.json`` is the file ``geotruss-plan --json`` writes.  For each continuation knot the robot
is put at the knot's node positions (members held at the knot lengths, wheels braked), gravity is
ramped in, and after ``--settle`` s the drift of the nodes, the wheel surfaces and normal forces,
the peak member force and the support phase are reported.  A knot whose supporting wheel carries
almost nothing, or that drifts by millimetres, is one the quasi-static plan balances on an edge:
a dynamic execution will tip there.  ROS-free; independent of any controller.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from geotruss_core.truss.geometry import WHEEL_NAMES

from .errors import SimError
from .scenarios import get_scenario
from .sim import TrussSim


def check_plan(
    plan: dict[str, Any], scenario_name: str | None = None, settle_s: float = 1.0
) -> list[dict[str, Any]]:
    """One row per knot (see the module docstring)."""
    sc = get_scenario(scenario_name, float(plan["target_height"]))
    sc = sc.with_(
        wall_x=float(plan.get("step_distance", sc.wall_x)),
        member_force_limit=float(plan.get("member_force_limit") or sc.member_force_limit),
    )
    sim = TrussSim(sc)
    weight = sim.params.total_mass * sim.params.gravity
    rows = []
    for ph in plan["phases"]:
        for k, kn in enumerate(ph["knots"]):
            nodes = np.asarray(kn["nodes"], dtype=float)
            row: dict[str, Any] = {"phase": ph["name"], "knot": k}
            try:
                sim.place(nodes)
                sim.settle(settle_s)
            except SimError as err:
                row["error"] = str(err)
                rows.append(row)
                continue
            s = sim.state()
            n = s.wheel_normal_forces
            row.update(
                {
                    "drift_mm": float(1e3 * np.abs(s.nodes - nodes).max()),
                    "surfaces": [int(v) for v in s.wheel_surface],
                    "normal_N": [round(float(v), 1) for v in n],
                    "min_loaded_support_frac": float(
                        min((v for v in n if v > 0.5), default=0.0) / weight
                    ),
                    "peak_force_N": float(np.abs(s.forces).max()),
                    "phase_code": int(s.phase),
                    "member_step_penetration_mm": 1e3 * sim.diagnostics().member_step_penetration_m,
                }
            )
            rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m geotruss_sim.knot_check",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("plan", type=Path, help="plan JSON written by geotruss-plan --json")
    ap.add_argument("--scenario", default=None)
    ap.add_argument("--settle", type=float, default=1.0, help="settling time per knot [s]")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    try:
        plan = json.loads(args.plan.read_text())
        rows = check_plan(plan, args.scenario, args.settle)
    except (OSError, ValueError, KeyError, SimError) as err:
        print(f"knot_check: {err}", file=sys.stderr)
        return 2
    print(
        f"{'phase':24s} knot drift_mm  surfaces({' '.join(WHEEL_NAMES)})  normal forces N"
        "              |F|max N  phase"
    )
    for r in rows:
        if "error" in r:
            print(f"{r['phase']:24s} {r['knot']:4d} ERROR {r['error']}")
            continue
        print(
            f"{r['phase']:24s} {r['knot']:4d} {r['drift_mm']:8.1f}  {r['surfaces']!s:14s}  "
            f"{r['normal_N']!s:32s} {r['peak_force_N']:6.1f}  {r['phase_code']}"
        )
    if args.json is not None:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
