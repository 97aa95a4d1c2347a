"""Progress sinks of the feasibility analysis: a progress line is a plain string."""

from __future__ import annotations

import sys
from collections.abc import Callable

Progress = Callable[[str], None]


def quiet(_: str) -> None:
    """Drop the line (the default: library calls are silent)."""
    return None


def to_stderr(msg: str) -> None:
    """Print the line on stderr (module-level, so that worker processes can pickle it)."""
    print(msg, file=sys.stderr, flush=True)
