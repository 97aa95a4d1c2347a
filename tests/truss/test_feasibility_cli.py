"""geotruss-feasibility: one quick height end to end, the JSON document, bad input, bisection."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from geotruss_planner import feasibility as fz
from geotruss_planner.planning.core import PlannerOptions
from geotruss_planner.truss.contact import GEOMETRIC_HEIGHT_LIMIT
from geotruss_planner.truss.geometry import MEMBERS, WHEEL_RADIUS
from geotruss_planner.truss.kinematics import member_lengths

VENV_BIN = Path(sys.executable).parent
EXE = VENV_BIN / "geotruss-feasibility"
RANGE = f"(0, {GEOMETRIC_HEIGHT_LIMIT:.3f}]"
PHASES = ("GROUND", "FRONT_WALL", "FRONT_TOP", "REAR_WALL", "TOP")
CONFIG_FIELDS = ("height", "phase", "alpha", "beta", "stroke_reserve", "rank",
                 "closure_residual", "nodes", "lengths", "in_morphology_set")  # fmt: skip


def _cmd() -> list[str]:
    """The installed console script when present, else the module."""
    if EXE.exists():
        return [str(EXE)]
    return [sys.executable, "-m", "geotruss_planner.feasibility"]


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env.update(OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", PYTHONUNBUFFERED="1")
    return env


@pytest.fixture(scope="module")
def one_height(tmp_path_factory: pytest.TempPathFactory) -> tuple[subprocess.CompletedProcess[str],
                                                                  dict[str, Any]]:  # fmt: skip
    out = tmp_path_factory.mktemp("feas") / "sub" / "f.json"
    proc = subprocess.run([*_cmd(), "--heights", "0.10", "--no-bisect", "--json", str(out)],
                          capture_output=True, text=True, env=_env(), timeout=240)  # fmt: skip
    assert proc.returncode in (0, 1), proc.stderr
    return proc, json.loads(out.read_text())


def test_console_script_is_installed() -> None:
    assert EXE.exists(), f"{EXE} missing: pip install -e geotruss_planner"


def test_json_document(one_height: tuple[subprocess.CompletedProcess[str], dict[str, Any]]) -> None:
    _, doc = one_height
    assert doc["members"] == MEMBERS.tolist() and len(doc["members"]) == 21
    assert doc["wheel_radius"] == pytest.approx(WHEEL_RADIUS)
    assert "max_feasible_height" in doc and doc["max_feasible_height"] is None  # --no-bisect
    assert set(doc["table"]) == set(PHASES)
    for row in doc["table"].values():
        assert set(row["ours"]) == set(row["paper"]) == {"wheel", "shape", "augmented"}
    assert doc["table"]["FRONT_WALL"]["paper"] == {"wheel": 0.53, "shape": 0.049,
                                                   "augmented": 0.82}  # fmt: skip
    confs = doc["configurations"]
    assert [c["phase"] for c in confs] == list(PHASES)
    for c in confs:
        for k in CONFIG_FIELDS:
            assert k in c, k
        assert c["height"] == pytest.approx(0.10)
        assert np.asarray(c["nodes"]).shape == (9, 3)
        assert np.asarray(c["lengths"]).shape == (21,)
        assert set(c["alpha"]) == {"wheel", "shape", "augmented"}
        assert isinstance(c["in_morphology_set"], bool)
        assert isinstance(c["rank"], int)
        assert c["reached_by_feasible_plan"] in (True, False)
        if c["in_morphology_set"]:
            assert c["reason"] == ""
            assert c["rank"] == 21 and c["beta"] >= 1.0 and c["closure_residual"] < 1e-6
            assert all(0.0 <= v <= 1.0 for v in c["alpha"].values())
            np.testing.assert_allclose(member_lengths(np.asarray(c["nodes"])), c["lengths"],
                                       atol=1e-6)  # fmt: skip
        else:
            assert c["reason"], "a configuration outside M must say why"
    ground = confs[0]
    assert ground["in_morphology_set"] and ground["alpha"]["wheel"] == pytest.approx(1.0)
    (h,) = doc["heights"]
    assert h["height"] == pytest.approx(0.10) and isinstance(h["plan"]["feasible"], bool)
    if not h["plan"]["feasible"]:
        assert h["plan"]["failing_phase"] and h["plan"]["reason"]


def test_report_and_progress(one_height: tuple[subprocess.CompletedProcess[str],
                                               dict[str, Any]]) -> None:  # fmt: skip
    proc, doc = one_height
    assert "[feasibility] H=0.100 m" in proc.stderr  # progress per height on stderr
    for label in ("all wheels on ground", "front wheels on wall", "rear wheels on wall"):
        assert label in proc.stdout
    assert "0.82" in proc.stdout and "0.049" in proc.stdout  # the paper's values beside ours
    assert "min beta*" in proc.stdout and "(paper 1.72)" in proc.stdout
    all_ok = all(c["in_morphology_set"] for c in doc["configurations"])
    assert proc.returncode == (0 if all_ok and doc["heights"][0]["plan"]["feasible"] else 1)


@pytest.mark.parametrize("args", [["--heights", "0"], ["--heights", "-0.1"],
                                  ["--heights", "nan"], ["--heights", "0.71"],
                                  ["--bisect-range", "0.3", "0.2"], ["--friction", "0"],
                                  ["--force-limit", "-5"], ["--tol", "nan"],
                                  ["--heights", "abc"]])  # fmt: skip
def test_bad_input_exits_2_naming_the_range(
    args: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as ex:
        fz.main([*args, "--quiet"])
    assert ex.value.code == 2
    err = capsys.readouterr().err
    if args[0] in ("--heights", "--bisect-range"):
        assert RANGE in err, err
    else:
        assert "in (0, " in err, err


def _untimed(doc: Any) -> Any:
    """A JSON document without its wall-time fields (the only ones that may differ)."""
    if isinstance(doc, dict):
        return {k: _untimed(v) for k, v in doc.items() if "time" not in k}
    if isinstance(doc, list):
        return [_untimed(v) for v in doc]
    return doc


@pytest.mark.parametrize("value", ["0", "-1", "two"])
def test_bad_jobs_exits_2(value: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as ex:
        fz.main(["--heights", "0.10", "--jobs", value, "--quiet"])
    assert ex.value.code == 2
    assert ">= 1" in capsys.readouterr().err


def test_parallel_sweep_equals_the_sequential_one() -> None:
    """The heights of a sweep are independent: two worker processes give the very same plans,
    configurations and numbers as one process (IPOPT is deterministic), in the input order."""
    hs = (0.075, 0.05)
    seq = fz.run(hs, PlannerOptions(), bisect=False, jobs=1).to_json()
    par = fz.run(hs, PlannerOptions(), bisect=False, jobs=2).to_json()
    assert [h["height"] for h in par["heights"]] == list(hs)
    for key in ("table", "summary", "configurations"):
        assert _untimed(par[key]) == _untimed(seq[key]), key
    with pytest.raises(fz.TrussModelError, match=">= 1"):
        fz.run(hs, PlannerOptions(), bisect=False, jobs=0)


def test_bad_height_exits_nonzero_as_a_process() -> None:
    proc = subprocess.run([*_cmd(), "--heights", "0.10", "1.5"], capture_output=True, text=True,
                          env=_env(), timeout=120)  # fmt: skip
    assert proc.returncode == 2
    assert RANGE in proc.stderr and "1.5" in proc.stderr


def test_help() -> None:
    proc = subprocess.run([*_cmd(), "--help"], capture_output=True, text=True, env=_env(),
                          timeout=120)  # fmt: skip
    assert proc.returncode == 0
    for opt in (
        "--heights",
        "--force-limit",
        "--friction",
        "--json",
        "--bisect",
        "--no-bisect",
        "--bisect-range",
        "--tol",
        RANGE,
        "Exit codes",
    ):
        assert opt in proc.stdout, opt


def _fake_checks(feasible: Any, calls: list[float]) -> Any:
    def fake(height: float, options: Any, params: Any = None, plans: Any = None) -> fz.PlanCheck:
        calls.append(height)
        ok = bool(feasible(height))
        return fz.PlanCheck(height, ok, None if ok else "P4_rear_recovery", None if ok else 3,
                            None if ok else 0.42, "" if ok else "closure short by 0.01 m",
                            1.5, 0.002, 32, 0, 0.0)  # fmt: skip

    return fake


def test_bisection_brackets_the_transition(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[float] = []
    monkeypatch.setattr(fz, "plan_check_at", _fake_checks(lambda h: h <= 0.3141, calls))
    b = fz.bisect_max_height(0.10, 0.70, 0.002, PlannerOptions())
    lo, hi = b.bracket
    assert lo is not None and hi is not None
    assert lo <= 0.3141 < hi and hi - lo <= 0.002
    assert b.max_feasible_height == lo
    assert len(calls) == 2 + math.ceil(math.log2(0.6 / 0.002))
    assert "not guaranteed monotone" in b.note
    doc = b.to_json()
    assert doc["max_feasible_height_wheel_radii"] == pytest.approx(lo / WHEEL_RADIUS)


def test_bisection_end_cases(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[float] = []
    monkeypatch.setattr(fz, "plan_check_at", _fake_checks(lambda h: False, calls))
    b = fz.bisect_max_height(0.10, 0.70, 0.005, PlannerOptions())
    assert b.max_feasible_height is None and b.bracket == (None, 0.10) and calls == [0.10]
    calls.clear()
    monkeypatch.setattr(fz, "plan_check_at", _fake_checks(lambda h: True, calls))
    b = fz.bisect_max_height(0.10, 0.70, 0.005, PlannerOptions())
    assert b.max_feasible_height == 0.70 and b.bracket == (0.70, None)
    assert "lower bound" in b.note


def test_bisection_reports_one_transition_of_a_non_monotone_map(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Feasible on [0.10, 0.20] and again on [0.40, 0.70]: bisection finds some transition and
    says it is not a proof of monotonicity."""
    calls: list[float] = []
    monkeypatch.setattr(fz, "plan_check_at",
                        _fake_checks(lambda h: h <= 0.2 or h >= 0.4, calls))  # fmt: skip
    b = fz.bisect_max_height(0.10, 0.39, 0.005, PlannerOptions())
    lo, hi = b.bracket
    assert lo is not None and hi is not None and lo <= 0.2 < hi
    assert "not guaranteed monotone" in b.note


def test_bisection_rejects_bad_ranges() -> None:
    with pytest.raises(fz.TrussModelError, match=r"lo < hi"):
        fz.bisect_max_height(0.3, 0.2, 0.01, PlannerOptions())
    with pytest.raises(fz.TrussModelError, match=RANGE.replace("(", r"\(").replace("]", r"\]")):
        fz.bisect_max_height(0.1, 0.9, 0.01, PlannerOptions())
    with pytest.raises(fz.TrussModelError, match="tolerance"):
        fz.bisect_max_height(0.1, 0.2, 0.0, PlannerOptions())


def test_solver_errors_are_reported_not_raised(monkeypatch: pytest.MonkeyPatch) -> None:
    """A valid height whose plan_source raises (solver failure) is an infeasible height with the
    reason; the configurations that need no plan are still evaluated; the JSON stays valid."""

    def broken(*_: Any, **__: Any) -> Any:
        raise fz.TrussModelError("IPOPT failed to run: simulated")

    monkeypatch.setattr(fz, "plan_source", broken)
    monkeypatch.setattr(fz, "solve_wall_configuration", broken)
    rep = fz.run([0.12], PlannerOptions(), bisect=True, bisect_range=(0.10, 0.20), tol=0.05)
    (r,) = rep.results
    assert not r.plan.feasible and "simulated" in r.plan.reason
    assert [c.phase.name for c in r.configurations] == list(PHASES)
    ground, *rest = r.configurations
    assert ground.in_morphology_set
    assert all(not c.in_morphology_set and c.reason for c in rest)
    assert rep.bisection is not None and rep.bisection.max_feasible_height is None
    doc = json.loads(json.dumps(rep.to_json(), allow_nan=False))
    assert doc["configurations"][1]["nodes"][0] == [None, None, None]
    assert "plan fails" in fz.format_report(rep) or "INFEASIBLE" in fz.format_report(rep)
