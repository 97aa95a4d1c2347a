"""Helpers shared by the infrastructure tests (processes, /proc inspection, waiting)."""

from __future__ import annotations

import sys
from pathlib import Path

from proc_helpers import Proc, wait_for

__all__ = [
    "HERE",
    "NODES",
    "REPO",
    "TEST_GRAPHS",
    "VENV_BIN",
    "Proc",
    "alive",
    "processes_in_groups",
    "wait_for",
]

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
VENV_BIN = Path(sys.executable).parent
NODES = HERE / "nodes"
TEST_GRAPHS = HERE / "graphs.yaml"


def alive(pid: int) -> bool:
    """True when the process exists and is not a zombie."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def processes_in_groups(pgids: set[int]) -> list[int]:
    """Live (non-zombie) processes whose process group is one of ``pgids``."""
    found = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        state, pgrp = fields[0], int(fields[2])
        if pgrp in pgids and state != "Z":
            found.append(int(d.name))
    return found
