"""ROS-free writer and crash-tolerant reader."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from recording_synth import TYPES, definitions, encoder, state_dict, write_synthetic_run

from geotruss_recording.errors import McapFileError, RecordingError
from geotruss_recording.mcap_reader import check_mcap_file, read_recording
from geotruss_recording.mcap_writer import McapRunWriter, WriterOptions, offered_qos_yaml


def test_round_trip_counts_schemas_metadata(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    _, counts = write_synthetic_run(path, duration_s=4.0)
    rec = read_recording(path)
    assert rec.report.complete and rec.report.stop_reason == ""
    assert rec.report.messages_read == sum(counts.values()) == rec.report.expected_messages
    assert rec.profile == "ros2"
    for topic, type_name in TYPES.items():
        info = rec.channels[topic]
        assert info.type_name == type_name
        assert info.message_encoding == "cdr" and info.schema_encoding == "ros2msg"
        assert rec.count(topic) == counts[topic]
    states = rec.decoded("/truss_state")
    assert states[10][1].header.stamp.nanosec == 200_000_000
    assert rec.decoded("/nothing") == []


def test_compression_options(tmp_path: Path) -> None:
    sizes = {}
    for comp in ("zstd", "lz4", "none"):
        path = tmp_path / f"{comp}.mcap"
        write_synthetic_run(path, duration_s=2.0, options=WriterOptions(compression=comp))
        assert read_recording(path).report.complete
        sizes[comp] = path.stat().st_size
    assert sizes["zstd"] < sizes["none"] and sizes["lz4"] < sizes["none"]
    with pytest.raises(McapFileError):
        WriterOptions(compression="gzip")


def test_metadata_and_qos_in_channel(tmp_path: Path) -> None:
    path = tmp_path / "m.mcap"
    with McapRunWriter(path, definitions=definitions()) as w:
        w.add_channel(
            "/step_plan",
            TYPES["/step_plan"],
            offered_qos_profiles=offered_qos_yaml(transient_local=True),
        )
        w.add_metadata("geotruss.run", {"git_revision": "abc", "n": 3})
    rec = read_recording(path)
    assert rec.last_metadata("geotruss.run") == {"git_revision": "abc", "n": "3"}
    assert (
        "durability: transient_local" in rec.channels["/step_plan"].metadata["offered_qos_profiles"]
    )


def test_writer_errors(tmp_path: Path) -> None:
    w = McapRunWriter(tmp_path / "e.mcap", definitions=definitions())
    with pytest.raises(McapFileError, match="not registered"):
        w.write("/truss_state", b"x", 0)
    w.add_channel("/truss_state", TYPES["/truss_state"])
    assert w.add_channel("/truss_state", "geotruss_msgs/TrussState") == 1  # idempotent
    with pytest.raises(McapFileError, match="already registered"):
        w.add_channel("/truss_state", TYPES["/actuator_command"])
    summary = w.close()
    assert summary.total_messages == 0
    assert w.close().total_messages == 0  # idempotent
    with pytest.raises(McapFileError, match="closed"):
        w.write("/truss_state", b"x", 0)
    with pytest.raises(RecordingError):
        McapRunWriter("/proc/forbidden/x.mcap")


def test_time_based_flush_makes_data_durable(tmp_path: Path) -> None:
    path = tmp_path / "f.mcap"
    w = McapRunWriter(path, options=WriterOptions(flush_period_s=0.05), definitions=definitions())
    w.add_channel("/truss_state", TYPES["/truss_state"])
    data = encoder(TYPES["/truss_state"])(state_dict(0.0))
    w.write("/truss_state", data, 1)
    time.sleep(0.06)
    w.write("/truss_state", data, 2)  # triggers the flush of the open chunk
    rec = read_recording(path)  # while the writer is still open
    assert not rec.report.complete and rec.count("/truss_state") == 2
    assert "WARNING" in rec.report.warning() and "2 messages" in rec.report.warning()
    w.close()
    assert read_recording(path).report.complete


@pytest.mark.parametrize("fraction", [0.999, 0.6, 0.3])
def test_truncated_file_is_read_up_to_last_complete_chunk(tmp_path: Path, fraction: float) -> None:
    full = tmp_path / "full.mcap"
    _, counts = write_synthetic_run(full, duration_s=12.0, options=WriterOptions(chunk_size=32768))
    data = full.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * fraction)])
    rec = read_recording(cut)
    rep = rec.report
    assert not rep.complete
    assert 0 < rep.messages_read <= sum(counts.values())
    assert rep.bytes_read <= rep.file_bytes
    assert f"read {rep.messages_read} messages" in rep.warning()
    assert f"of {rep.file_bytes} bytes" in rep.warning()
    # everything read decodes
    assert len(rec.decoded("/truss_state")) == rec.count("/truss_state")


def test_missing_and_non_mcap_files(tmp_path: Path) -> None:
    with pytest.raises(McapFileError, match="does not exist"):
        read_recording(tmp_path / "nope.mcap")
    bad = tmp_path / "bad.mcap"
    bad.write_text("hello, not an mcap")
    with pytest.raises(McapFileError, match="not an MCAP file"):
        check_mcap_file(bad)
    with pytest.raises(McapFileError, match="not an MCAP file"):
        read_recording(tmp_path)  # a bag directory: its only .mcap
    (tmp_path / "empty").mkdir()
    with pytest.raises(McapFileError, match="not a bag directory"):
        read_recording(tmp_path / "empty")


_WRITER_SCRIPT = r"""
import sys, time
sys.path.insert(0, sys.argv[2])
from recording_synth import TYPES, definitions, encoder, state_dict
from geotruss_recording.mcap_writer import McapRunWriter, WriterOptions
w = McapRunWriter(sys.argv[1], options=WriterOptions(flush_period_s=0.2), definitions=definitions())
w.add_channel("/truss_state", TYPES["/truss_state"])
enc = encoder(TYPES["/truss_state"])
k = 0
while True:
    w.write("/truss_state", enc(state_dict(k * 0.02)), time.time_ns())
    k += 1
    if k == 50:
        print("ready", flush=True)
    time.sleep(0.004)
"""


def test_sigkill_of_a_writing_process_leaves_a_readable_file(tmp_path: Path) -> None:
    path = tmp_path / "killed.mcap"
    proc = subprocess.Popen(
        [sys.executable, "-c", _WRITER_SCRIPT, str(path), str(Path(__file__).parent)],
        stdout=subprocess.PIPE,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == b"ready"
        time.sleep(1.0)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    rec = read_recording(path)
    assert not rec.report.complete
    assert rec.count("/truss_state") >= 50
    assert len(rec.decoded("/truss_state")) == rec.count("/truss_state")


def test_cdr_header_stamp_without_deserialising() -> None:
    pytest.importorskip("rclpy")
    from geotruss_recording.recorder_node import cdr_header_stamp

    data = encoder(TYPES["/truss_state"])(state_dict(12.34))
    assert cdr_header_stamp(data) == pytest.approx(12.34, abs=1e-9)
    assert cdr_header_stamp(b"\x00\x01") is None
