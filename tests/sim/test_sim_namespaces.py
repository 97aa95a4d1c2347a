"""Two sim nodes under two namespaces on one ROS domain: a command published in /robot_a reaches
robot_a's sim and not robot_b's, and each robot's truss_state stream is its own."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable

import pytest
from sim_helpers import NODES, VENV_BIN, Proc

pytestmark = pytest.mark.slow

SIM = str(VENV_BIN / "geotruss-sim-node")


def _sim_argv(namespace: str) -> list[str]:
    return [
        SIM,
        "--ros-args",
        "-r",
        f"__ns:=/{namespace}",
        "-p",
        "wait_for_plan:=false",
        "-p",
        "lockstep_timeout_s:=0.01",
        "-p",
        "status_period_s:=0.0",
    ]


def test_two_namespaced_sims_on_one_domain_do_not_hear_each_other(
    sim_ros_env: dict[str, str], sim_spawn: Callable[..., Proc]
) -> None:
    sims = {ns: sim_spawn(ns, _sim_argv(ns), sim_ros_env) for ns in ("robot_a", "robot_b")}
    client = sim_spawn(
        "client", [sys.executable, str(NODES / "namespace_client.py"), "6.0"], sim_ros_env
    )
    assert client.wait(90.0) == 0, client.text()
    line = [x for x in client.text().splitlines() if x.startswith("RESULT ")]
    assert line, client.text()
    r = json.loads(line[-1][len("RESULT ") :])
    a, b = r["robot_a"], r["robot_b"]

    # the graph: each sim publishes its own namespaced stream, nothing on the root names
    pubs, subs = r["graph"]["publishers"], r["graph"]["subscribers"]
    assert pubs == {"/truss_state": 0, "/robot_a/truss_state": 1, "/robot_b/truss_state": 1}
    assert subs["/actuator_command"] == 0
    assert subs["/robot_a/actuator_command"] == 1 and subs["/robot_b/actuator_command"] == 1
    assert r["graph"]["services"] == ["/robot_a/sim/reset", "/robot_b/sim/reset"]

    # both streams ran: each sim steps on its own (lockstep time-out without commands)
    assert a["n"] > 30 and b["n"] > 30, r
    # robot_a got the commands: its wheels turn at the commanded speed and it drove backwards
    assert a["late_wheel_speeds"] == pytest.approx([-1.5] * 4, abs=0.15)
    assert a["moved_x"] < -0.03, r
    # robot_b heard none of them: wheels still, robot in place
    assert b["late_wheel_speeds"] == pytest.approx([0.0] * 4, abs=0.05)
    assert abs(b["moved_x"]) < 0.02, r
    for ns, sim in sims.items():
        assert "rejected actuator command" not in sim.text(), ns
        sim.interrupt()
        assert sim.wait(10.0) == 0, sim.text()
