"""The sim bridge node across processes: state out, commands in (lockstep), stale commands,
malformed commands, /sim/reset, plans, parameter validation and clean shutdown."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable

import pytest
from sim_helpers import NODES, VENV_BIN, Proc

from geotruss_core.truss.contact import Surface

pytestmark = pytest.mark.slow

SIM = str(VENV_BIN / "geotruss-sim-node")
G = int(Surface.GROUND)


def _result(proc: Proc) -> dict:
    assert proc.wait(90.0) == 0, proc.text()
    line = [x for x in proc.text().splitlines() if x.startswith("RESULT ")]
    assert line, proc.text()
    return json.loads(line[-1][len("RESULT ") :])


@pytest.mark.parametrize("pipelined", [False, True])
def test_commands_and_states_cross_processes(
    sim_ros_env: dict[str, str], sim_spawn: Callable[..., Proc], pipelined: bool
) -> None:
    sim = sim_spawn(
        "sim",
        [
            SIM,
            "--ros-args",
            "-r",
            "__node:=sim",
            "-p",
            "wait_for_plan:=false",
            "-p",
            f"pipelined:={str(pipelined).lower()}",
            "-p",
            "lockstep_timeout_s:=0.05",
            "-p",
            "status_period_s:=0.0",
        ],
        sim_ros_env,
    )
    client = sim_spawn(
        "client", [sys.executable, str(NODES / "sim_client.py"), "commands"], sim_ros_env
    )
    r = _result(client)
    assert r["first_surface"] == [G, G, G, G]
    # lockstep: one state per 20 ms of sim time, every one answered, the robot drove backwards
    assert r["stamp_steps"] == [0.02]
    assert r["lockstep_states"] > 50
    assert all(v == pytest.approx(-1.5, abs=0.15) for v in r["driving_speeds"])
    assert r["moved_x"] < -0.1
    # silence: the sim steps on (timeout), the stale command stops the wheels
    assert r["stale_sim_advance"] > 0.5
    assert all(abs(v) < 0.05 for v in r["stale_speeds"])
    # a NaN command is rejected: wheels stay stopped, the state stays finite
    assert all(abs(v) < 0.05 for v in r["nan_speeds"])
    assert r["finite_after_nan"]
    assert "rejected actuator command" in sim.text()
    # reset: back at the start pose, /clock monotonic
    assert r["reset"] is True, r["reset_message"]
    assert r["reset_x"] == pytest.approx(r["start_x"], abs=2e-3)
    assert r["time_monotonic"]
    # parameters: refused with the reason, or applied (world parameters on the next reset)
    assert r["set_bad_rtf"][0] is False and "real_time_factor" in r["set_bad_rtf"][1]
    assert r["set_bad_scenario"][0] is False and "unknown scenario" in r["set_bad_scenario"][1]
    assert r["set_height"][0] is True
    assert "H=0.200 m" in r["reset_after_height"]
    sim.interrupt()
    assert sim.wait(10.0) == 0


def test_clock_waits_for_a_plan_and_starts_from_its_pose(
    sim_ros_env: dict[str, str], sim_spawn: Callable[..., Proc]
) -> None:
    sim_spawn(
        "sim",
        [
            SIM,
            "--ros-args",
            "-p",
            "wait_for_plan:=true",
            "-p",
            "lockstep_timeout_s:=0.05",
            "-p",
            "status_period_s:=0.0",
        ],
        sim_ros_env,
    )
    client = sim_spawn(
        "client", [sys.executable, str(NODES / "sim_client.py"), "plan"], sim_ros_env
    )
    r = _result(client)
    assert r["clock_still"]
    assert r["placed"], r
    assert r["clock_runs"]


@pytest.mark.parametrize(
    "arg, needle",
    [
        ("real_time_factor:=-1.0", "real_time_factor"),
        ("scenario:=nowhere", "unknown scenario"),
        ("publish_rate_hz:=50", "wrong type"),
    ],
)
def test_bad_parameters_exit_2_with_the_reason(
    sim_ros_env: dict[str, str], sim_spawn: Callable[..., Proc], arg: str, needle: str
) -> None:
    p = sim_spawn("sim", [SIM, "--ros-args", "-p", arg], sim_ros_env)
    code = p.wait(60.0)
    assert code == 2, p.text()
    assert needle in p.text()
