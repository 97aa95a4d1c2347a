"""``geotruss-plan-figures``: arguments, the three figures, and figures_data.json."""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import matplotlib

from ..paper_reference import TransferReference, load_transfer_references
from ..planning.core import PlannerError, PlannerOptions, SolvedPlan, project_plan
from .morphology_family import DEFAULT_HEIGHTS, plot_morphology_family
from .plan_summary import plan_failure
from .primitives import choose_primitives_plan, plot_primitives
from .progress_log import log
from .source_plans import SourcePlanCache
from .transfer_figure import plot_transfer_evaluations
from .transfers import DEFAULT_TRANSFERS, describe_transfer, measure_transfer

FIGURES = ("family", "primitives", "transfers")


def transfer_arg(text: str) -> tuple[float, float, float | None]:
    """argparse type: SOURCE:TARGET[:SUPPORT_DISTANCE] in m."""
    try:
        parts = [float(v) for v in text.split(":")]
        if len(parts) not in (2, 3):
            raise ValueError(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(
            f"transfer must be SOURCE:TARGET or SOURCE:TARGET:SUPPORT_DISTANCE in m, got {text!r}"
        ) from err
    dist = parts[2] if len(parts) == 3 else None
    if dist is not None:
        try:
            PlannerOptions(support_distance=dist)
        except PlannerError as err:
            raise argparse.ArgumentTypeError(f"transfer {text!r}: {err}") from err
    return parts[0], parts[1], dist


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="geotruss-plan-figures",
        description="Regenerate the planner figures (morphology family, primitives, transfer "
        "evaluations) as PNGs, every plan solved in this run.",
    )
    ap.add_argument("--out", type=Path, default=Path("docs/figures"), help="output directory")
    ap.add_argument(
        "--heights",
        type=float,
        nargs="+",
        default=list(DEFAULT_HEIGHTS),
        help="family step heights [m] (default 7 in [0.05, 0.20])",
    )
    ap.add_argument(
        "--family-method",
        choices=("source", "projected"),
        default="source",
        help="family plans: source solve at each height (default), or projection "
        "(with recompute of failing phases) from --family-source",
    )
    ap.add_argument("--family-source", type=float, default=0.10, help="source height [m]")
    ap.add_argument("--primitives-height", type=float, default=0.20, help="Fig. primitives H [m]")
    ap.add_argument(
        "--transfers",
        type=transfer_arg,
        nargs="+",
        default=list(DEFAULT_TRANSFERS),
        metavar="SRC:TGT[:D]",
        help="transfers of Fig. minimal_main_results a, optionally with the planner's support "
        "distance D [m] (default 0.10:0.075 0.20:0.30:0.015)",
    )
    ap.add_argument("--force-limit", type=float, default=None, help="member force limit [N]")
    ap.add_argument(
        "--paper",
        type=Path,
        metavar="FILE",
        help="note the paper's transfer counts from this data file in the transfer figure "
        "(docs/paper/paper_results.json)",
    )
    ap.add_argument(
        "--only", choices=FIGURES, nargs="+", default=None, help="regenerate only these figures"
    )
    return ap


def _transfers_figure(
    args: argparse.Namespace,
    opt: PlannerOptions,
    cache: SourcePlanCache,
    out: Path,
    paper: Sequence[TransferReference],
) -> list[dict[str, Any]]:
    transfers = []
    for h0, h, dist in args.transfers:
        t_opt = opt if dist is None else replace(opt, support_distance=dist)
        src = (cache if dist is None else SourcePlanCache(t_opt)).source_for(h0, h)
        log(
            f"transfer {h0:.3f} -> {h:.3f} m (support distance {t_opt.support_distance} m): "
            "Primitive then Full ..."
        )
        m = measure_transfer(src, h, t_opt)
        log("  " + describe_transfer(m))
        transfers.append(m)
    path = out / "minimal_main_results_a.png"
    plot_transfer_evaluations(transfers, path, paper)
    log(f"wrote {path}")
    return [m.to_json() for m in transfers]


def _family_plans(
    args: argparse.Namespace, opt: PlannerOptions, cache: SourcePlanCache, heights: list[float]
) -> tuple[list[SolvedPlan], str]:
    if args.family_method == "source":
        return [cache.source(h) for h in heights], "source solve at each height"
    src = cache.source(args.family_source)
    plans = []
    for h in heights:
        log(f"family: projecting {args.family_source:.3f} -> {h:.3f} m ...")
        plans.append(project_plan(src, h, opt))
        fail = plan_failure(plans[-1])
        log(f"  {'INFEASIBLE ' + fail if fail else 'feasible'}")
    return plans, f"projected from H0 = {args.family_source:.2f} m, failing phases recomputed"


def _write_data(path: Path, data: dict[str, Any]) -> None:
    """Merge ``data`` into the JSON file at ``path``: figures not regenerated keep their data."""
    old: dict[str, Any] = {}
    if path.exists():
        try:
            old = json.loads(path.read_text())
        except json.JSONDecodeError:
            old = {}
    old.update(data)
    path.write_text(json.dumps(old, indent=2) + "\n")
    log(f"wrote {path}")


def main(argv: Sequence[str] | None = None) -> int:
    matplotlib.use("Agg")  # headless: the figures are files
    ap = build_parser()
    args = ap.parse_args(argv)
    opt = PlannerOptions()
    if args.force_limit is not None:
        try:
            opt = replace(opt, force_limit=args.force_limit)  # validated by __post_init__
        except PlannerError as err:
            ap.error(f"--force-limit: {err}")
    try:
        paper = () if args.paper is None else load_transfer_references(args.paper)
    except PlannerError as err:
        ap.error(f"--paper: {err}")
    which = set(args.only or FIGURES)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    cache = SourcePlanCache(opt)
    heights = sorted({round(h, 6) for h in args.heights})
    data: dict[str, Any] = {"options": {k: getattr(opt, k) for k in opt.__dataclass_fields__}}
    if "transfers" in which:
        data["transfers"] = _transfers_figure(args, opt, cache, out, paper)
    if "family" in which:
        plans, note = _family_plans(args, opt, cache, heights)
        path = out / "morphology_family.png"
        data["morphology_family"] = plot_morphology_family(plans, path, note)
        log(f"wrote {path}")
    if "primitives" in which:
        plan, title = choose_primitives_plan(cache, args.primitives_height, heights)
        path = out / "primitives.png"
        data["primitives"] = plot_primitives(plan, path, title)
        log(f"wrote {path}")
    _write_data(out / "figures_data.json", data)
    return 0
