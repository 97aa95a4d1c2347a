"""Replay planning and the command comparison (no ROS graph needed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from recording_synth import write_synthetic_run

from geotruss_recording.errors import ConfigError
from geotruss_recording.mcap_reader import read_recording
from geotruss_recording.replay import Commands, compare_commands, main, plan_replay


def _cmds(stamps: np.ndarray, offset: float = 0.0) -> Commands:
    n = stamps.size
    rates = np.outer(np.sin(stamps), np.ones(21)) * 1e-3 + offset
    return Commands(stamps, rates, np.full((n, 4), 2.0 + offset))


def test_compare_by_stamp_and_order() -> None:
    t = np.arange(100) * 0.02
    rec = _cmds(t)
    same = compare_commands(rec, _cmds(t[::-1].copy()))
    assert same.matched == 100 and same.member_rate_rms == pytest.approx(0.0, abs=1e-15)
    off = compare_commands(rec, _cmds(t[10:50], offset=1e-3))
    assert off.matched == 40 and off.member_rate_rms == pytest.approx(1e-3)
    assert off.wheel_speed_max == pytest.approx(1e-3)
    shifted = compare_commands(rec, _cmds(t + 0.5))  # stamps beyond the recording do not match
    assert shifted.matched == 75
    none = compare_commands(rec, _cmds(t + 100.0))
    assert none.matched == 0 and none.member_rate_rms is None and "no fresh" in none.text()
    by_order = compare_commands(rec, _cmds(t + 100.0), match="order")
    assert by_order.matched == 100 and "mm/s" in by_order.text()
    with pytest.raises(ConfigError):
        compare_commands(rec, rec, match="nearest")


def test_plan_replay_topics_and_timing(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    write_synthetic_run(path, duration_s=2.0)
    rec = read_recording(path)
    plan = plan_replay(rec, None)
    assert plan.topics == ("/truss_state", "/step_plan")  # /clock not recorded here
    assert "/step_plan" in plan.transient_local
    assert len(plan.messages) == 101 + 1
    assert plan.offsets_s[0] == 0.0 and plan.offsets_s[-1] == pytest.approx(2.0)
    assert list(plan.offsets_s) == sorted(plan.offsets_s)
    with pytest.raises(ConfigError, match="not in"):
        plan_replay(rec, ["/nope"])


def test_cli_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([str(tmp_path / "none.mcap")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main([str(tmp_path / "none.mcap"), "--rate", "-1"]) == 2
    path = tmp_path / "run.mcap"
    write_synthetic_run(path, duration_s=1.0, topics=("/controller_status",))
    assert main([str(path)]) == 2
    assert "nothing to replay" in capsys.readouterr().err
