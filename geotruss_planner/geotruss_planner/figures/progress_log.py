"""Progress lines of the figures run on stderr, with the time since the module was imported."""

from __future__ import annotations

import sys
import time

_T0 = time.perf_counter()


def log(msg: str) -> None:
    """Progress line on stderr, with the elapsed time."""
    print(f"[figures {time.perf_counter() - _T0:6.1f}s] {msg}", file=sys.stderr, flush=True)
