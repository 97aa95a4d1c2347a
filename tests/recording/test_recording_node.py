"""The recorder node in a real graph: throughput, SIGINT / SIGTERM / SIGKILL, readers, replay.

Every test runs its processes on its own ROS domain, localhost-only (conftest ``ros_env``).
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from recording_support import HERE, requires_msgs

from geotruss_recording.mcap_reader import read_recording

pytestmark = requires_msgs

PY = sys.executable
STREAMS = ("/truss_state", "/actuator_command", "/controller_status")


def _recorder(env: dict[str, str], output: Path, *params: str) -> subprocess.Popen[str]:
    args = [
        PY,
        "-m",
        "geotruss_recording.recorder_node",
        "--ros-args",
        "-p",
        f"output:={output}",
        "-p",
        "log_period_s:=5.0",
    ]
    for p in params:
        args += ["-p", p]
    return subprocess.Popen(
        args, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )


def _publish(
    env: dict[str, str], duration: float, rate: float = 50.0, depth: int = 1000
) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [
            PY,
            str(HERE / "recording_publisher.py"),
            "--rate",
            str(rate),
            "--duration",
            str(duration),
            "--depth",
            str(depth),
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _stop(proc: subprocess.Popen[str], sig: int = signal.SIGINT, timeout: float = 15.0) -> str:
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
        pytest.fail(f"process did not stop on signal {sig}: {out}")
    return out or ""


def _published_counts(pub: subprocess.Popen[str], timeout: float) -> dict[str, int]:
    out, err = pub.communicate(timeout=timeout)
    assert pub.returncode == 0, f"publisher failed ({pub.returncode}): {err}"
    return json.loads(out.strip().splitlines()[-1])  # type: ignore[no-any-return]


def test_no_message_lost_at_50hz_and_independent_readers(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    out = tmp_path / "run.mcap"
    rec = _recorder(ros_env, out)
    try:
        t0 = time.monotonic()
        published = _published_counts(_publish(ros_env, duration=20.0), timeout=60.0)
        burst = time.monotonic() - t0
    finally:
        log = _stop(rec)
    assert rec.returncode == 0, log
    assert published["/truss_state"] == 1000
    recording = read_recording(out)
    assert recording.report.complete, recording.report.warning()
    for topic in (*STREAMS, "/step_plan"):
        assert recording.count(topic) == published[topic], (topic, log)
    n_markers = recording.count("/truss_markers")
    assert 150 <= n_markers <= 215, n_markers  # 10 Hz over the 20 s burst
    counts_md = json.loads(recording.last_metadata("geotruss.counts")["message_counts"])  # type: ignore[index]
    assert counts_md == dict(recording.counts)
    run_md = recording.last_metadata("geotruss.run")
    assert run_md is not None and run_md["git_revision"] != ""
    plan_md = recording.last_metadata("geotruss.plan")
    assert plan_md is not None and plan_md["target_height"] == "0.1"
    assert recording.last_metadata("geotruss.parameters")["compression"] == "zstd"  # type: ignore[index]
    assert f"closed {out}" in log and "/truss_state=1000" in log
    print(
        f"\nrecorder: {recording.report.messages_read} messages in {burst:.1f} s, "
        f"{out.stat().st_size} bytes"
    )

    # independent readers, without our message package
    proc = subprocess.run(
        [PY, str(HERE / "recording_independent_read.py"), str(out)],
        env={"PATH": "/usr/bin:/bin", "HOME": str(tmp_path)},
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    assert res["refused_imports"] == [] and res["loaded"] == []
    expected_types = {
        "/truss_state": "geotruss_msgs/msg/TrussState",
        "/actuator_command": "geotruss_msgs/msg/ActuatorCommand",
        "/controller_status": "geotruss_msgs/msg/ControllerStatus",
        "/step_plan": "geotruss_msgs/msg/StepPlan",
        "/clock": "rosgraph_msgs/msg/Clock",
        "/truss_markers": "visualization_msgs/msg/MarkerArray",
        "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
        "/rosout": "rcl_interfaces/msg/Log",
        "/joint_states": "sensor_msgs/msg/JointState",
        "/tf": "tf2_msgs/msg/TFMessage",
        "/tf_static": "tf2_msgs/msg/TFMessage",
    }
    for reader in ("rosbags", "mcap_ros2"):
        assert res[reader]["types"] == expected_types, reader
        nonzero = {t: n for t, n in recording.counts.items() if n}
        assert res[reader]["counts"] == nonzero, reader
        x, n_lengths, sec = res[reader]["samples"]["/truss_state"]
        assert n_lengths == 21 and sec == 1000 and x == pytest.approx(0.4)


def test_sigkill_mid_run_leaves_a_file_the_analyzer_reads(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    out = tmp_path / "killed.mcap"
    rec = _recorder(ros_env, out, "flush_period_s:=0.5")
    pub = _publish(ros_env, duration=8.0)
    try:
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline:  # wait until data is flowing into the file
            if out.exists() and out.stat().st_size > 40_000:
                break
            time.sleep(0.1)
        time.sleep(1.0)
        rec.send_signal(signal.SIGKILL)
        rec.wait(10)
    finally:
        _stop(rec)
        _stop(pub)
    proc = subprocess.run(
        [PY, "-m", "geotruss_recording.analyze", str(out), "--out", str(tmp_path / "an")],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    assert "WARNING" in proc.stderr and "truncated or was not closed" in proc.stderr
    summary = json.loads((tmp_path / "an" / "summary.json").read_text())
    read = summary["read"]
    assert read["complete"] is False
    assert read["messages_read"] > 150
    assert f"read {read['messages_read']} messages from {read['bytes_read']}" in proc.stderr
    assert summary["topics"]["/truss_state"]["count"] > 50
    print(
        f"\nafter SIGKILL: {read['messages_read']} messages, {read['bytes_read']} of "
        f"{read['file_bytes']} bytes ({read['percent_read']}%)"
    )


def test_sigterm_closes_cleanly_and_replay_reproduces_commands(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    out = tmp_path / "run.mcap"
    rec = _recorder(ros_env, out, "publish_markers:=false")
    try:
        published = _published_counts(_publish(ros_env, duration=3.0), timeout=40.0)
    finally:
        log = _stop(rec, signal.SIGTERM)
    assert rec.returncode == 0, log
    recording = read_recording(out)
    assert recording.report.complete
    assert recording.count("/truss_state") == published["/truss_state"] == 150
    assert recording.count("/truss_markers") == 0

    ctrl = subprocess.Popen(
        [PY, str(HERE / "recording_fake_controller.py")],
        env=ros_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        assert ctrl.stdout is not None and ctrl.stdout.readline().strip() == "ready"
        cmp_json = tmp_path / "cmp.json"
        replay = subprocess.run(
            [
                PY,
                "-m",
                "geotruss_recording.replay",
                str(out),
                "--rate",
                "2",
                "--compare",
                "--compare-json",
                str(cmp_json),
                "--wait-subscribers",
                "10",
            ],
            env=ros_env,
            capture_output=True,
            text=True,
            timeout=60,
        )
    finally:
        ctrl_out = _stop(ctrl)
    assert replay.returncode == 0, replay.stderr + replay.stdout
    assert "received 150" in ctrl_out
    cmp = json.loads(cmp_json.read_text())
    assert cmp["recorded"] == 150 and cmp["fresh"] == 150 and cmp["matched"] == 150
    assert cmp["member_rate_rms"] < 1e-12 and cmp["wheel_speed_rms"] < 1e-12
    line = next(x for x in replay.stdout.splitlines() if "published" in x)
    elapsed = float(line.rsplit(" in ", 1)[1].split()[0])
    assert "published 151 of 151" in line  # 150 states + the latched plan
    assert 1.2 < elapsed < 3.0, line  # 3 s recorded, replayed at twice the speed


@pytest.mark.parametrize(
    ("param", "message"),
    [
        ("qos_depth:=0", "qos_depth: 0 is outside the valid range"),
        ("topics:=['/a:nopkg/msg/X']", "nopkg/msg/X is not importable"),
        ("compression:=gzip", "compression"),
    ],
)
def test_bad_parameters_exit_2_naming_the_problem(
    ros_env: dict[str, str], tmp_path: Path, param: str, message: str
) -> None:
    rec = _recorder(ros_env, tmp_path / "x.mcap", param)
    out = rec.communicate(timeout=30)[0]
    assert rec.returncode == 2, out
    assert message in out
    assert not (tmp_path / "x.mcap").exists()


def test_a_namespaced_recorder_records_the_resolved_names(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    """Under -r __ns:=/robot_r the relative topics resolve in /robot_r and the bag holds those
    names; /clock and /rosout stay global."""
    out = tmp_path / "ns.mcap"
    ns = ["--ros-args", "-r", "__ns:=/robot_r"]
    rec = subprocess.Popen(
        [PY, "-m", "geotruss_recording.recorder_node", *ns, "-p", f"output:={out}"],
        env=ros_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    stub = subprocess.Popen(
        [PY, str(HERE / "recording_live_stub.py"), *ns],
        env=ros_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        end = time.monotonic() + 60.0  # the recorder opens its file once it is up
        while time.monotonic() < end and not out.exists() and rec.poll() is None:
            time.sleep(0.1)
        time.sleep(5.0)
    finally:
        _stop(stub)
        log = _stop(rec)
    assert rec.returncode == 0, log
    recording = read_recording(out)
    names = set(recording.channels)
    for topic in ("truss_state", "actuator_command", "controller_status", "step_plan"):
        assert f"/robot_r/{topic}" in names and f"/{topic}" not in names, (topic, names)
    assert {"/clock", "/rosout", "/robot_r/truss_markers", "/robot_r/diagnostics"} <= names
    assert recording.count("/robot_r/truss_state") > 50, log
    assert recording.count("/robot_r/step_plan") == 1
    assert recording.count("/robot_r/truss_markers") > 5


def test_a_starved_recorder_loses_nothing_of_the_node_streams(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    """The recorder stopped (SIGSTOP) for 4 s mid-run, as a starved process is: with the nodes'
    publisher depth (geotruss_rclpy.stream_qos) every state, command and status still arrives."""
    from geotruss_rclpy.stream_qos import RECORDED_STREAM_DEPTH

    out = tmp_path / "run.mcap"
    rec = _recorder(ros_env, out)
    try:
        pub = _publish(ros_env, duration=12.0, depth=RECORDED_STREAM_DEPTH)
        time.sleep(5.0)  # discovery, then some of the stream
        rec.send_signal(signal.SIGSTOP)
        time.sleep(4.0)  # 200 cycles at 50 Hz with no reader
        rec.send_signal(signal.SIGCONT)
        published = _published_counts(pub, timeout=60.0)
    finally:
        rec.send_signal(signal.SIGCONT)
        log = _stop(rec)
    assert rec.returncode == 0, log
    recording = read_recording(out)
    for topic in STREAMS:
        assert published[topic] == 600
        assert recording.count(topic) == published[topic], (topic, log)
