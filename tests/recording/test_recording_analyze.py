"""geotruss-analyze on synthetic runs: outputs, truncation, missing topics, bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from recording_synth import write_synthetic_run

from geotruss_recording.analyze import analyze_file, main
from geotruss_recording.mcap_writer import WriterOptions

PLOTS = (
    "member_lengths",
    "member_forces",
    "axle_loads",
    "contact_timeline",
    "attitude",
    "tracking_error",
    "qp_solve_time",
    "e_perp",
    "commands",
)


@pytest.fixture(scope="module")
def full_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("runs") / "run.mcap"
    write_synthetic_run(path, duration_s=16.0, options=WriterOptions(chunk_size=64 * 1024))
    return path


def test_full_run_summary_and_plots(full_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert main([str(full_run), "--out", str(out), "--json", str(tmp_path / "s.json")]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s == json.loads((tmp_path / "s.json").read_text())
    assert s["passed"] is True and s["read"]["complete"] is True
    assert s["time_to_traverse_s"] == pytest.approx(11.5)
    assert s["peak_member_force_N"] == pytest.approx(30.0, abs=0.05)
    assert s["force_limit_N"] == 54.0 and s["force_limit_source"] == "StepPlan.member_force_limit"
    assert s["qp_solve_ms"]["median"] == pytest.approx(0.05, abs=0.01)
    assert 0.0 < s["E_perp_over_E"] < 0.05
    assert s["E_perp"]["energy_weighted"] is not None and s["E_perp"]["simple_mean"] is not None
    assert s["tracking_error_m"]["max"] == pytest.approx(0.0015, abs=1e-4)
    assert [p["name"] for p in s["contact_phases"]] == [
        "GROUND",
        "FRONT_WALL",
        "FRONT_TOP",
        "REAR_WALL",
        "TOP",
    ]
    assert s["axle_loads_N"]["front_peak"] == pytest.approx(65.0, abs=0.1)
    assert s["topics"]["/truss_state"] == {"type": "geotruss_msgs/msg/TrussState", "count": 801}
    for name in PLOTS:
        assert s["plots"][name] == f"{name}.png"
        assert (out / f"{name}.png").stat().st_size > 5000
    text = (out / "summary.txt").read_text()
    assert "verdict: PASS" in text and "QP solve: median" in text


def test_force_limit_and_failing_run(tmp_path: Path) -> None:
    path = tmp_path / "strong.mcap"
    write_synthetic_run(path, duration_s=16.0, peak_force=70.0)
    s = analyze_file(path, tmp_path / "a", plots=False)
    assert s["passed"] is False and "exceeds the 54.0 N limit" in s["reason"]
    s = analyze_file(path, tmp_path / "b", plots=False, force_limit=250.0)
    assert s["passed"] is True
    assert main([str(path), "--out", str(tmp_path / "c"), "--no-plots", "--strict"]) == 1


def test_truncated_run_warns_how_much_was_read(full_run: Path, tmp_path: Path) -> None:
    data = full_run.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "geotruss_recording.analyze",
            str(cut),
            "--out",
            str(tmp_path / "o"),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    assert "WARNING" in proc.stderr and "messages from" in proc.stderr and "%" in proc.stderr
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["read"]["complete"] is False
    assert 0 < s["read"]["messages_read"] < 2404 // 2 + 100
    # of the bytes present, all but the cut chunk were read (64 KiB chunks)
    assert 80 < s["read"]["percent_read"] < 100
    assert s["passed"] is False  # the climb was cut off before the wheels reached the top


def test_missing_topics_skip_plots(tmp_path: Path) -> None:
    path = tmp_path / "state_only.mcap"
    write_synthetic_run(path, duration_s=16.0, topics=("/truss_state",))
    s = analyze_file(path, tmp_path / "o")
    assert s["passed"] is True  # verdict needs the state only
    assert s["force_limit_source"] == "default (no plan recorded)"
    assert s["qp_solve_ms"] is None and s["E_perp_over_E"] is None
    for name in ("tracking_error", "qp_solve_time", "e_perp"):
        assert s["plots"][name] == "skipped: no /controller_status recorded"
    assert s["plots"]["commands"] == "skipped: no /actuator_command recorded"
    assert any("no /controller_status" in n for n in s["notes"])
    path = tmp_path / "status_only.mcap"
    write_synthetic_run(path, duration_s=2.0, topics=("/controller_status",))
    s = analyze_file(path, tmp_path / "p")
    assert s["passed"] is False and s["reason"] == "no /truss_state recorded"
    assert s["plots"]["member_forces"] == "skipped: no /truss_state recorded"
    assert s["E_perp"]["method"].startswith("simple mean")


def test_bad_input_exit_code_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([str(tmp_path / "missing.mcap"), "--out", str(tmp_path / "o")]) == 2
    assert "does not exist" in capsys.readouterr().err
    bad = tmp_path / "x.mcap"
    bad.write_bytes(b"PK\x03\x04 definitely a zip")
    assert main([str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "not an MCAP file" in capsys.readouterr().err
