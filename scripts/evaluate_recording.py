"""Apply ``geotruss-sim-run``'s evaluation (pass rule, execution checks, plan against execution)
to an existing recording, e.g. of a run whose runner was interrupted before it wrote its JSON.

    .venv/bin/python scripts/evaluate_recording.py RUN.mcap --height H [--scenario NAME]
        [--truth-topic /sim/truth] [--can-stats can_stats.json] --stop-reason TEXT --json OUT.json

``--can-stats``: a geotruss-hil-run's HIL statistics file; its CAN summary goes in ``can`` and its
state-estimator score in ``state_estimation``, as geotruss-hil-run writes them.

The run's start is the first truth sample after the plan was recorded; live-only fields (wall
times, real-time factor, the controller's last status) are left empty.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from geotruss_experiments import climb_watch, run_evaluation, sim_run
from geotruss_recording.mcap_reader import read_recording
from geotruss_sim.scenarios import get_scenario


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("mcap", type=Path)
    ap.add_argument("--height", type=float, required=True)
    ap.add_argument("--scenario", default=None)
    ap.add_argument("--controller", default="pg")
    ap.add_argument("--truth-topic", default="")
    ap.add_argument("--can-stats", type=Path, default=None)
    ap.add_argument("--stop-reason", required=True)
    ap.add_argument("--json", type=Path, required=True)
    a = ap.parse_args()
    sc = get_scenario(a.scenario, a.height)
    topic = a.truth_topic or climb_watch.truth_topic_of(sc)
    rec = read_recording(a.mcap, topics=[topic, "/step_plan", "/controller_status"])
    states = rec.decoded(topic)
    stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for _, m in states]
    status = rec.decoded("/controller_status")
    live = climb_watch.LiveRun(
        plan_ok=bool(rec.decoded("/step_plan")),
        t_start=stamps[0],
        t_end=stamps[-1],
        stop_reason=a.stop_reason,
        last_plan_phase=int(status[-1][1].plan_phase) if status else -1,
        last_progress=float(status[-1][1].progress) if status else float("nan"),
    )
    out = run_evaluation.evaluate(sc, a.controller, live, a.mcap, truth_topic=topic)
    out["evaluated_after_the_run"] = True
    if a.can_stats is not None:
        from geotruss_experiments import hil_run

        out["can"] = hil_run.can_summary(a.can_stats)
        out["state_estimation"] = out["can"].pop("state_estimation", None)
    a.json.write_text(json.dumps(sim_run._clean(out), indent=2, allow_nan=False) + "\n")
    print(("PASS" if out["passed"] else "FAIL") + ": " + out["reason"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
