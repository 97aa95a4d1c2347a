"""``geotruss-feasibility``: arguments, the run, the report on stdout and the JSON document."""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable
from pathlib import Path

from geotruss_core.truss.contact import GEOMETRIC_HEIGHT_LIMIT, check_height
from geotruss_core.truss.geometry import DEFAULT_PARAMS, TrussModelError

from ..paper_reference import load_feasibility_reference
from ..planning.core import PlannerError, PlannerOptions
from .progress import Progress, quiet, to_stderr
from .sweep import DEFAULT_BISECT_RANGE, DEFAULT_HEIGHTS, DEFAULT_TOL, available_cores, run
from .text_report import format_report

FRICTION_RANGE = (0.0, 3.0)  # (lo, hi], as PlannerOptions accepts

DESCRIPTION = (
    "Support-phase feasibility analysis of GeoTrussRover (paper Section 4.1).\n\n"
    "For each step height H: solve the semantic sequence P1-P4 + restoration "
    "(plan_source), then\nevaluate the five support configurations GROUND (start), "
    "FRONT_WALL (wall solve),\nFRONT_TOP (P2 endpoint), REAR_WALL (wall solve from the "
    "P3 endpoint) and TOP (restoration\nendpoint): alpha* for wheel-only, shape-only "
    "and augmented inputs, beta*, stroke reserve,\nrank R, closure residual and "
    "membership of the morphology set M_{sigma,H}.\n\nPrints our mean alpha* (over "
    "configurations in M), min beta* and stroke reserve (with\n--paper FILE, the "
    "paper's numbers from that data file beside them), and (--bisect) two\nheights: the "
    "highest step at which all five support configurations are in their\nmorphology sets "
    "(the paper's criterion), and the highest at which every knot of the plan\nis (a "
    "connected traversal). Progress goes to stderr, the report to stdout."
)


def _epilog() -> str:
    return (
        f"Valid heights: (0, {GEOMETRIC_HEIGHT_LIMIT:.3f}] m (the geometric limit); wheel "
        f"radius {DEFAULT_PARAMS.wheel_radius:.4f} m.\n"
        "Exit codes: 0 all feasible, 1 some height/configuration infeasible (reported), "
        "2 bad input.\n\n"
        "Examples:\n"
        "  geotruss-feasibility                               # the default sweep + "
        "bisection\n"
        "  geotruss-feasibility --heights 0.10 --no-bisect --json out.json\n"
        "  geotruss-feasibility --friction 0.5 --bisect-range 0.05 0.30 --tol 0.002\n"
        "  geotruss-feasibility --paper docs/paper/paper_results.json   # beside the paper"
    )


def height_arg(text: str) -> float:
    """argparse type: a step height in (0, GEOMETRIC_HEIGHT_LIMIT] m."""
    try:
        v = float(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(
            f"step height must be a number in (0, {GEOMETRIC_HEIGHT_LIMIT:.3f}] m, got {text!r}"
        ) from err
    try:
        return check_height(v)
    except TrussModelError as err:
        raise argparse.ArgumentTypeError(str(err)) from err


def positive_arg(name: str, unit: str) -> Callable[[str], float]:
    """argparse type: a finite number > 0 (``name`` and ``unit`` for the message)."""

    def conv(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            v = float("nan")
        if not (math.isfinite(v) and v > 0):
            raise argparse.ArgumentTypeError(
                f"{name} must be finite and in (0, inf) {unit}, got {text!r}"
            )
        return v

    return conv


def friction_arg(text: str) -> float:
    """argparse type: a friction coefficient in FRICTION_RANGE (lo, hi]."""
    lo, hi = FRICTION_RANGE
    try:
        v = float(text)
    except ValueError:
        v = float("nan")
    if not (math.isfinite(v) and lo < v <= hi):
        raise argparse.ArgumentTypeError(
            f"friction must be finite and in ({lo:g}, {hi:g}], got {text!r}"
        )
    return v


def jobs_arg(text: str) -> int:
    """argparse type: a worker-process count >= 1."""
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"--jobs must be an integer >= 1, got {text!r}")
    return n


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="geotruss-feasibility",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description=DESCRIPTION,
        epilog=_epilog(),
    )
    ap.add_argument(
        "--heights",
        type=height_arg,
        nargs="+",
        default=list(DEFAULT_HEIGHTS),
        metavar="H",
        help="step heights to sweep [m] (default: %(default)s)",
    )
    ap.add_argument(
        "--force-limit",
        type=positive_arg("force limit", "N"),
        default=DEFAULT_PARAMS.member_force_max,
        metavar="N",
        help="member force limit F_max [N] (default: %(default)s)",
    )
    ap.add_argument(
        "--friction",
        type=friction_arg,
        default=DEFAULT_PARAMS.friction,
        metavar="MU",
        help="wheel-terrain friction coefficient, in (0, 3] (default: %(default)s)",
    )
    ap.add_argument("--json", type=Path, metavar="FILE", help="write the full results here")
    ap.add_argument(
        "--paper",
        type=Path,
        metavar="FILE",
        help="show the paper's numbers from this data file beside ours "
        "(docs/paper/paper_results.json)",
    )
    ap.add_argument(
        "--bisect",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="find the highest feasible step by bisection (default: on)",
    )
    ap.add_argument(
        "--bisect-range",
        type=height_arg,
        nargs=2,
        metavar=("LO", "HI"),
        default=list(DEFAULT_BISECT_RANGE),
        help="bisection bracket [m] (default: %(default)s)",
    )
    ap.add_argument(
        "--tol",
        type=positive_arg("tol", "m"),
        default=DEFAULT_TOL,
        metavar="M",
        help="bisection stops when the bracket is narrower than this [m] (default: %(default)s)",
    )
    ap.add_argument(
        "--jobs",
        type=jobs_arg,
        default=None,
        metavar="N",
        help="worker processes for the height sweep (default: the available cores, "
        f"here {available_cores()}; 1 = in this process)",
    )
    ap.add_argument("--quiet", action="store_true", help="no progress on stderr")
    return ap


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    a = ap.parse_args(argv)
    if a.bisect and not a.bisect_range[0] < a.bisect_range[1]:
        ap.error(
            f"--bisect-range needs LO < HI within (0, {GEOMETRIC_HEIGHT_LIMIT:.3f}] m, got "
            f"{a.bisect_range[0]} {a.bisect_range[1]}"
        )
    progress: Progress = quiet if a.quiet else to_stderr
    try:
        paper = None if a.paper is None else load_feasibility_reference(a.paper)
        opt = PlannerOptions(force_limit=a.force_limit, friction=a.friction)
        rep = run(
            a.heights,
            opt,
            bisect=a.bisect,
            bisect_range=tuple(a.bisect_range),
            tol=a.tol,
            progress=progress,
            jobs=a.jobs or available_cores(),
            paper=paper,
        )
    except (PlannerError, TrussModelError) as err:
        print(f"geotruss-feasibility: error: {err}", file=sys.stderr)
        return 2
    print(format_report(rep))
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps(rep.to_json(), indent=1, allow_nan=False) + "\n")
        print(f"wrote {a.json}")
    return 0 if all(x.feasible for x in rep.results) else 1
