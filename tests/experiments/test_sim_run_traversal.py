"""Sim-in-the-loop traversal of the 0.10 m source step through the whole ROS graph (planner,
controller, sim bridge, recorder: four processes), as ``geotruss-sim-run`` runs it.

The machinery is asserted (the run starts, messages cross between the processes into the
recording, the JSON holds every field, the verdict comes from the recording) and so is the
outcome: PG-QP passes the source step under the pass rule.  The real-time factor is printed, not
asserted (speed targets are shown by benchmark scripts, not by timed tests).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from run_result_fields import RUN_RESULT_FIELDS

from geotruss_recording.mcap_reader import read_recording

VENV_BIN = Path(sys.executable).parent

pytestmark = pytest.mark.slow

FIELDS = RUN_RESULT_FIELDS


@pytest.mark.timeout(330)
def test_source_step_traversal_through_the_ros_graph(
    tmp_path: Path, ros_env: dict[str, str]
) -> None:
    out = tmp_path / "run"
    js = tmp_path / "result.json"
    cmd = [
        str(VENV_BIN / "geotruss-sim-run"),
        "--height",
        "0.10",
        "--controller",
        "pg",
        "--out",
        str(out),
        "--json",
        str(js),
        "--timeout",
        "240",
    ]
    env = dict(ros_env)
    env.pop("ROS_DOMAIN_ID", None)  # the runner reserves its own
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=320, cwd=tmp_path)
    text = proc.stdout + proc.stderr
    assert proc.returncode in (0, 1), text
    r = json.loads(js.read_text())
    for f in FIELDS:
        assert f in r, f
    assert set(r["qp_solve_ms"]) >= {"median", "p99"}
    assert r["height"] == 0.10 and r["scenario"] == "source" and r["controller"] == "pg"
    assert r["pipelined"] is True  # geotruss-sim-run's default: 20 ms actuation delay
    assert r["plan"]["ok"], r["plan"]
    # messages really crossed between the processes: the recorder (its own process) holds the
    # sim's states and clock, the controller's commands and status, the planner's plan
    rec = read_recording(r["mcap"])
    for topic in (
        "/truss_state",
        "/clock",
        "/actuator_command",
        "/controller_status",
        "/step_plan",
    ):
        assert rec.count(topic) > 0, (topic, dict(rec.counts))
    assert r["sim_time_s"] is not None and r["sim_time_s"] > 5.0
    rtf = r["real_time_factor"]
    print(f"sim-in-the-loop: passed={r['passed']} RTF={rtf} reason={r['reason']}")
    assert r["passed"], f"traversal did not pass (RTF {rtf}): {r['reason']}"
    # the execution checks of the honest sim: slip per wheel per phase under its bound, the
    # restoration finished, nothing at the holding limit, and the plan compared knot by knot
    ex = r["execution"]
    assert ex["passed"] and ex["restoration_finished"]
    assert 0.0 < ex["max_sideways_slip_per_phase_m"] <= ex["limits"]["slip_bound_m"]
    assert len(ex["sideways_slip_m"]) == 5  # P1-P4 and restoration
    assert ex["time_at_holding_limit_s"] == 0.0
    pve = r["plan_vs_executed"]
    assert pve["knots_reached"] == pve["knots_planned"] > 0
    assert r["force_margin_N"] > 0.0
    # the climb ran through the controller's execute_step action, and its result says it
    # finished the plan
    es = r["execute_step"]
    assert es["accepted"] and es["outcome"] == "finished" and es["success"], es
    assert es["cycles"] > 0 and es["plan_phase"] == 5
    assert proc.returncode == 0
