"""geotruss-plan's --json path is checked before the solve."""

from __future__ import annotations

from pathlib import Path

import pytest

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
