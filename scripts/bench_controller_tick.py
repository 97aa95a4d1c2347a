#!/usr/bin/env python3
"""Benchmark: wall time of ``ControllerCore.tick`` per cycle, split into its components.

    .venv/bin/python scripts/bench_controller_tick.py [--plan-json PLAN.json] [--duration 60]

The three controllers (pg, ps, rf), each with its own :class:`ControllerCore` and its own
:class:`~geotruss_control.kinematic_robot.KinematicStepTruss`, drive through the planner's plan
in closed loop, interleaved cycle by cycle so that they see the same machine load.  Only the
``tick`` call is timed (the kinematic robot's step is not); inside it the components are timed
by thin wrappers around

- ``filter``: ``MeasurementFilter.update``;
- ``sequencer``: ``Sequencer.update`` (progress, reference, contacts);
- ``build_problem``: ``qp_problem.build_problem`` (input map, support rows, task error, input box);
- ``solve``: ``QPController.solve`` (formulation, proxsuite update and warm-started solve);
- ``metrics+rest``: the remainder of the tick (the measured task outputs shared by the sequencer
  and the QP, E_perp/E, saturation flags, run metrics, status).

The wrappers cost well under a microsecond each, included in the components.  Prints, per
controller, the median / p90 / p99 of every component and of the whole tick [ms].  Without
``--plan-json`` the plan is made by the planner (``--source`` -> ``--target``, ~10 s); a JSON
written by ``geotruss-plan --json`` skips that.  ``--profile N`` runs the same traversal under
cProfile afterwards and prints its N most expensive functions (internal time).

The machine's other load shows up in p99: compare runs made back to back, or better, old and new
code interleaved in one process.  BLAS is single-threaded (``OMP_NUM_THREADS`` and
``OPENBLAS_NUM_THREADS`` default to 1 in the venv's start-up hook,
:func:`geotruss_core.ros_environment.pth_line`).
"""

from __future__ import annotations

import argparse
import cProfile
import gc
import json
import pstats
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from geotruss_control import controller_core
from geotruss_control.config import ControllerConfig
from geotruss_control.controller_core import ControllerCore
from geotruss_control.kinematic_robot import KinematicStepTruss
from geotruss_core.step_plan import StepPlan, TrussStateSample
from geotruss_experiments.benchmark_traversal import LABELS, plan_from_json

COMPONENTS = ("filter", "sequencer", "build_problem", "solve")
COLUMNS = (*COMPONENTS, "metrics+rest", "tick")
CONTROLLERS = ("pg", "ps", "rf")


def get_plan(args: argparse.Namespace) -> tuple[StepPlan, str]:
    if args.plan_json is not None:
        return plan_from_json(json.loads(args.plan_json.read_text())), f"plan {args.plan_json}"
    from geotruss_planner.planning import PlanCache, PlanRequest, plan_step

    t0 = time.perf_counter()
    req = PlanRequest(target_height=args.target, source_height=args.source)
    res = plan_step(req, PlanCache(), default_source=args.source)
    if not res.success or res.plan is None:
        raise SystemExit(f"planner failed: {res.message}")
    return res.plan, (
        f"planner plan {args.source:.3f} -> {args.target:.3f} m "
        f"({res.message}, {time.perf_counter() - t0:.1f} s)"
    )


class _Timed:
    """``fn`` wrapped so that each call adds its wall time [s] to ``acc[key]``."""

    def __init__(self, fn: Callable[..., Any], acc: dict[str, float], key: str) -> None:
        self.fn, self.acc, self.key = fn, acc, key

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return self.fn(*args, **kwargs)
        finally:
            self.acc[self.key] += time.perf_counter() - t0


class _Run:
    """One controller in closed loop over its own kinematic robot, per-component timing."""

    def __init__(self, name: str, plan: StepPlan, cfg: ControllerConfig, seed: int) -> None:
        self.name = name
        self.cfg = cfg.replace(controller=name)
        self.core = ControllerCore(self.cfg)
        self.core.set_plan(plan)
        self.robot = KinematicStepTruss(plan.nominal.nodes, plan.target_height, plan.step_distance)
        self.rng = np.random.default_rng(seed)
        self.acc = dict.fromkeys(COMPONENTS, 0.0)
        self.rows: list[list[float]] = []
        self.t = 0.0
        self.done = ""
        self.knot = 0
        self.wrapped = False

    def wrap(self) -> None:
        """Instrument the filter, sequencer and QP object of this core (build_problem is the
        module-level wrapper installed by :func:`run`, which times into the current run)."""
        core = self.core
        flt = core._filter
        flt.update = _Timed(flt.update, self.acc, "filter")  # type: ignore[method-assign]
        assert core._plan is not None
        seq = core._plan.sequencer
        seq.update = _Timed(seq.update, self.acc, "sequencer")  # type: ignore[method-assign]
        ctrl = core.controller()
        ctrl.solve = _Timed(ctrl.solve, self.acc, "solve")  # type: ignore[method-assign]
        self.wrapped = True

    def step(self, noise: float, timed: bool = True) -> None:
        st = self.robot.state()
        if noise > 0.0:
            st = TrussStateSample(
                stamp=st.stamp,
                nodes=st.nodes + self.rng.normal(scale=noise, size=(9, 3)),
                lengths=st.lengths + self.rng.normal(scale=noise, size=21),
                wheel_contact=st.wheel_contact,
                wheel_surface=st.wheel_surface,
                phase=st.phase,
            )
        self.core.feed_state(st, self.t)
        for k in self.acc:
            self.acc[k] = 0.0
        t0 = time.perf_counter()
        out = self.core.tick(self.t)
        total = time.perf_counter() - t0
        if timed:
            parts = [self.acc[k] for k in COMPONENTS]
            self.rows.append([*parts, total - sum(parts), total])
        ref = out.reference
        if ref is None or out.status.fault_code not in (0, 3):
            self.done = f"stopped: {out.status.fault_text}"
            return
        self.knot = max(self.knot, ref.knot)
        if ref.finished:
            self.done = "finished"
            return
        u = np.r_[out.command.member_rates, out.command.wheel_speeds]
        self.robot.step_command(u, self.cfg.dt, ref.sigma)
        self.t += self.cfg.dt


def run(
    plan: StepPlan,
    cfg: ControllerConfig,
    names: Sequence[str],
    duration: float,
    noise: float,
    seed: int,
    timed: bool = True,
) -> list[_Run]:
    """The closed-loop traversals of ``names``, interleaved cycle by cycle."""
    runs = [_Run(n, plan, cfg, seed) for n in names]
    current: list[_Run] = []
    original = controller_core.build_problem

    def build_problem(*args: Any, **kwargs: Any) -> Any:
        acc = current[0].acc
        t0 = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            acc["build_problem"] += time.perf_counter() - t0

    if timed:
        for r in runs:
            r.wrap()
        controller_core.build_problem = build_problem  # type: ignore[assignment]
    gc.collect()
    try:
        for _ in range(int(round(duration / cfg.dt))):
            active = [r for r in runs if not r.done]
            if not active:
                break
            for r in active:
                current[:] = [r]
                r.step(noise, timed)
    finally:
        controller_core.build_problem = original
    return runs


def _stats(a: np.ndarray) -> tuple[float, float, float]:
    return tuple(float(np.percentile(a, q)) * 1e3 for q in (50, 90, 99))  # type: ignore[return-value]


def print_table(runs: list[_Run]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    head = f"{'':<7} {'cycles':>6}  " + "  ".join(f"{c:>22}" for c in COLUMNS)
    sub = f"{'':<7} {'':>6}  " + "  ".join(f"{'median    p90    p99':>22}" for _ in COLUMNS)
    print(head)
    print(sub)
    print("-" * len(sub))
    for r in runs:
        a = np.asarray(r.rows)
        cols = {c: _stats(a[:, k]) for k, c in enumerate(COLUMNS)}
        cells = "  ".join(f"{'':>1}{m:7.3f}{p90:7.3f}{p99:7.3f}" for m, p90, p99 in cols.values())
        print(f"{LABELS[r.name]:<7} {len(a):>6d}  {cells}")
        out[r.name] = {"cycles": len(a), "end": r.done or f"time limit (knot {r.knot})"}
        for c, v in cols.items():
            out[r.name][f"{c}_ms"] = dict(zip(("median", "p90", "p99"), v, strict=True))
    print("(ms; metrics+rest = tick minus the four components)")
    for r in runs:
        print(f"  {LABELS[r.name]}: {r.done or f'time limit reached at knot {r.knot}'}")
    return out


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--plan-json",
        type=Path,
        default=None,
        help="plan written by `geotruss-plan --json` (default: run the planner)",
    )
    ap.add_argument(
        "--source",
        type=float,
        default=0.10,
        help="planner source step height [m] without --plan-json (default 0.10)",
    )
    ap.add_argument(
        "--target",
        type=float,
        default=0.10,
        help="planner target step height [m] without --plan-json (default 0.10)",
    )
    ap.add_argument(
        "--duration",
        type=float,
        default=60.0,
        help="simulated seconds per controller (50 Hz cycles; default 60)",
    )
    ap.add_argument(
        "--controllers",
        nargs="+",
        choices=CONTROLLERS,
        default=list(CONTROLLERS),
        help="controllers to run (default: pg ps rf)",
    )
    ap.add_argument(
        "--noise",
        type=float,
        default=0.0,
        help="sd of Gaussian noise on the measured nodes and lengths [m]",
    )
    ap.add_argument("--seed", type=int, default=0, help="noise seed")
    ap.add_argument(
        "--profile",
        type=int,
        default=0,
        metavar="N",
        help="also run untimed under cProfile and print the N top functions",
    )
    ap.add_argument("--json", type=Path, default=None, help="write the table as JSON here")
    args = ap.parse_args(argv)
    if args.duration <= 0.0:
        ap.error("--duration must be > 0")

    plan, source = get_plan(args)
    cfg = ControllerConfig()
    print(
        f"{source}; {args.duration:g} s per controller at {cfg.rate_hz:g} Hz, "
        f"noise {args.noise:g} m",
        file=sys.stderr,
    )
    runs = run(plan, cfg, args.controllers, args.duration, args.noise, args.seed)
    res = print_table(runs)
    if args.profile > 0:
        prof = cProfile.Profile()
        prof.enable()
        run(plan, cfg, args.controllers, args.duration, args.noise, args.seed, timed=False)
        prof.disable()
        pstats.Stats(prof).sort_stats("tottime").print_stats(args.profile)
    if args.json is not None:
        args.json.write_text(json.dumps({"plan": source, "results": res}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
