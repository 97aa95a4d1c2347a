#!/usr/bin/env python3
"""Regenerate the paper's Table primitive_execution: PS-QP, RF-QP and PG-QP on the 0.10 m source,
the projected 0.075 m and the perturbed 0.075 m step, each a full sim-in-the-loop run through
the ROS graph (geotruss-sim-run), plus E_perp/E.  Writes docs/data/primitive_execution.json and
prints a Markdown table.  Usage: scripts/run_execution_table.py [--jobs 1] [--out runs/table]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASES = [("0.10", "source"), ("0.075", "projected"), ("0.075", "perturbed")]
CONTROLLERS = ["ps", "rf", "pg"]


def run(height: str, scenario: str, ctrl: str, k: int, out: Path, extra: list[str]) -> dict:
    d = out / f"{scenario}_{ctrl}_{k}"
    d.mkdir(parents=True, exist_ok=True)
    cmd = [
        str(ROOT / ".venv/bin/geotruss-sim-run"),
        "--height",
        height,
        "--scenario",
        scenario,
        "--controller",
        ctrl,
        "--out",
        str(d),
        "--json",
        str(d / "result.json"),
        "--timeout",
        "900",
        *extra,
    ]
    print("[table] " + " ".join(cmd[1:]), file=sys.stderr, flush=True)
    proc = subprocess.run(cmd, capture_output=True, text=True)
    try:
        res = json.loads((d / "result.json").read_text())
    except (OSError, json.JSONDecodeError):
        res = {
            "passed": False,
            "reason": f"no result (exit {proc.returncode}): " + proc.stderr.strip().splitlines()[-1]
            if proc.stderr.strip()
            else "",
        }
    res.update(height=float(height), scenario=scenario, controller=ctrl, repeat=k)
    print(
        f"[table] {scenario} {ctrl}: {'PASS' if res.get('passed') else 'FAIL'}: "
        f"{res.get('reason', '')[:160]}",
        file=sys.stderr,
        flush=True,
    )
    return res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument(
        "--jobs",
        type=int,
        default=1,
        help="runs in parallel (each is 4 processes; default 1: on a 2-core machine "
        "two graphs share the cores and the real-time factor falls below 5)",
    )
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "table")
    ap.add_argument("--repeats", type=int, default=1, help="runs of each (controller, case)")
    ap.add_argument(
        "--json", type=Path, default=ROOT / "docs" / "data" / "primitive_execution.json"
    )
    ap.add_argument(
        "--pipelined",
        action="store_true",
        help="pass --pipelined to geotruss-sim-run (one period of actuation delay)",
    )
    a = ap.parse_args()
    extra = ["--pipelined"] if a.pipelined else []
    jobs = [(h, s, c, k) for c in CONTROLLERS for h, s in CASES for k in range(a.repeats)]
    with ThreadPoolExecutor(max_workers=a.jobs) as pool:
        results = list(pool.map(lambda j: run(*j, a.out, extra), jobs))
    a.json.parent.mkdir(parents=True, exist_ok=True)
    keep = (
        "height",
        "scenario",
        "controller",
        "passed",
        "reason",
        "time_to_traverse_s",
        "real_time_factor",
        "peak_member_force_N",
        "min_stroke_reserve_m",
        "E_perp_over_E",
        "qp_solve_ms",
        "axle_loads_N",
        "saturation_by_plan_phase",
        "last_plan_phase",
        "stop_reason",
        "controller_faults",
        "mcap",
        "execution",
        "force_margin_N",
        "plan_vs_executed",
        "repeat",
    )
    a.json.write_text(json.dumps([{k: r.get(k) for k in keep} for r in results], indent=1))
    names = {
        "ps": "PS-QP, hard subspace",
        "rf": "RF-QP, no primitive",
        "pg": "PG-QP, soft guidance",
    }
    print("| Controller | 0.10 m | 0.075 m | Perturbed | E_perp/E (per case) | RTF (per case) |")
    print("|---|---|---|---|---|---|")
    for c in CONTROLLERS:
        row = [r for r in results if r["controller"] == c]
        cells = []
        for h, sc in CASES:
            rs = [r for r in row if r.get("height") == float(h) and r.get("scenario") == sc]
            n = sum(bool(r.get("passed")) for r in rs)
            cells.append(f"Pass {n}/{len(rs)}" if n else f"Fail 0/{len(rs)}")
        ep = ", ".join(
            f"{r['E_perp_over_E']:.2f}" if isinstance(r.get("E_perp_over_E"), float) else "n/a"
            for r in row
        )
        rtf = ", ".join(
            f"{r['real_time_factor']:.2f}"
            if isinstance(r.get("real_time_factor"), float)
            else "n/a"
            for r in row
        )
        print(f"| {names[c]} | " + " | ".join(cells) + f" | {ep} | {rtf} |")
    rtfs = [r["real_time_factor"] for r in results if isinstance(r.get("real_time_factor"), float)]
    if rtfs:
        print(
            f"real-time factor: min {min(rtfs):.2f}, max {max(rtfs):.2f} over {len(rtfs)} runs "
            f"({a.jobs} in parallel)"
        )
    print(f"wrote {a.json}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
