"""Helpers of the sim tests (subprocesses with their output in a file)."""

from __future__ import annotations

import sys
from pathlib import Path

from proc_helpers import Proc as _Proc
from proc_helpers import wait_for

__all__ = ["HERE", "NODES", "REPO", "TEST_GRAPHS", "VENV_BIN", "Proc", "wait_for"]

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
VENV_BIN = Path(sys.executable).parent
NODES = HERE / "nodes"
TEST_GRAPHS = HERE / "graphs.yaml"


class Proc(_Proc):
    """A test subprocess (see proc_helpers.Proc); sim processes get 30 s by default."""

    DEFAULT_TIMEOUT = 30.0
