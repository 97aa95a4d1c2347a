"""The figures CLI's transfer argument (geotruss-plan-figures --transfers)."""

from __future__ import annotations

import argparse
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest

from geotruss_planner.figures import DEFAULT_TRANSFERS, transfer_arg
from geotruss_planner.figures.transfer_figure import _paper_counts
from geotruss_planner.paper_reference import load_transfer_references


def test_transfer_takes_an_optional_support_distance() -> None:
    assert transfer_arg("0.10:0.075") == (0.10, 0.075, None)
    assert transfer_arg("0.20:0.30:0.015") == (0.20, 0.30, 0.015)
    assert (0.20, 0.30, 0.015) in DEFAULT_TRANSFERS


@pytest.mark.parametrize("bad", ["0.10", "0.1:0.2:0.3:0.4", "a:b", ""])
def test_a_malformed_transfer_names_the_format(bad: str) -> None:
    with pytest.raises(argparse.ArgumentTypeError, match="SOURCE:TARGET or SOURCE:TARGET:"):
        transfer_arg(bad)


def test_a_support_distance_out_of_range_names_the_range() -> None:
    with pytest.raises(argparse.ArgumentTypeError, match=r"support_distance must be in \[0, 0.2\]"):
        transfer_arg("0.20:0.30:0.5")


def test_a_bad_force_limit_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    from geotruss_planner.figures import main

    with pytest.raises(SystemExit) as exc:
        main(["--force-limit", "-1", "--only", "transfers"])
    assert exc.value.code == 2
    assert (
        "--force-limit: planner option force_limit must be finite and > 0"
        in capsys.readouterr().err
    )


PAPER_FILE = Path(__file__).resolve().parents[2] / "docs" / "paper" / "paper_results.json"


def test_the_paper_counts_are_read_for_the_default_transfers() -> None:
    """Each default transfer has the paper's counts in the data file, found by its heights."""
    refs = load_transfer_references(PAPER_FILE)
    for src, tgt, _ in DEFAULT_TRANSFERS:
        m: Any = SimpleNamespace(source_height=src, target_height=tgt)
        ref = _paper_counts(m, refs)
        assert ref is not None and ref.full_evaluations > ref.primitive_evaluations > 0
    other: Any = SimpleNamespace(source_height=0.1, target_height=0.2)
    assert _paper_counts(other, refs) is None


def test_a_missing_paper_file_exits_2(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    from geotruss_planner.figures import main

    with pytest.raises(SystemExit) as exc:
        main(["--paper", str(tmp_path / "none.json"), "--only", "transfers"])
    assert exc.value.code == 2
    assert "cannot read the paper data file" in capsys.readouterr().err
