"""geotruss_msgs from the venv: import with no environment set by hand, a TrussState published
in one process and received in another, a PlanStep call answered across processes."""

from __future__ import annotations

import signal
import subprocess
import sys
import uuid

from bringup_helpers import NODES, REPO


def _run_with_empty_environment(code: str) -> subprocess.CompletedProcess[str]:
    """``python -c code`` with the venv's interpreter, nothing but HOME and PATH set, from /."""
    return subprocess.run(
        [sys.executable, "-c", code],
        env={"HOME": "/tmp", "PATH": "/usr/bin:/bin"},
        cwd="/",
        capture_output=True,
        text=True,
        timeout=60,
    )


def test_msgs_import_with_empty_environment() -> None:
    code = (
        "from geotruss_msgs.msg import *; from geotruss_msgs.srv import PlanStep; "
        "import geotruss_msgs.msg as m; "
        "assert len(m.TrussState().lengths) == 21 and len(m.StepPlan().primitives) == 84; "
        "assert m.TrussState.PHASE_TOP == 4; print(PlanStep.Request().target_height)"
    )
    r = _run_with_empty_environment(code)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "0.0"


def test_venv_defaults_without_environment() -> None:
    """The venv's .pth hook: rclpy imports and the DDS rule holds with an empty environment."""
    code = (
        "import os, rclpy, ament_index_python.packages as a; "
        "print(os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'], os.environ['RMW_IMPLEMENTATION'],"
        " a.get_package_share_directory('geotruss_msgs'))"
    )
    r = _run_with_empty_environment(code)
    assert r.returncode == 0, r.stderr
    rng, rmw, share = r.stdout.split()
    assert (rng, rmw) == ("LOCALHOST", "rmw_fastrtps_cpp")
    assert share.endswith("share/geotruss_msgs")


def test_planner_package_does_not_import_rclpy() -> None:
    code = (
        "import sys, geotruss_planner, geotruss_core.param_schema, geotruss_core.ros_environment, "
        "geotruss_bringup.launcher; print('rclpy' in sys.modules)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "False"


def test_truss_state_across_processes(ros_env, spawn) -> None:
    nonce = "n" + uuid.uuid4().hex[:8]  # a letter first: ROS reads "12e45678" as a float
    talker = spawn(
        "talker",
        [
            sys.executable,
            str(NODES / "truss_talker.py"),
            "--ros-args",
            "-p",
            f"nonce:={nonce}",
            "-p",
            "rate_hz:=50.0",
        ],
        ros_env,
    )
    listener = spawn(
        "listener",
        [
            sys.executable,
            str(NODES / "truss_listener.py"),
            "--ros-args",
            "-p",
            f"nonce:={nonce}",
            "-p",
            "count:=5",
            "-p",
            "timeout_s:=30.0",
        ],
        ros_env,
    )
    assert listener.wait(timeout=40) == 0, listener.text()
    assert f"received 5 TrussState from nonce '{nonce}' (bad 0" in listener.text()
    talker.p.send_signal(signal.SIGINT)
    assert talker.wait(timeout=15) == 0, talker.text()
    assert "talker: clean shutdown" in talker.text()


def test_plan_step_service_across_processes(ros_env, spawn) -> None:
    nonce = "n" + uuid.uuid4().hex[:8]  # a letter first: ROS reads "12e45678" as a float
    server = spawn("server", [sys.executable, str(NODES / "plan_step_server.py"), nonce], ros_env)
    client = spawn("client", [sys.executable, str(NODES / "plan_step_client.py"), nonce], ros_env)
    assert client.wait(timeout=40) == 0, client.text() + "\n--- server ---\n" + server.text()
    assert "plan with 5 phases for 0.2 m" in client.text()
    server.p.send_signal(signal.SIGINT)
    assert server.wait(timeout=15) == 0, server.text()


def test_node_rejects_wrong_parameter_type(ros_env, spawn) -> None:
    """A node using params.Schema.declare refuses a value of the wrong type with a clear message
    (here given with -p, as `ros2 run ... -p` would)."""
    talker = spawn(
        "talker",
        [sys.executable, str(NODES / "truss_talker.py"), "--ros-args", "-p", "rate_hz:=fast"],
        ros_env,
    )
    assert talker.wait(timeout=30) == 2, talker.text()
    out = talker.text()
    assert "rate_hz" in out and "float" in out and "[1.0, 200.0]" in out, out


def test_readme_commands_exist() -> None:
    for script in ("scripts/setup.sh", "scripts/test.sh", "scripts/run_demo.sh", ".ci/run"):
        assert (REPO / script).stat().st_mode & 0o111, f"{script} is not executable"
