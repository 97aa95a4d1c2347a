#!/usr/bin/env python3
"""The paper's support-phase feasibility analysis (Table theory, min beta*, stroke reserve, the
highest feasible step) run on our model and printed beside the paper's numbers.

    .venv/bin/python scripts/paper/feasibility_table.py [geotruss-feasibility options ...]

Runs ``geotruss-feasibility`` at the paper's tested heights with ``--paper``: the paper's
numbers are read from docs/paper/paper_results.json (each with its table or section), ours are
computed in this run.  Further options (``--json FILE``, ``--no-bisect``, ``--jobs N``, ...) are
passed on; a ``--heights`` given here replaces the paper's.  Exit code: that of
geotruss-feasibility.
"""

from __future__ import annotations

import sys
from pathlib import Path

from geotruss_planner.feasibility import main as feasibility_main
from geotruss_planner.paper_reference import load_feasibility_reference

PAPER_FILE = Path(__file__).resolve().parents[2] / "docs" / "paper" / "paper_results.json"


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if "--heights" not in args:
        heights = load_feasibility_reference(PAPER_FILE).tested_heights
        args = ["--heights", *(f"{h:g}" for h in heights), *args]
    return feasibility_main(["--paper", str(PAPER_FILE), *args])


if __name__ == "__main__":
    sys.exit(main())
