"""The figures CLI's transfer argument (geotruss-plan-figures --transfers)."""

from __future__ import annotations

import argparse

import pytest

from geotruss_planner.figures import DEFAULT_TRANSFERS, _transfer


def test_transfer_takes_an_optional_support_distance() -> None:
    assert _transfer("0.10:0.075") == (0.10, 0.075, None)
    assert _transfer("0.20:0.30:0.015") == (0.20, 0.30, 0.015)
    assert (0.20, 0.30, 0.015) in DEFAULT_TRANSFERS


@pytest.mark.parametrize("bad", ["0.10", "0.1:0.2:0.3:0.4", "a:b", ""])
def test_a_malformed_transfer_names_the_format(bad: str) -> None:
    with pytest.raises(argparse.ArgumentTypeError, match="SOURCE:TARGET or SOURCE:TARGET:"):
        _transfer(bad)
