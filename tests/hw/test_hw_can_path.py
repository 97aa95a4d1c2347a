"""The CAN path end to end, for a short while: planner, controller, hardware bridge with 25
emulated modules backed by MuJoCo, recorder (four processes), as ``geotruss-hil-run`` runs it.

``--duration 15`` stops the run after 15 s of robot time (the full traversal takes ~350 s and is
``geotruss-hil-run --height 0.10``, a benchmark, not a CI test).  Asserted: the plan is made,
the robot is placed and starts the plan, set-point and feedback frames cross the virtual bus,
the truss state the controller gets comes from CAN feedback (member lengths are encoder counts),
no fault is latched, and the bus load stays below 50 % of 1 Mbit/s.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from run_result_fields import RUN_RESULT_FIELDS

from geotruss_core import ros_environment as rosenv
from geotruss_core.truss.geometry import DEFAULT_PARAMS
from geotruss_hw.protocol import POSITION_LSB
from geotruss_recording.mcap_reader import read_recording

pytest.importorskip("mujoco")

VENV_BIN = Path(sys.executable).parent
FIELDS = (*RUN_RESULT_FIELDS, "can")


@pytest.mark.timeout(200)
def test_can_path_runs_the_plan_without_faults(tmp_path: Path) -> None:
    out = tmp_path / "run"
    js = tmp_path / "result.json"
    cmd = [
        str(VENV_BIN / "geotruss-hil-run"),
        "--height",
        "0.10",
        "--duration",
        "15",
        "--out",
        str(out),
        "--json",
        str(js),
        "--timeout",
        "180",
    ]
    env = rosenv.ros_env()
    env.pop("ROS_DOMAIN_ID", None)  # the runner reserves its own
    env.update(
        {
            "ROS_LOG_DIR": str(tmp_path / "ros_log"),
            "PYTHONUNBUFFERED": "1",
            "MUJOCO_GL": "egl",
            "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        }
    )
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=195, cwd=tmp_path)
    text = proc.stdout + proc.stderr
    assert proc.returncode in (0, 1), text
    r = json.loads(js.read_text())
    for f in FIELDS:
        assert f in r, f
    assert r["plan"]["ok"], r["plan"]
    assert "15 s reached" in r["stop_reason"], r["stop_reason"]
    assert r["sim_time_s"] is not None and r["sim_time_s"] > 14.0, r
    # the robot started the plan (the controller is past its first knots, no tip-over)
    assert r["last_plan_phase"] >= 0
    assert r["verdict"]["max_abs_roll_deg"] < 10.0 and r["verdict"]["max_abs_pitch_deg"] < 10.0
    can = r["can"]
    assert "error" not in can, can
    assert can["frames"]["setpoint"] > 15 * 50 * 25 * 0.9, can["frames"]  # 25 set-points/period
    assert can["frames"]["feedback"] > 15 * 50 * 25 * 0.9, can["frames"]
    assert can["frames"]["heartbeat"] > 0
    assert can["faults"]["latched"] == 0, can["fault_events"]
    assert can["faults"]["errors"] == 0, can["fault_events"]
    assert can["emulator"]["rx_errors"] == 0 and can["bridge_counters"]["garbled"] == 0
    assert can["bus_load_robot_time_worst_case_stuffing"] < 0.5
    assert can["placed"] and can["sim_error"] is None
    # the controller's truss state came over CAN: lengths are encoder counts, and match the sim
    rec = read_recording(r["mcap"])
    for topic in (
        "/truss_state",
        "/sim/truth",
        "/actuator_command",
        "/controller_status",
        "/step_plan",
        "/diagnostics",
    ):
        assert rec.count(topic) > 0, (topic, dict(rec.counts))
    states = [m for _, m in rec.decoded("/truss_state")][-200:]
    ext = np.array([list(m.lengths) for m in states]) - DEFAULT_PARAMS.length_min
    counts = ext / POSITION_LSB
    assert np.allclose(counts, np.round(counts), atol=1e-3)
    truth = [m for _, m in rec.decoded("/sim/truth")][-200:]
    lt = np.array([list(m.lengths) for m in truth])
    ls = np.array([list(m.lengths) for m in states])
    n = min(len(lt), len(ls))
    # one period apart at most (feedback is one bus period old): 6.5 mm/s * 20 ms + LSB
    assert np.max(np.abs(lt[-n:].mean(axis=0) - ls[-n:].mean(axis=0))) < 1e-3
    # the controller commanded motion and the members moved
    cmds = np.array([list(m.member_rates) for _, m in rec.decoded("/actuator_command")])
    assert np.max(np.abs(cmds)) > 1e-4
    print(
        f"CAN path: {can['frames_total']} frames, bus load "
        f"{100 * can['bus_load_robot_time']:.1f} %, RTF {r['real_time_factor']}, "
        f"plan phase {r['last_plan_phase']}"
    )
