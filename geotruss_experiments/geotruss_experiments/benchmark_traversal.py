"""Plans and traversals the controller benchmarks time: where the benchmark's states come from.

A plan is the planner's (``plan_step``), a ``geotruss-plan --json`` document, or the flat-ground
synthetic plan; a traversal is the sequence of (state, reference) pairs of one run, driven in
closed loop over :class:`~geotruss_control.kinematic_robot.KinematicStepTruss` or replayed from
recorded states.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from geotruss_control.config import ControllerConfig
from geotruss_control.controller_core import ControllerCore
from geotruss_control.kinematic_robot import KinematicStepTruss, synthetic_plan
from geotruss_control.sequencer import Reference
from geotruss_core.step_plan import StepPlan, TrussStateSample
from geotruss_core.truss.contact import Surface

__all__ = [
    "LABELS",
    "ORDER",
    "Traversal",
    "closed_loop_traversal",
    "get_plan",
    "plan_from_json",
    "recorded_traversal",
]

#: Display names of the three controllers, and the order they are timed and printed in.
LABELS = {"pg": "PG-QP", "rf": "RF-QP", "ps": "PS-QP"}
ORDER = ("pg", "rf", "ps")
FREE = (Surface.NONE,) * 4


def plan_from_json(doc: dict[str, Any]) -> StepPlan:
    """A StepPlan from the JSON document of ``geotruss-plan`` (plan_cli.plan_to_json)."""
    from geotruss_core.step_plan import Configuration, PhasePlan, wheel_surfaces

    def conf(c: dict[str, Any]) -> Configuration:
        return Configuration(
            np.asarray(c["nodes"], dtype=float), np.asarray(c["lengths"], dtype=float)
        )

    phases = tuple(
        PhasePlan(
            name=ph["name"],
            contact_phase=int(ph["contact_phase"]),
            method=ph["method"],
            reason=ph["reason"],
            endpoint=conf(ph["endpoint"]),
            knots=tuple(conf(k) for k in ph["knots"]),
            knot_progress=np.array([float(k["s"]) for k in ph["knots"]]),
            knot_surfaces=tuple(wheel_surfaces(k["surfaces"]) for k in ph["knots"]),
            min_load_multiplier=float(ph["min_load_multiplier"]),
            min_stroke_reserve=float(ph["min_stroke_reserve"]),
        )
        for ph in doc["phases"]
    )
    return StepPlan(
        source_height=float(doc["source_height"]),
        target_height=float(doc["target_height"]),
        step_distance=float(doc["step_distance"]),
        member_force_limit=float(doc["member_force_limit"]),
        friction=float(doc["friction"]),
        nominal=conf(doc["nominal"]),
        phases=phases,
        primitives=np.asarray(doc["primitives"], dtype=float),
    )


def get_plan(args: argparse.Namespace) -> tuple[StepPlan, str]:
    if args.plan_json is not None:
        return plan_from_json(json.loads(args.plan_json.read_text())), f"plan {args.plan_json}"
    if args.synthetic:
        return synthetic_plan(), "synthetic flat-ground plan (geotruss_control.kinematic_robot)"
    try:
        from geotruss_planner.planning import PlanCache, PlanRequest, plan_step
    except ImportError as err:  # pragma: no cover - planner missing
        return synthetic_plan(), f"synthetic plan (planner not importable: {err})"
    t0 = time.perf_counter()
    res = plan_step(
        PlanRequest(target_height=args.height, source_height=args.source_height),
        PlanCache(),
        default_source=args.source_height,
    )
    if not res.success or res.plan is None:
        return synthetic_plan(), f"synthetic plan (planner failed: {res.message})"
    return res.plan, (
        f"planner plan {args.source_height:.3f} -> {args.height:.3f} m "
        f"({res.message}, {time.perf_counter() - t0:.1f} s)"
    )


@dataclass
class Traversal:
    states: list[TrussStateSample] = field(default_factory=list)
    refs: list[Reference] = field(default_factory=list)
    finished: bool = False
    sim_time_s: float = 0.0
    source: str = ""
    knots_reached: int = 0
    n_knots: int = 0
    e_perp_ratio: float = float("nan")


def closed_loop_traversal(
    plan: StepPlan,
    cfg: ControllerConfig,
    name: str,
    max_time: float,
    noise: float,
    seed: int = 0,
    keep: bool = True,
) -> Traversal:
    """Drive the kinematic step robot through the plan with one controller."""
    rng = np.random.default_rng(seed)
    core = ControllerCore(cfg.replace(controller=name))
    core.set_plan(plan)
    robot = KinematicStepTruss(plan.nominal.nodes, plan.target_height, plan.step_distance)
    tr = Traversal(
        source=f"closed loop, {LABELS[name]} on the kinematic step robot",
        n_knots=core._plan.sequencer.n_knots if core._plan else 0,
    )
    t = 0.0
    for _ in range(int(max_time / cfg.dt)):
        st = robot.state()
        if noise > 0.0:
            st = TrussStateSample(
                stamp=st.stamp,
                nodes=st.nodes + rng.normal(scale=noise, size=(9, 3)),
                lengths=st.lengths + rng.normal(scale=noise, size=21),
                wheel_contact=st.wheel_contact,
                wheel_surface=st.wheel_surface,
                phase=st.phase,
            )
        core.feed_state(st, t)
        out = core.tick(t)
        ref = out.reference
        if ref is None or out.status.fault_code not in (0, 3):
            tr.source += f" (stopped: {out.status.fault_text})"
            break
        tr.knots_reached = max(tr.knots_reached, ref.knot)
        if ref.finished:
            tr.finished = True
            break
        if keep:
            tr.states.append(st)
            tr.refs.append(ref)
        robot.step_command(
            np.r_[out.command.member_rates, out.command.wheel_speeds], cfg.dt, ref.sigma
        )
        t += cfg.dt
    tr.sim_time_s = t
    tr.e_perp_ratio = core.run.e_perp_ratio
    return tr


def recorded_traversal(path: Path, plan: StepPlan, cfg: ControllerConfig) -> Traversal:
    """States from an .npz file, references from the PG sequencer fed with them."""
    data = np.load(path)
    n = data["lengths"].shape[0]
    contact = data["wheel_contact"] if "wheel_contact" in data else data["wheel_surface"] != 0
    core = ControllerCore(cfg.replace(controller="pg"))
    core.set_plan(plan)
    seq = core._plan.sequencer if core._plan else None
    assert seq is not None
    tr = Traversal(source=f"recorded states {path} ({n} samples)", n_knots=seq.n_knots)
    for i in range(n):
        st = TrussStateSample(
            stamp=i * cfg.dt,
            nodes=data["nodes"][i],
            lengths=data["lengths"][i],
            wheel_contact=np.asarray(contact[i], dtype=bool),
            wheel_surface=np.asarray(data["wheel_surface"][i], dtype=np.uint8),
        )
        ref = seq.update(st)
        tr.knots_reached = max(tr.knots_reached, ref.knot)
        if ref.finished:
            tr.finished = True
            break
        tr.states.append(st)
        tr.refs.append(ref)
    return tr
