"""geotruss-feasibility: one quick height end to end, the JSON document, bad input, bisection."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from geotruss_core.truss.contact import GEOMETRIC_HEIGHT_LIMIT, ContactPhase
from geotruss_core.truss.geometry import MEMBERS, WHEEL_RADIUS, TrussModelError
from geotruss_core.truss.kinematics import member_lengths
from geotruss_planner import feasibility as fz
from geotruss_planner.feasibility import bisection, configurations, plan_check, sweep
from geotruss_planner.paper_reference import load_feasibility_reference
from geotruss_planner.planning.core import PlannerOptions

VENV_BIN = Path(sys.executable).parent
PAPER_FILE = Path(__file__).resolve().parents[3] / "docs" / "paper" / "paper_results.json"
EXE = VENV_BIN / "geotruss-feasibility"
RANGE = f"(0, {GEOMETRIC_HEIGHT_LIMIT:.3f}]"
PHASES = ("GROUND", "FRONT_WALL", "FRONT_TOP", "REAR_WALL", "TOP")
CONFIG_FIELDS = (
    "height",
    "phase",
    "alpha",
    "beta",
    "stroke_reserve",
    "rank",
    "closure_residual",
    "nodes",
    "lengths",
    "in_morphology_set",
)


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
def one_height(
    tmp_path_factory: pytest.TempPathFactory,
) -> tuple[subprocess.CompletedProcess[str], dict[str, Any]]:
    out = tmp_path_factory.mktemp("feas") / "sub" / "f.json"
    args = ["--heights", "0.10", "--no-bisect", "--json", str(out), "--paper", str(PAPER_FILE)]
    proc = subprocess.run([*_cmd(), *args], capture_output=True, text=True, env=_env(), timeout=240)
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
    paper = load_feasibility_reference(PAPER_FILE)
    for phase, row in doc["table"].items():  # the paper's columns are read from the data file
        assert row["paper"] == paper.task_achievement[phase]
    assert doc["summary"]["paper"]["min_beta"] == paper.min_beta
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
            np.testing.assert_allclose(
                member_lengths(np.asarray(c["nodes"])), c["lengths"], atol=1e-6
            )
        else:
            assert c["reason"], "a configuration outside M must say why"
    ground = confs[0]
    assert ground["in_morphology_set"] and ground["alpha"]["wheel"] == pytest.approx(1.0)
    (h,) = doc["heights"]
    assert h["height"] == pytest.approx(0.10) and isinstance(h["plan"]["feasible"], bool)
    if not h["plan"]["feasible"]:
        assert h["plan"]["failing_phase"] and h["plan"]["reason"]


def test_report_and_progress(
    one_height: tuple[subprocess.CompletedProcess[str], dict[str, Any]],
) -> None:
    proc, doc = one_height
    assert "[feasibility] H=0.100 m" in proc.stderr  # progress per height on stderr
    for label in ("all wheels on ground", "front wheels on wall", "rear wheels on wall"):
        assert label in proc.stdout
    paper = load_feasibility_reference(PAPER_FILE)
    front_wall = paper.task_achievement[ContactPhase.FRONT_WALL.name]
    for v in front_wall.values():  # the paper's values from the data file, beside ours
        assert f"{v:6.3g}" in proc.stdout
    assert "min beta*" in proc.stdout and f"(paper {paper.min_beta})" in proc.stdout
    all_ok = all(c["in_morphology_set"] for c in doc["configurations"])
    assert proc.returncode == (0 if all_ok and doc["heights"][0]["plan"]["feasible"] else 1)


@pytest.mark.parametrize(
    "args",
    [
        ["--heights", "0"],
        ["--heights", "-0.1"],
        ["--heights", "nan"],
        ["--heights", "0.71"],
        ["--bisect-range", "0.3", "0.2"],
        ["--friction", "0"],
        ["--force-limit", "-5"],
        ["--tol", "nan"],
        ["--heights", "abc"],
    ],
)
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
    with pytest.raises(TrussModelError, match=">= 1"):
        fz.run(hs, PlannerOptions(), bisect=False, jobs=0)


def test_bad_height_exits_nonzero_as_a_process() -> None:
    proc = subprocess.run(
        [*_cmd(), "--heights", "0.10", "1.5"],
        capture_output=True,
        text=True,
        env=_env(),
        timeout=120,
    )
    assert proc.returncode == 2
    assert RANGE in proc.stderr and "1.5" in proc.stderr


def test_help() -> None:
    proc = subprocess.run(
        [*_cmd(), "--help"], capture_output=True, text=True, env=_env(), timeout=120
    )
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
        return fz.PlanCheck(
            height,
            ok,
            None if ok else "P4_rear_recovery",
            None if ok else 3,
            None if ok else 0.42,
            "" if ok else "closure short by 0.01 m",
            1.5,
            0.002,
            32,
            0,
            0.0,
        )

    return fake


def test_bisection_brackets_the_transition(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[float] = []
    monkeypatch.setattr(bisection, "plan_check_at", _fake_checks(lambda h: h <= 0.3141, calls))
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
    monkeypatch.setattr(bisection, "plan_check_at", _fake_checks(lambda h: False, calls))
    b = fz.bisect_max_height(0.10, 0.70, 0.005, PlannerOptions())
    assert b.max_feasible_height is None and b.bracket == (None, 0.10) and calls == [0.10]
    calls.clear()
    monkeypatch.setattr(bisection, "plan_check_at", _fake_checks(lambda h: True, calls))
    b = fz.bisect_max_height(0.10, 0.70, 0.005, PlannerOptions())
    assert b.max_feasible_height == 0.70 and b.bracket == (0.70, None)
    assert "lower bound" in b.note


def test_bisection_reports_one_transition_of_a_non_monotone_map(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Feasible on [0.10, 0.20] and again on [0.40, 0.70]: bisection finds some transition and
    says it is not a proof of monotonicity."""
    calls: list[float] = []
    monkeypatch.setattr(
        bisection, "plan_check_at", _fake_checks(lambda h: h <= 0.2 or h >= 0.4, calls)
    )
    b = fz.bisect_max_height(0.10, 0.39, 0.005, PlannerOptions())
    lo, hi = b.bracket
    assert lo is not None and hi is not None and lo <= 0.2 < hi
    assert "not guaranteed monotone" in b.note


def test_bisection_rejects_bad_ranges() -> None:
    with pytest.raises(TrussModelError, match=r"lo < hi"):
        fz.bisect_max_height(0.3, 0.2, 0.01, PlannerOptions())
    with pytest.raises(TrussModelError, match=RANGE.replace("(", r"\(").replace("]", r"\]")):
        fz.bisect_max_height(0.1, 0.9, 0.01, PlannerOptions())
    with pytest.raises(TrussModelError, match="tolerance"):
        fz.bisect_max_height(0.1, 0.2, 0.0, PlannerOptions())


def test_solver_errors_are_reported_not_raised(monkeypatch: pytest.MonkeyPatch) -> None:
    """A valid height whose plan_source raises (solver failure) is an infeasible height with the
    reason; the configurations that need no plan are still evaluated; the JSON stays valid."""

    def broken(*_: Any, **__: Any) -> Any:
        raise TrussModelError("IPOPT failed to run: simulated")

    monkeypatch.setattr(plan_check, "plan_source", broken)
    monkeypatch.setattr(configurations, "solve_wall_configuration", broken)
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


def _fake_results(feasible: Any, calls: list[float]) -> Any:
    """evaluate_height stand-in: five support configurations, REAR_WALL out of M where
    ``feasible(h)`` is false; the plan fails everywhere (the two criteria must not mix)."""

    def fake(height: float, options: Any, params: Any = None, progress: Any = None) -> Any:
        calls.append(height)
        ok = bool(feasible(height))
        confs = tuple(
            fz.failed_evaluation(ph, height, "rear wall: closure short by 0.01 m")
            if ph.name == "REAR_WALL" and not ok
            else replace(fz.failed_evaluation(ph, height, ""), in_morphology_set=True)
            for ph in fz.PHASE_ORDER
        )
        plan = fz.PlanCheck(
            height, False, "P4_rear_recovery", 3, 0.42, "closure short", 1.5, 0.002, 32, 1, 0.0
        )
        return fz.HeightResult(height, plan, confs, 0.0)

    return fake


def test_support_bisection_uses_the_support_criterion(monkeypatch: pytest.MonkeyPatch) -> None:
    """The paper's criterion (all five support configurations in M) is bisected on its own: a
    failing plan does not make a height infeasible for it, and every probe is cached for the
    plan bisection that follows."""
    calls: list[float] = []
    monkeypatch.setattr(bisection, "evaluate_height", _fake_results(lambda h: h <= 0.4718, calls))
    cache: dict[float, Any] = {}
    b = fz.bisect_max_support_height(0.10, 0.70, 0.002, PlannerOptions(), results=cache)
    lo, hi = b.bracket
    assert lo is not None and hi is not None and lo <= 0.4718 < hi and hi - lo <= 0.002
    assert b.criterion == "support" and b.max_feasible_height == lo
    assert set(cache) == {round(h, 9) for h in calls} and len(calls) == len(b.steps)
    failing = [s for s in b.steps if not s.feasible]
    assert failing and all(s.failing_phase == "REAR_WALL" for s in failing)
    doc = b.to_json()
    assert doc["criterion"] == "support" and "sampled configurations" in doc["criterion_meaning"]


def test_run_reports_both_heights(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[float] = []
    fake_results = _fake_results(lambda h: h <= 0.3, calls)
    monkeypatch.setattr(sweep, "evaluate_height", fake_results)
    monkeypatch.setattr(bisection, "evaluate_height", fake_results)
    monkeypatch.setattr(bisection, "plan_check_at", _fake_checks(lambda h: h <= 0.15, []))
    rep = fz.run([0.12], PlannerOptions(), bisect=True, bisect_range=(0.10, 0.40), tol=0.01, jobs=1)
    doc = rep.to_json()
    assert doc["max_feasible_height"] <= 0.3 < doc["bisection"]["bracket"][1]
    assert doc["max_plannable_height"] <= 0.15 < doc["plan_bisection"]["bracket"][1]
    assert doc["plan_bisection"]["criterion"] == "plan"
    text = fz.format_report(rep)
    assert "max feasible height, every support phase in M" in text
    assert "max plannable height, every plan knot in M" in text


def test_rear_wall_support_exists_at_the_default_friction(plan010: Any) -> None:
    """At 0.10 m and friction 0.8 the rear wall support is found (when the plan's lateral
    stance admits none, the solve frees the lateral positions and says so); the LP confirms the
    load margin the ladder asked for."""
    from geotruss_core.truss.contact import PHASE_SURFACES, Step
    from geotruss_core.truss.morphology import check_membership

    opt = PlannerOptions()
    by = {ph.name: ph.endpoint.solution for ph in plan010.phases}
    p3, p2 = by["P3_edge_clearance"], by["P2_front_left_seating"]
    sol, info = fz.solve_wall_configuration(
        ContactPhase.REAR_WALL,
        plan010.height,
        p3.nodes,
        p3.lengths,
        member_lengths(plan010.start),
        opt,
        alternatives=[("P2", p2.nodes, p2.lengths)],
    )
    assert info.success, info.attempts
    assert info.attempts[0].startswith("hard-target") and info.attempts[1].startswith("soft")
    if info.lateral == "free":  # the two fixed-stance attempts failed first
        assert not any(a.endswith("Solve_Succeeded") for a in info.attempts[:2])
    mem = check_membership(
        sol.nodes,
        sol.lengths,
        PHASE_SURFACES[ContactPhase.REAR_WALL],
        Step(plan010.height, opt.wall_x),
        friction=opt.friction,
    )
    assert mem.ok, mem.summary()
    assert info.beta_req >= 1.05 and mem.beta >= info.beta_req - 1e-4


def test_top_support_is_re_solved_from_an_endpoint_off_its_set(plan010: Any) -> None:
    """A restoration endpoint that is not in M (here: the 0.10 m one with its nodes moved 1 mm,
    so closure is off) is not the TOP answer: the TOP support is solved from it, all wheels on
    the top, and that solution passes the independent membership test (a plan that fails in
    P4 can leave its restoration endpoint a few micrometres off closure)."""
    from geotruss_core.truss.contact import PHASE_SURFACES, Step
    from geotruss_core.truss.morphology import check_membership

    opt = PlannerOptions()
    rest = plan010.phases[-1].endpoint.solution
    rng = np.random.default_rng(6)
    off = rest.nodes + rng.uniform(-1e-3, 1e-3, rest.nodes.shape)
    step, surf = Step(plan010.height, opt.wall_x), PHASE_SURFACES[ContactPhase.TOP]
    assert not check_membership(off, rest.lengths, surf, step, friction=opt.friction).ok
    sol, info = fz.solve_top_configuration(
        plan010.height, off, rest.lengths, member_lengths(plan010.start), opt
    )
    assert info.success and info.mode == "top re-solve", info.attempts
    mem = check_membership(sol.nodes, sol.lengths, surf, step, friction=opt.friction)
    assert mem.ok, mem.summary()
    assert np.max(np.abs(sol.nodes - rest.nodes)) < 0.05  # near the endpoint it started from


def test_paper_columns_only_with_the_data_file(monkeypatch: pytest.MonkeyPatch) -> None:
    """The product reports our numbers; the paper's appear only when read from the data file."""
    monkeypatch.setattr(sweep, "evaluate_height", _fake_results(lambda h: True, []))
    ours = fz.run([0.12], PlannerOptions(), bisect=False)
    doc, text = ours.to_json(), fz.format_report(ours)
    assert all("paper" not in row for row in doc["table"].values())
    assert "paper" not in doc["summary"] and "(paper " not in text and "| paper" not in text
    paper = load_feasibility_reference(PAPER_FILE)
    both = fz.run([0.12], PlannerOptions(), bisect=False, paper=paper)
    doc, text = both.to_json(), fz.format_report(both)
    assert doc["table"]["REAR_WALL"]["paper"] == paper.task_achievement["REAR_WALL"]
    assert f"(paper {paper.min_beta})" in text and "| paper Table theory" in text
