"""Score the hardware state estimator on model truth along planned climbs (no sim, no ROS).

For each height: plan_source(height) -> the plan's knots (start stance, then every knot with its
support surfaces and unload caps) -> model truth (geotruss_hw.state_estimation.model_truth, each
knot held for the time the robot needs to get there at its rated speeds) -> sensor model
(geotruss_hw.sensor_model, default figures, one seed) -> StateEstimator, told the active knot's
planned surfaces as the controller would -> scores
(geotruss_hw.state_estimation.scoring, estimate k against truth k - latency).

    .venv/bin/python scripts/score_state_estimator.py --heights 0.10 0.075 0.195 \
        --out docs/data/state_estimation_model.json

0.10 m is the height the estimator's thresholds were set on; 0.075 and 0.195 m judge them.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from geotruss_core.truss.contact import PHASE_SURFACES, ContactPhase, Step
from geotruss_core.truss.geometry import DEFAULT_PARAMS
from geotruss_hw.sensor_model import SensorFigures, SensorModel
from geotruss_hw.state_estimation import EstimatorConfig, StateEstimator
from geotruss_hw.state_estimation.model_truth import KnotTruth, knot_trajectory
from geotruss_hw.state_estimation.scoring import score_run
from geotruss_planner.planning.core import PlannerOptions, plan_source


def plan_knots(height: float) -> list[KnotTruth]:
    """The start stance and every solved knot of plan_source(height), with unload caps [N]."""
    weight = DEFAULT_PARAMS.total_mass * DEFAULT_PARAMS.gravity
    plan = plan_source(height)
    knots = [KnotTruth(plan.start, PHASE_SURFACES[ContactPhase.GROUND], {})]
    for phase in plan.phases:
        for k in phase.knots:
            if not k.solution.success:
                raise SystemExit(f"{height} m: knot of {phase.name} not solved")
            caps = {w: f * weight for w, f in k.spec.load_fractions}
            if k.spec.unload:
                caps[k.spec.unload[0]] = k.spec.unload[1] * weight
            knots.append(KnotTruth(k.solution.nodes, tuple(k.spec.surfaces), caps))
    return knots


def score_height(height: float, seed: int, figures: SensorFigures) -> dict[str, object]:
    knots = plan_knots(height)
    traj = knot_trajectory(knots)
    cfg = EstimatorConfig(step=Step(height, PlannerOptions().wall_x), initial_nodes=knots[0].nodes)
    est = StateEstimator(cfg)
    sensors = SensorModel(figures, seed=seed)
    estimates = []
    t0 = time.perf_counter()
    for sample, record in traj:  # the plan's knot surfaces: what the controller knows
        expected = tuple(int(x) for x in record.surfaces)
        estimates.append(est.update(sensors.measure(sample), expected))  # type: ignore[arg-type]
    elapsed = time.perf_counter() - t0
    score = score_run([r for _, r in traj], estimates, lag=figures.latency_periods)
    return {
        "height_m": height,
        "role": "tuning" if abs(height - 0.10) < 1e-9 else "judging",
        "knots": len(knots),
        "seed": seed,
        "mean_update_ms": 1e3 * elapsed / len(traj),
        "score": score.as_dict(),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--heights", type=float, nargs="+", default=[0.10, 0.075, 0.195])
    ap.add_argument("--seed", type=int, default=18)
    ap.add_argument("--out", type=Path, default=Path("docs/data/state_estimation_model.json"))
    args = ap.parse_args()
    figures = SensorFigures()
    runs: list[dict[str, object]] = []
    for h in args.heights:  # the file is rewritten after each height, so a long run keeps results
        runs.append(score_height(h, args.seed, figures))
        write(args, figures, runs)
        print(h, json.dumps(runs[-1]["score"]), flush=True)


def write(args: argparse.Namespace, figures: SensorFigures, runs: list[dict[str, object]]) -> None:
    """The JSON of the runs so far."""
    out = {
        "command": "scripts/score_state_estimator.py --heights "
        + " ".join(f"{h:g}" for h in args.heights),
        "sensor_figures": asdict(figures),
        "estimator_config": {
            k: v
            for k, v in asdict(EstimatorConfig(Step(0.1), np.zeros((9, 3)) + np.eye(9, 3))).items()
            if k not in ("step", "initial_nodes", "params", "initial_surfaces")
        },
        "runs": runs,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
