#!/usr/bin/env python3
"""The paper's two planning transfers (Fig. minimal_main_results a: objective evaluations of
Full and Primitive) measured on our planner, with the paper's counts noted in the figure.

    .venv/bin/python scripts/paper/transfer_figure.py [geotruss-plan-figures options ...]

Runs ``geotruss-plan-figures --only transfers --paper docs/paper/paper_results.json``; the
paper's counts are read from that file (Section 'Single-Source Transfer to Unseen Step
Heights'), ours are measured in this run and written to docs/figures/figures_data.json.
Further options (``--out DIR``, ``--transfers ...``) are passed on.
"""

from __future__ import annotations

import sys
from pathlib import Path

from geotruss_planner.figures import main as figures_main

PAPER_FILE = Path(__file__).resolve().parents[2] / "docs" / "paper" / "paper_results.json"


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if "--only" not in args:
        args = ["--only", "transfers", *args]
    return figures_main(["--paper", str(PAPER_FILE), *args])


if __name__ == "__main__":
    sys.exit(main())
