"""``geotruss-control-benchmark``: QP solve times of PG-QP, RF-QP and PS-QP, and the 50 Hz loop.

1. **Plan.** A real plan from the planner (``geotruss_planner.planning.plan_step``, source
   ``--source-height``, target ``--height``); ``--synthetic`` (or a planner failure) uses the
   flat-ground synthetic plan of :mod:`geotruss_control.kinematic_robot`.
2. **Traversal.** ``--states FILE.npz`` (arrays ``nodes`` (N, 9, 3), ``lengths`` (N, 21),
   ``wheel_surface`` (N, 4), optional ``wheel_contact`` (N, 4)) replays recorded states;
   otherwise PG-QP drives :class:`~geotruss_control.kinematic_robot.KinematicStepTruss` through the
   plan in closed loop (``--noise`` adds Gaussian measurement noise [m] to what the controller
   sees).  Every cycle's (state, reference) is kept: the PG sequencer's reference.
3. **Solve times.** The three controllers, each with its own warm-started proxsuite object and
   its own previous command, solve the QP of every kept cycle, interleaved cycle by cycle so
   that they see the same machine load.  ``solve`` is the proxsuite ``solve`` call, ``setup``
   the model evaluation + QP assembly + proxsuite ``update``.
4. **Loop timing** (skipped with ``--loop-duration 0``, or when rclpy/geotruss_msgs are
   missing): the controller node runs as its own process for ``--loop-duration`` s (default 60)
   on a reserved ROS domain (discovery LOCALHOST), closed over the kinematic robot by an
   in-process rig publishing /truss_state at 50 Hz.  Periods are the differences of the
   command header stamps (the node clock at each timer callback).

Steps 1-2 are :mod:`.benchmark_traversal`, step 4 :mod:`.controller_loop_timing`; this module
times the solves and holds the command line.  Results are printed as tables (and written with
``--json``).  BLAS is single-threaded (``OMP_NUM_THREADS`` and ``OPENBLAS_NUM_THREADS`` default
to 1 in the venv's start-up hook, :func:`geotruss_core.ros_environment.pth_line`).
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np

from geotruss_control.config import ControllerConfig, default_config_path, load_config
from geotruss_control.errors import ControlError
from geotruss_control.metrics import primitive_projector, saturation_flags
from geotruss_control.qp import make_controller
from geotruss_control.qp_problem import build_problem
from geotruss_core.step_plan import StepPlan

from .benchmark_traversal import (
    LABELS,
    ORDER,
    Traversal,
    closed_loop_traversal,
    get_plan,
    recorded_traversal,
)
from .controller_loop_timing import loop_timing


def _pct(a: list[float] | np.ndarray, q: float) -> float:
    arr = np.asarray(a, dtype=float)
    return float(np.percentile(arr, q)) if arr.size else float("nan")


def time_controllers(
    plan: StepPlan, cfg: ControllerConfig, tr: Traversal, pace: bool = False, rt_priority: int = 0
) -> dict[str, Any]:
    """Solve every kept cycle with the three controllers (interleaved).

    ``pace``: start each cycle on a ``cfg.dt`` grid, as the node does (otherwise back to back);
    ``rt_priority`` > 0: run this thread SCHED_FIFO meanwhile (as the node with sched_priority).
    """
    if rt_priority > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(rt_priority))
        except (PermissionError, OSError) as err:
            print(f"  (SCHED_FIFO {rt_priority} not permitted: {err})")
            rt_priority = 0
    gc.collect()
    gc.freeze()  # the kept traversal is large: keep its objects out of the collector's scans
    try:
        return _time_controllers(plan, cfg, tr, pace)
    finally:
        gc.unfreeze()
        if rt_priority > 0:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))


def _time_controllers(
    plan: StepPlan, cfg: ControllerConfig, tr: Traversal, pace: bool
) -> dict[str, Any]:
    proj = primitive_projector(plan.primitives)
    ctrls = {c: make_controller(c, cfg.replace(controller=c), plan.primitives) for c in ORDER}
    u_prev = {c: np.zeros(25) for c in ORDER}
    rec: dict[str, dict[str, list[float]]] = {
        c: {
            "solve": [],
            "cpu": [],
            "setup": [],
            "model": [],
            "iter": [],
            "slack": [],
            "sat": [],
            "ep": [],
            "e": [],
        }
        for c in ORDER
    }
    failures = {c: 0 for c in ORDER}
    t_next = time.perf_counter()
    for st, ref in zip(tr.states, tr.refs, strict=True):
        if pace:
            t_next += cfg.dt
            time.sleep(max(0.0, t_next - time.perf_counter()))
        for c in ORDER:
            try:
                prob, _ = build_problem(st.nodes, st.lengths, ref, u_prev[c], ctrls[c].config)
                res = ctrls[c].solve(prob)
            except ControlError:
                failures[c] += 1
                u_prev[c] = np.zeros(25)
                continue
            u_prev[c] = res.u
            r = rec[c]
            r["solve"].append(res.solve_ms)
            r["cpu"].append(res.solve_cpu_ms)
            r["setup"].append(res.setup_ms)
            r["model"].append(prob.model_ms)
            r["iter"].append(res.iterations)
            r["slack"].append(res.slack_norm)
            r["sat"].append(
                float(saturation_flags(res.u, ctrls[c].config, prob.lo, prob.hi)[:21].any())
            )
            ld = res.member_rates
            r["ep"].append(float((ld - proj @ ld) @ (ld - proj @ ld)))
            r["e"].append(float(ld @ ld))
    out: dict[str, Any] = {}
    for c in ORDER:
        r = rec[c]
        e = float(np.sum(r["e"]))
        out[c] = {
            "cycles": len(r["solve"]),
            "failures": failures[c],
            "solve_ms_median": _pct(r["solve"], 50),
            "solve_ms_p99": _pct(r["solve"], 99),
            "solve_ms_max": float(np.max(r["solve"])) if r["solve"] else float("nan"),
            "solve_cpu_ms_median": _pct(r["cpu"], 50),
            "solve_cpu_ms_p99": _pct(r["cpu"], 99),
            "solve_cpu_ms_max": float(np.max(r["cpu"])) if r["cpu"] else float("nan"),
            "iterations_median": _pct(r["iter"], 50),
            "iterations_p99": _pct(r["iter"], 99),
            "setup_ms_median": _pct(r["setup"], 50),
            "setup_ms_p99": _pct(r["setup"], 99),
            "model_ms_median": _pct(r["model"], 50),
            "slack_cycles": int(np.sum(np.asarray(r["slack"]) > 1e-6)),
            "member_saturated_cycles": int(np.sum(r["sat"])),
            "e_perp_ratio": float(np.sum(r["ep"]) / e) if e > 0 else 0.0,
        }
    return out


def print_solve_table(res: dict[str, Any], pg_key: str = "pg") -> None:
    hdr = (
        f"{'':<8} {'':>6} {'solve wall [ms]':^26} {'solve CPU [ms]':^26} {'iter':>5} "
        f"{'setup [ms]':^15} {'model':>6} {'':>9} {'':>8} {'':>8} {'':>5}\n"
        f"{'':<8} {'cycles':>6} {'median':>8} {'p99':>8} {'max':>8} {'median':>8} {'p99':>8} "
        f"{'max':>8} {'med':>5} {'median':>7} {'p99':>7} {'median':>6} {'E_perp/E':>9} "
        f"{'slack>0':>8} {'sat cyc':>8} {'fail':>5}"
    )
    print(hdr)
    print("-" * len(hdr.splitlines()[-1]))
    for c in ORDER:
        r = res[c]
        print(
            f"{LABELS[c]:<8} {r['cycles']:>6d} {r['solve_ms_median']:>8.3f} "
            f"{r['solve_ms_p99']:>8.3f} {r['solve_ms_max']:>8.2f} "
            f"{r['solve_cpu_ms_median']:>8.3f} {r['solve_cpu_ms_p99']:>8.3f} "
            f"{r['solve_cpu_ms_max']:>8.2f} {r['iterations_median']:>5.0f} "
            f"{r['setup_ms_median']:>7.3f} {r['setup_ms_p99']:>7.3f} "
            f"{r['model_ms_median']:>6.3f} {r['e_perp_ratio']:>9.3f} {r['slack_cycles']:>8d} "
            f"{r['member_saturated_cycles']:>8d} {r['failures']:>5d}"
        )
    pg = res[pg_key]
    ratios = "  ".join(
        f"{LABELS[c]}/PG-QP median {res[c]['solve_ms_median'] / pg['solve_ms_median']:.2f}x, "
        f"p99 {res[c]['solve_ms_p99'] / pg['solve_ms_p99']:.2f}x"
        for c in ORDER
        if c != pg_key
    )
    print(f"solve-time ratios (wall): {ratios}")
    cpu = "  ".join(
        f"{LABELS[c]}/PG-QP median {res[c]['solve_cpu_ms_median'] / pg['solve_cpu_ms_median']:.2f}x"
        f", p99 {res[c]['solve_cpu_ms_p99'] / pg['solve_cpu_ms_p99']:.2f}x"
        for c in ORDER
        if c != pg_key
    )
    print(f"solve-time ratios (CPU):  {cpu}")


def solve_benchmark(
    args: argparse.Namespace, plan: StepPlan, cfg: ControllerConfig, report: dict[str, Any]
) -> int:
    """Traversal, then the three controllers' solve times over it (and closed-loop runs)."""
    t0 = time.perf_counter()
    if args.states is not None:
        tr = recorded_traversal(args.states, plan, cfg)
    else:
        tr = closed_loop_traversal(plan, cfg, "pg", args.max_time, args.noise)
    print(
        f"traversal: {tr.source}: {len(tr.states)} cycles, {tr.sim_time_s:.1f} s robot time, "
        f"knot {tr.knots_reached}/{tr.n_knots - 1}, "
        f"{'finished' if tr.finished else 'NOT finished'} "
        f"({time.perf_counter() - t0:.1f} s wall)"
    )
    report["traversal"] = {
        "source": tr.source,
        "cycles": len(tr.states),
        "robot_time_s": tr.sim_time_s,
        "finished": tr.finished,
        "knots_reached": tr.knots_reached,
        "n_knots": tr.n_knots,
        "e_perp_ratio": tr.e_perp_ratio,
    }
    if not tr.states:
        print("no states to time")
        return 1
    if args.save_states is not None:
        np.savez_compressed(
            args.save_states,
            nodes=np.array([st.nodes for st in tr.states]),
            lengths=np.array([st.lengths for st in tr.states]),
            wheel_surface=np.array([st.wheel_surface for st in tr.states]),
            wheel_contact=np.array([st.wheel_contact for st in tr.states]),
        )
        print(f"saved the traversal's states to {args.save_states}")
    print(
        "\nQP solve times over the traversal (same states and references, interleaved"
        + (", paced at the control rate" if args.pace else "")
        + (f", SCHED_FIFO {args.rt_priority}" if args.rt_priority else "")
        + "):"
    )
    res = time_controllers(plan, cfg, tr, args.pace, args.rt_priority)
    print_solve_table(res)
    report["solve"] = res
    if args.baselines_closed_loop:
        print("\nclosed loop on the kinematic step robot (no wall/corner collision modelled):")
        report["closed_loop"] = {}
        for c in ORDER:
            t = closed_loop_traversal(plan, cfg, c, args.max_time, args.noise, keep=False)
            print(
                f"  {LABELS[c]}: {'finished' if t.finished else 'NOT finished'} in "
                f"{t.sim_time_s:.1f} s, last knot {t.knots_reached}/{t.n_knots - 1}, "
                f"E_perp/E {t.e_perp_ratio:.3f}"
            )
            report["closed_loop"][c] = {
                "finished": t.finished,
                "time_s": t.sim_time_s,
                "knots_reached": t.knots_reached,
                "e_perp_ratio": t.e_perp_ratio,
            }
    return 0


# --- main ----------------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="geotruss-control-benchmark",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("--height", type=float, default=0.10, help="target step height [m]")
    ap.add_argument("--source-height", type=float, default=0.10, help="source height [m]")
    ap.add_argument("--synthetic", action="store_true", help="use the synthetic flat plan")
    ap.add_argument("--plan-json", type=Path, help="plan from a geotruss-plan JSON file")
    ap.add_argument("--save-plan-json", type=Path, help="write the plan used (geotruss-plan JSON)")
    ap.add_argument(
        "--states",
        type=Path,
        help="recorded states (.npz) instead of the closed-loop kinematic traversal",
    )
    ap.add_argument(
        "--save-states", type=Path, help="write the traversal's states (.npz, --states format)"
    )
    ap.add_argument(
        "--noise",
        type=float,
        default=0.0,
        help="measurement noise [m] in the closed-loop traversal",
    )
    ap.add_argument(
        "--max-time",
        type=float,
        default=400.0,
        help="longest closed-loop traversal [s of robot time]",
    )
    ap.add_argument("--config", type=Path, default=None, help="controller.yaml")
    ap.add_argument(
        "--loop-duration", type=float, default=60.0, help="node loop-timing run [s]; 0 skips it"
    )
    ap.add_argument(
        "--sched-priority",
        type=int,
        default=None,
        help="run the node with this SCHED_FIFO priority (default: the config's)",
    )
    ap.add_argument(
        "--pace",
        action="store_true",
        help="replay the solve-time cycles on the control-rate grid (as the node)",
    )
    ap.add_argument(
        "--rt-priority",
        type=int,
        default=0,
        help="SCHED_FIFO priority of the solve-time replay (0 = normal)",
    )
    ap.add_argument("--skip-solve", action="store_true", help="only the node loop timing")
    ap.add_argument(
        "--baselines-closed-loop",
        action="store_true",
        help="also run RF-QP and PS-QP in closed loop on the kinematic robot",
    )
    ap.add_argument("--json", type=Path, help="write every number to this file")
    args = ap.parse_args(argv)
    cfg_path = args.config or default_config_path()
    cfg = load_config(cfg_path)
    report: dict[str, Any] = {
        "machine": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS"),
            "load_avg_start": os.getloadavg(),
        },
    }
    plan, plan_text = get_plan(args)
    print(f"plan: {plan_text}")
    if args.save_plan_json is not None:
        from geotruss_planner.plan_cli import plan_to_json

        args.save_plan_json.write_text(json.dumps(plan_to_json(plan, None, None)))
        print(f"saved the plan to {args.save_plan_json}")
    report["plan"] = plan_text
    if not args.skip_solve:
        status = solve_benchmark(args, plan, cfg, report)
        if status:
            return status
    if args.loop_duration > 0:
        prio = args.sched_priority if args.sched_priority is not None else cfg.sched_priority
        print(
            f"\nnode loop timing: {args.loop_duration:.0f} s of the controller node "
            f"(separate process, sched_priority {prio}) against a 50 Hz kinematic rig ..."
        )
        lt = loop_timing(plan, args.loop_duration, cfg_path, args.sched_priority)
        lt["sched_priority"] = (
            args.sched_priority if args.sched_priority is not None else cfg.sched_priority
        )
        report["loop"] = lt
        if "skipped" in lt:
            print(f"  skipped: {lt['skipped']}")
        else:
            print(
                f"  {lt['periods']} periods: mean {lt['mean_ms']:.3f} ms, sd {lt['sd_ms']:.3f} "
                f"ms, min {lt['min_ms']:.2f}, max {lt['max_ms']:.2f} ms; p99 |period - 20 ms| "
                f"= {lt['p99_abs_dev_ms']:.3f} ms, p99.9 {lt['p999_abs_dev_ms']:.3f} ms, "
                f"{lt['over_5ms']} periods off by > 5 ms"
            )
            print(
                f"  in-node PG solve: median {lt['node_solve_ms_median']:.3f} ms, p99 "
                f"{lt['node_solve_ms_p99']:.3f} ms; status fault counts {lt['fault_counts']}; "
                f"reached plan phase {lt['final_plan_phase']} s={lt['final_progress']:.2f}"
            )
    report["machine"]["load_avg_end"] = os.getloadavg()
    print(
        f"\nload average start {report['machine']['load_avg_start']}, "
        f"end {report['machine']['load_avg_end']}"
    )
    if args.json:
        args.json.write_text(json.dumps(report, indent=2, default=float))
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
