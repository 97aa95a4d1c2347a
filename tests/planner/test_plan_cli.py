"""geotruss-plan's --json output: its path is checked before the solve, and it reports the
plan's conditioning (geotruss_core.truss.conditioning)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from geotruss_core.truss.conditioning import SIGMA_WARN
from geotruss_planner import plan_cli


def test_a_json_path_that_cannot_be_created_fails_before_solving(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    with pytest.raises(SystemExit) as exc:
        plan_cli.main(["--target", "0.075", "--json", str(blocker / "sub" / "plan.json")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "cannot create its directory" in err
    assert "source solve" not in err


def test_the_plan_json_reports_its_conditioning(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "nested" / "plan.json"
    assert plan_cli.main(["--target", "0.075", "--json", str(out)]) == 0
    cond = json.loads(out.read_text())["conditioning"]
    assert cond["first_turned_knot"] is None
    assert cond["min_cell_side_m"] > 0.3
    assert cond["min_sigma_between_knots"] > SIGMA_WARN
    assert "warning:" not in capsys.readouterr().err
