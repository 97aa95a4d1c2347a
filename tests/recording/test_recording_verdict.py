"""The pass rule on plain arrays."""

from __future__ import annotations

import numpy as np
import pytest

from geotruss_core.truss.geometry import DEFAULT_PARAMS, nominal_nodes
from geotruss_recording.verdict import (
    VerdictInputError,
    VerdictLimits,
    body_roll_pitch,
    evaluate_run,
    true_runs,
)


def _run(n: int = 500, dt: float = 0.02, top_from: int = 200) -> dict[str, np.ndarray]:
    t = np.arange(n) * dt
    nodes = np.repeat(nominal_nodes()[None], n, axis=0)
    lengths = np.full((n, 21), 0.55)
    forces = np.full((n, 21), 10.0)
    surface = np.ones((n, 4), dtype=np.int64)
    surface[top_from:] = 3
    return {"t": t, "nodes": nodes, "lengths": lengths, "forces": forces, "wheel_surface": surface}


def test_true_runs() -> None:
    assert true_runs(np.array([0, 1, 1, 0, 1], bool)) == [(1, 2), (4, 4)]
    assert true_runs(np.array([], bool)) == []


def test_pass() -> None:
    v = evaluate_run(**_run())
    assert v.passed, v.reason
    assert v.time_to_traverse_s == pytest.approx(4.0)
    assert v.top_dwell_s == pytest.approx(5.98)
    assert v.peak_member_force_n == pytest.approx(10.0)
    lo, hi = DEFAULT_PARAMS.length_min, DEFAULT_PARAMS.length_max
    assert v.min_stroke_reserve_m == pytest.approx(min(0.55 - lo, hi - 0.55))
    assert v.max_abs_roll_deg < 1e-6 and v.max_abs_pitch_deg < 1e-6
    assert set(v.to_dict()) >= {"passed", "reason", "checks", "time_to_traverse_s"}


def test_dwell_too_short_and_interrupted() -> None:
    r = _run(top_from=400)  # 2 s on top
    v = evaluate_run(**r)
    assert not v.passed and not v.checks["top_dwell"]
    assert "at most 1.98 s" in v.reason
    r = _run()
    r["wheel_surface"][300, 2] = 2  # rear-left drops to the wall for one sample
    v = evaluate_run(**r)
    assert v.passed and v.time_to_traverse_s == pytest.approx(6.02)
    r["wheel_surface"][:] = 1
    assert "never" in evaluate_run(**r).reason


def test_stroke_and_force_violations_name_the_member() -> None:
    r = _run()
    r["lengths"][123, 7] = DEFAULT_PARAMS.length_max + 0.002
    v = evaluate_run(**r)
    assert not v.checks["stroke"] and "member 7 (RL-RT) above length_max at t=2.46 s" in v.reason
    r = _run()
    r["lengths"][10, 0] = DEFAULT_PARAMS.length_max + 0.0005  # inside the 1 mm tolerance
    assert evaluate_run(**r).checks["stroke"]
    assert not evaluate_run(**r, limits=VerdictLimits(stroke_tolerance_m=0.0)).checks["stroke"]
    r = _run()
    r["forces"][50, 3] = -60.0
    v = evaluate_run(**r)
    assert not v.checks["force"] and v.peak_force_member == 3 and "60.0 N" in v.reason
    assert evaluate_run(**r, limits=VerdictLimits.from_params(force_limit=250.0)).passed


def test_tip_over_and_sinking() -> None:
    r = _run()
    roll = np.radians(50.0)
    rot = np.array([[1, 0, 0], [0, np.cos(roll), -np.sin(roll)], [0, np.sin(roll), np.cos(roll)]])
    r["nodes"][300:] = (r["nodes"][300:] - 0.3) @ rot.T + 0.3
    v = evaluate_run(**r)
    assert not v.checks["upright"] and "tip-over at t=6.00 s" in v.reason
    assert v.max_abs_roll_deg == pytest.approx(50.0, abs=0.5)
    r = _run()
    r["nodes"][100, 5, 2] = -0.05
    assert "node below ground" in evaluate_run(**r).reason


def test_roll_pitch_signs() -> None:
    p = nominal_nodes()[None].copy()
    pitch_up = p.copy()
    pitch_up[0, :, 2] += 0.5 * pitch_up[0, :, 0]  # front higher
    roll, pitch = body_roll_pitch(pitch_up)
    assert pitch[0] > 0.3 and abs(roll[0]) < 1e-9
    left_up = p.copy()
    left_up[0, :, 2] += 0.5 * left_up[0, :, 1]
    roll, pitch = body_roll_pitch(left_up)
    assert roll[0] > 0.3 and abs(pitch[0]) < 1e-9


def test_bad_input() -> None:
    v = evaluate_run([], [], [], [], [])
    assert not v.passed and v.reason == "no truss state samples"
    r = _run()
    r["forces"] = r["forces"][:, :20]
    with pytest.raises(VerdictInputError, match="forces"):
        evaluate_run(**r)
    r = _run()
    r["lengths"][5, 5] = np.nan
    v = evaluate_run(**r)
    assert not v.passed and "non-finite state at t=0.10 s" in v.reason
    with pytest.raises(VerdictInputError):
        VerdictLimits(length_min=0.6, length_max=0.5)
