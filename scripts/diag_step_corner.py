#!/usr/bin/env python3
"""What it takes to keep the truss off the step corner at one height: plan with a variant of the
clearance and continuation settings (in this process only; the planner's own settings are the
defaults), check every knot's member axes against the step edge, and execute the plan ROS-free
(TrussSim + ControllerCore, pipelined, with the noise of the first scenario of that height,
or of a plain step, as scripts/ros_free_climb.py).

    .venv/bin/python scripts/diag_step_corner.py --height 0.195 --rear-first \\
        --member-margin 0.01 --wall-gap 0.02 --json OUT.json

Knobs (each at the planner's setting by default; the planner before the corner rows, the cell
rows and the wider rear offset: --samples 8 --cell-height 0 --trust 0.24 --rear-offset -0.21):
  --samples N        member clearance rows at k / N, k = 1..N-1 (planner: 24, so 23 rows).  With
                     rows closer than the tube's diameter (N >= 24 on a 0.50 m member) the axis
                     between two rows cannot reach the corner.
  --member-margin M  constraints.MEMBER_CLEARANCE_MARGIN [m] (every member but the axles)
  --axle-margin M    constraints.AXLE_CLEARANCE_MARGIN [m] (the axle members FL-FR, RL-RR)
  --cell-height D    constraints.CELL_HEIGHT_MIN [m]: outer nodes stay this far from the
                     shared triangle's plane (no cell passes through its singular flat shape)
  --trust R          PlannerOptions.trust_radius [m]
  --wall-gap G       the ground wheels' gap to the wall [m] (GROUND_WALL_GAP), with the start gap
                     and the rear approach gap 5 mm above it (they must exceed it)
  --rear-first       the rear recovery of high steps (RL lifted first) at this height
  --yaw-step DEG     PlannerOptions.axle_yaw_step
  --mb-beyond-edge X outcomes.MB_BEYOND_EDGE_LOW [m]: where P3 carries MB below MB_STOP_HEIGHT
  --over-knots K     outcomes.LIFT_OVER_KNOTS
  --rear-offset Y    outcomes.REAR_OFFSET [m]: the rear axle's sideways offset in the start stance
  --support-distance D  PlannerOptions.support_distance [m]
  --force-limit F    PlannerOptions.force_limit [N]

With --plan-only the climb is left out; --check-plan FILE checks a plan that geotruss-plan
wrote (the plans the planner serves are projections of its source library) and nothing else.
The run stops when the plan finishes, at --tmax simulated seconds, or after --stall-s simulated
seconds without a new knot.  The JSON holds the plan's verdict per phase (for a failed phase,
the members at their stroke bound and the seat limits at the knot before the failure), the
member axis closest to the step edge per phase, the cells' conditioning (truss.conditioning),
and the climb: the last knot reached, the controller's note, the peak member force, per-phase
sideways slip, the task error rows at the end, and every member or hub touching the world at
the end.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from member_clearance import closest_to_edge_by_phase

import geotruss_core.truss.constraints as constraints
import geotruss_core.truss.outcomes as outcomes
import geotruss_planner.planning.core as core
from geotruss_control.config import default_config_path, load_config
from geotruss_control.controller_core import ControllerCore
from geotruss_core.step_plan import ActuatorCommandSample, StepPlan
from geotruss_core.truss.conditioning import plan_conditioning
from geotruss_core.truss.geometry import DEFAULT_PARAMS, MEMBER_NAMES, WHEEL_NAMES
from geotruss_core.truss.phase_solve import STROKE_MARGIN
from geotruss_core.truss.tasks import task_outputs
from geotruss_planner.plan_cli import plan_to_json
from geotruss_sim.scenarios import get_scenario
from geotruss_sim.sim import TrussSim, add_noise

TASK_ROWS = {"com_x": 0, "com_z": 2, "front_x": 6, "front_z": 7, "rear_x": 8, "rear_z": 9}


def apply_variant(a: argparse.Namespace) -> core.PlannerOptions:
    """Set the module-level knobs of this process and return the planner options."""
    if a.samples:
        constraints.MEMBER_SAMPLES = tuple(k / a.samples for k in range(1, a.samples))
    constraints.MEMBER_CLEARANCE_MARGIN = a.member_margin
    constraints.AXLE_CLEARANCE_MARGIN = a.axle_margin
    if a.cell_height is not None:
        constraints.CELL_HEIGHT_MIN = a.cell_height
    if a.wall_gap is not None:
        core.GROUND_WALL_GAP = a.wall_gap
        outcomes.START_GAP = a.wall_gap + 0.005
        outcomes.REAR_APPROACH_GAP = a.wall_gap + 0.005
    if a.rear_first:
        outcomes.HIGH_STEP_HEIGHT = min(outcomes.HIGH_STEP_HEIGHT, a.height)
    if a.mb_beyond_edge is not None:
        outcomes.MB_BEYOND_EDGE_LOW = a.mb_beyond_edge
    if a.over_knots:
        outcomes.LIFT_OVER_KNOTS = a.over_knots
    if a.rear_offset is not None:
        outcomes.REAR_OFFSET = a.rear_offset
    yaw = math.radians(a.yaw_step) if a.yaw_step else float("inf")
    return core.PlannerOptions(
        trust_radius=a.trust,
        axle_yaw_step=yaw,
        support_distance=a.support_distance,
        force_limit=a.force_limit,
    )


def plan(a: argparse.Namespace, opt: core.PlannerOptions) -> tuple[dict[str, Any], StepPlan]:
    t0 = time.perf_counter()
    src = core.plan_source(a.height, opt)
    step_plan = core.to_step_plan(src, a.height)
    doc = plan_to_json(step_plan, None, None)
    summary = {
        "feasible": src.feasible,
        "wall_s": time.perf_counter() - t0,
        "evaluations": src.stats.objective_evaluations,
        "phases": [
            {
                "name": p.name,
                "feasible": p.feasible,
                "knots": len(p.knots),
                "failure": p.failure(),
                "before_failure": before_failure(p, a.height),
            }
            for p in src.phases
        ],
        **plan_checks(doc),
    }
    return summary, step_plan


#: m within which a member counts as at its stroke margin (the NLP's bound) or a row as active
AT_LIMIT_TOL = 1e-5


def before_failure(phase: core.SolvedPhase, height: float) -> dict[str, Any] | None:
    """At the last knot of ``phase`` (at step ``height`` [m]) before its first failing one:
    which members sit at the NLP's stroke bound (length_min / length_max -/+ STROKE_MARGIN) and
    which wheels on the top at their seat limit (constraints.TOP_SEAT_MARGIN); None when no
    knot fails or the first one does.  The wall is at x = 0 (the planner's default)."""
    solved = [k.solution.success and k.membership.ok for k in phase.knots]
    if all(solved) or not solved[0]:
        return None
    last = phase.knots[solved.index(False) - 1]
    p = DEFAULT_PARAMS
    lengths = last.solution.lengths
    low = lengths - (p.length_min + STROKE_MARGIN) < AT_LIMIT_TOL
    high = (p.length_max - STROKE_MARGIN) - lengths < AT_LIMIT_TOL
    seats = constraints.support_inequalities(
        last.solution.nodes, last.spec.surfaces, height, 0.0, p.wheel_radius
    )
    return {
        "s": last.spec.s,
        "members_at_stroke_bound": [
            f"{MEMBER_NAMES[e]} ({'min' if low[e] else 'max'})"
            for e in range(len(lengths))
            if low[e] or high[e]
        ],
        "seat_limits": [name for name, v in seats if "over the top" in name and v < AT_LIMIT_TOL],
    }


def plan_checks(doc: dict[str, Any]) -> dict[str, Any]:
    """The member axis closest to the step edge per phase and the plan's conditioning, for a
    ``geotruss-plan --json`` document."""
    knots = [np.asarray(k["nodes"], dtype=float) for ph in doc["phases"] for k in ph["knots"]]
    return {
        "closest_to_edge": closest_to_edge_by_phase(doc, doc["target_height"]),
        "conditioning": asdict(plan_conditioning(knots)),
    }


def check_plan(path: Path) -> dict[str, Any]:
    """The clearance and conditioning checks of a plan written by ``geotruss-plan --json``."""
    doc = json.loads(path.read_text())
    return {
        "checked_plan": str(path),
        "target_height": doc["target_height"],
        "phases": [{"name": p["name"], "method": p["method"]} for p in doc["phases"]],
        **plan_checks(doc),
    }


def touching(sim: TrussSim) -> list[dict[str, Any]]:
    """Robot geoms other than wheels in contact with the world, with their normal force [N]."""
    m, d = sim.model, sim.data
    out = []
    for i in range(d.ncon):
        c = d.contact[i]
        names = [
            mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, int(g)) or "" for g in (c.geom1, c.geom2)
        ]
        if any(n.startswith(("member_", "hub_")) for n in names):
            f6 = np.zeros(6)
            mujoco.mj_contactForce(m, d, i, f6)
            out.append({"geoms": names, "normal_n": float(f6[0]), "dist_mm": 1e3 * float(c.dist)})
    return out


def climb(a: argparse.Namespace, step_plan: StepPlan) -> dict[str, Any]:
    sc = get_scenario(None, a.height)
    cfg = load_config(default_config_path())
    sim = TrussSim(sc)
    sim.reset_to_plan(step_plan)
    ctrl = ControllerCore(cfg, sc.params())
    ctrl.set_plan(step_plan)
    rng = np.random.default_rng(sc.noise.seed)
    cmd = ActuatorCommandSample.zero(sim.time)
    slip_prev, slip = np.zeros(4), np.zeros((5, 4))
    fmax, knot, knot_t, ref, phase, finished = 0.0, -1, sim.time, None, 0, False
    t0 = time.perf_counter()
    while sim.time < a.tmax and sim.time - knot_t < a.stall_s:
        truth = sim.state()
        st = add_noise(truth, sc.noise, rng)
        ctrl.feed_state(st, st.stamp)
        out = ctrl.tick(st.stamp)
        sim.step(cmd, cfg.dt)
        cmd, ref = out.command, out.reference if out.reference is not None else ref
        s = sim.diagnostics().wheel_slip_m
        phase = ref.plan_phase if ref is not None else phase
        slip[min(phase, 4)] += s - slip_prev
        slip_prev = s.copy()
        fmax = max(fmax, float(np.abs(truth.forces).max()))
        if ref is not None and ref.knot != knot:
            knot, knot_t = ref.knot, sim.time
            print(f"t={sim.time:7.1f} s  knot {knot}  phase {phase}  peak {fmax:.1f} N", flush=True)
        if ref is not None and ref.finished:
            finished = True
            break
    truth = sim.state()
    err = (
        {}
        if ref is None
        else {k: float(ref.y_ref[i] - task_outputs(truth.nodes)[i]) for k, i in TASK_ROWS.items()}
    )
    return {
        "finished": finished,
        "sim_time_s": sim.time,
        "wall_s": time.perf_counter() - t0,
        "last_knot": knot,
        "last_phase": phase,
        "seconds_on_last_knot": sim.time - knot_t,
        "note": "" if ref is None else ref.note,
        "peak_member_force_n": fmax,
        "slip_per_phase_mm": {
            str(p): dict(zip(WHEEL_NAMES, np.round(1e3 * slip[p], 2).tolist(), strict=True))
            for p in range(5)
        },
        "task_error_m": err,
        "touching_world": touching(sim),
    }


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--height", type=float, help="step height [m]")
    ap.add_argument(
        "--check-plan",
        type=Path,
        help="only check a plan written by geotruss-plan --json (the knobs are ignored)",
    )
    ap.add_argument(
        "--samples", type=int, default=0, help="member sample intervals N (0: planner's)"
    )
    ap.add_argument("--member-margin", type=float, default=0.0, help="[m] (0: planner's)")
    ap.add_argument("--axle-margin", type=float, default=0.0, help="[m] (0: planner's)")
    ap.add_argument(
        "--cell-height", type=float, default=None, help="[m] (default: planner's; 0: no rows)"
    )
    ap.add_argument("--trust", type=float, default=core.PlannerOptions.trust_radius, help="[m]")
    ap.add_argument("--wall-gap", type=float, default=None, help="[m] (default: planner's)")
    ap.add_argument("--rear-first", action="store_true", help="RL-first rear recovery")
    ap.add_argument(
        "--support-distance",
        type=float,
        default=core.PlannerOptions.support_distance,
        help="[m] PlannerOptions.support_distance",
    )
    ap.add_argument(
        "--force-limit",
        type=float,
        default=core.PlannerOptions.force_limit,
        help="[N] PlannerOptions.force_limit (the sim's members keep the robot's limit)",
    )
    ap.add_argument("--yaw-step", type=float, default=0.0, help="[deg] (0: no bound)")
    ap.add_argument("--mb-beyond-edge", type=float, default=None, help="[m] (default: planner's)")
    ap.add_argument("--over-knots", type=int, default=0, help="(0: planner's)")
    ap.add_argument("--rear-offset", type=float, default=None, help="[m] (default: planner's)")
    ap.add_argument("--tmax", type=float, default=1200.0, help="simulated s")
    ap.add_argument("--stall-s", type=float, default=120.0, help="simulated s without a new knot")
    ap.add_argument("--plan-only", action="store_true", help="plan and check, no climb")
    ap.add_argument("--json", type=Path, required=True)
    a = ap.parse_args()
    if a.check_plan is not None:
        result = check_plan(a.check_plan)
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps(result, indent=1))
        print(f"wrote {a.json}")
        return 0
    if a.height is None:
        ap.error("--height is required unless --check-plan is given")
    if a.samples and a.samples < 2:
        ap.error("--samples must be >= 2")
    opt = apply_variant(a)
    summary, step_plan = plan(a, opt)
    print(f"plan feasible: {summary['feasible']} ({summary['wall_s']:.1f} s)", flush=True)
    result = {"variant": {k: v for k, v in vars(a).items() if k != "json"}, "plan": summary}
    if summary["feasible"] and not a.plan_only:
        result["climb"] = climb(a, step_plan)
    a.json.parent.mkdir(parents=True, exist_ok=True)
    a.json.write_text(json.dumps(result, indent=1))
    print(f"wrote {a.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
