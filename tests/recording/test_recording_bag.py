"""A run is a rosbag2 bag directory (metadata.yaml + .mcap, type hashes) that rosbags opens; a
recording cut short by SIGKILL becomes one with `geotruss-bag-recover`, keeping every message up
to the last complete chunk."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from recording_support import HERE, requires_msgs

from geotruss_recording.bag import METADATA_FILE, TopicRecord, bag_paths, mcap_of, write_metadata
from geotruss_recording.bag_recover import INCOMPLETE_SUFFIX, recover
from geotruss_recording.errors import McapFileError
from geotruss_recording.mcap_reader import read_recording
from geotruss_recording.schema import MessageDefinitions

PY = sys.executable
RATE_HZ = 50.0
STATE = "/truss_state"


def _recorder(env: dict[str, str], output: Path, *params: str) -> subprocess.Popen[str]:
    args = [PY, "-m", "geotruss_recording.recorder_node", "--ros-args", "-p", f"output:={output}"]
    for p in params:
        args += ["-p", p]
    return subprocess.Popen(
        args, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )


def _publisher(env: dict[str, str], duration: float) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [
            PY,
            str(HERE / "recording_publisher.py"),
            "--rate",
            str(RATE_HZ),
            "--duration",
            str(duration),
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _finish(proc: subprocess.Popen[str], sig: int = signal.SIGINT) -> str:
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        out, _ = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return out or ""


def _rosbags_read(bag_dir: Path) -> tuple[dict[str, str], dict[str, str], dict[str, int], list]:
    """(types, type hashes, counts, /truss_state stamps [s]) read by rosbags' rosbag2 Reader."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    types: dict[str, str] = {}
    hashes: dict[str, str] = {}
    counts: dict[str, int] = {}
    stamps: list[float] = []
    store = get_typestore(Stores.EMPTY)
    with Reader(bag_dir) as reader:
        for conn in reader.connections:
            types[conn.topic] = conn.msgtype
            hashes[conn.topic] = conn.digest
            store.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
        for conn, _, raw in reader.messages():
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == STATE:
                msg = store.deserialize_cdr(raw, conn.msgtype)
                stamps.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
    return types, hashes, counts, stamps


def _mcap_ros2_counts(mcap: Path) -> dict[str, int]:
    """Messages per topic through the mcap library's indexed reader and mcap_ros2's decoder."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    counts: dict[str, int] = {}
    with open(mcap, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_summary() is not None
        for _, channel, _, msg in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            assert msg is not None
    return counts


def test_bag_paths_and_mcap_of(tmp_path: Path) -> None:
    from datetime import UTC, datetime

    now = datetime(2026, 1, 2, 3, 4, 5, 6, tzinfo=UTC)
    bag, mcap = bag_paths(tmp_path / "runs", now)
    assert bag == tmp_path / "runs" / "run_20260102T030405_000006Z"
    assert mcap == bag / "run_20260102T030405_000006Z_0.mcap"
    assert bag_paths(tmp_path / "run.mcap", now) == (tmp_path, tmp_path / "run.mcap")
    with pytest.raises(McapFileError, match="not a bag directory"):
        mcap_of(tmp_path)
    (tmp_path / "a.mcap").write_bytes(b"")
    assert mcap_of(tmp_path) == tmp_path / "a.mcap"
    write_metadata(tmp_path, tmp_path / "b.mcap", [TopicRecord("/x", "a/msg/B", "", "", 0)], 0, 0)
    assert mcap_of(tmp_path) == tmp_path / "b.mcap"  # the file metadata.yaml lists


@requires_msgs
def test_a_run_is_a_bag_directory_rosbags_opens(ros_env: dict[str, str], tmp_path: Path) -> None:
    runs = tmp_path / "runs"
    rec = _recorder(ros_env, runs)
    try:
        out, err = _publisher(ros_env, duration=3.0).communicate(timeout=90)
        published = json.loads(out.strip().splitlines()[-1])
    finally:
        log = _finish(rec)
    assert rec.returncode == 0, log
    (bag_dir,) = [p for p in runs.iterdir() if p.is_dir()]
    meta = yaml.safe_load((bag_dir / METADATA_FILE).read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["relative_file_paths"] == [f"{bag_dir.name}_0.mcap"]

    types, hashes, counts, stamps = _rosbags_read(bag_dir)
    defs = MessageDefinitions()
    for topic in ("/truss_state", "/actuator_command", "/diagnostics", "/rosout"):
        assert hashes[topic] == defs.type_hash(types[topic]), topic
        assert hashes[topic].startswith("RIHS01_")
    assert types["/diagnostics"] == "diagnostic_msgs/msg/DiagnosticArray"
    assert types["/rosout"] == "rcl_interfaces/msg/Log"
    assert counts[STATE] == published[STATE] == len(stamps)
    assert counts.get("/rosout", 0) >= 1  # the recorder's own start-up line, at least
    by_topic = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert by_topic[STATE]["message_count"] == counts[STATE]
    assert by_topic["/step_plan"]["topic_metadata"]["offered_qos_profiles"][0]["durability"] == (
        "transient_local"
    )
    assert meta["message_count"] == sum(counts.values())
    # the readers of the run take the bag directory as well as the file
    assert read_recording(bag_dir).count(STATE) == counts[STATE]


@requires_msgs
def test_sigkill_then_recover_gives_a_bag_every_reader_opens(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    runs = tmp_path / "runs"
    rec = _recorder(ros_env, runs, "flush_period_s:=0.5", "chunk_size_kib:=16")
    pub = _publisher(ros_env, duration=10.0)
    try:
        deadline = time.monotonic() + 40.0
        mcaps: list[Path] = []
        while time.monotonic() < deadline:  # data flowing into the file, a few chunks written
            mcaps = list(runs.glob("*/*.mcap"))
            if mcaps and mcaps[0].stat().st_size > 60_000:
                break
            time.sleep(0.1)
        time.sleep(0.7)
        rec.send_signal(signal.SIGKILL)
        rec.wait(10)
    finally:
        _finish(rec)
        _finish(pub)
    (mcap,) = mcaps
    bag_dir = mcap.parent
    assert not (bag_dir / METADATA_FILE).exists()
    cut = read_recording(mcap)  # sequential, chunk CRCs checked: up to the last complete chunk
    assert not cut.report.complete
    with pytest.raises(Exception):  # noqa: B017 - the indexed reader's error types vary
        _mcap_ros2_counts(mcap)

    proc = subprocess.run(
        [PY, "-m", "geotruss_recording.bag_recover", str(bag_dir)],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "recovered" in proc.stdout
    assert (bag_dir / (mcap.name + INCOMPLETE_SUFFIX)).is_file()  # the original is kept

    expected = {t: n for t, n in cut.counts.items() if n}
    assert expected[STATE] > 50
    assert _mcap_ros2_counts(mcap) == expected
    types, hashes, counts, stamps = _rosbags_read(bag_dir)
    assert counts == expected
    assert types[STATE] == "geotruss_msgs/msg/TrussState" and hashes[STATE].startswith("RIHS01_")
    # no state message missing between the first and the last one kept: consecutive stamps
    steps = [b - a for a, b in zip(stamps, stamps[1:], strict=False)]
    assert steps and max(steps) == pytest.approx(1.0 / RATE_HZ, abs=1e-6)
    assert min(steps) == pytest.approx(1.0 / RATE_HZ, abs=1e-6)
    recovered = read_recording(bag_dir)
    assert recovered.report.complete
    assert recovered.last_metadata("geotruss.recovery")["messages"] == str(sum(expected.values()))  # type: ignore[index]
    assert recovered.last_metadata("geotruss.run") is not None  # metadata records kept
    # a second run finds a complete bag and changes nothing
    before = mcap.read_bytes()
    again = recover(bag_dir)
    assert again.original is None and mcap.read_bytes() == before
