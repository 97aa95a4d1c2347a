"""The figures CLI's transfer argument (geotruss-plan-figures --transfers)."""

from __future__ import annotations

import argparse

import pytest

from geotruss_planner.figures import DEFAULT_TRANSFERS, transfer_arg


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
