"""``geotruss-capability``: which step heights the robot can climb, at which member force limits.

For each (height, force limit) cell: a bound that proves no plan exists, else the plan the
planner service would give (every knot in its morphology set), else "unknown"; with ``--sim``
the sim climb of each plan (``geotruss-sim-run``).  The cells run on Dask distributed (a local
cluster, or ``--scheduler`` to use one across machines), the result file is rewritten after
every cell and a second run with the same settings continues where the first stopped.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .cells import CellResult, grid, parse_heights
from .errors import CapabilityError
from .evaluate_cell import CellSettings, planner_values
from .result_store import ResultStore

PROG = "geotruss-capability"
DEFAULT_HEIGHTS = "0.05:0.46:0.01"
DEFAULT_FORCE_LIMITS = "54,250"
EXIT_OK, EXIT_BAD_INPUT = 0, 2


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog=PROG,
        description=__doc__.split("\n\n")[1] if __doc__ else None,
        epilog="Short run: geotruss-capability --heights 0.10,0.20 --force-limits 54 "
        "--json runs/cap.json.  Full map (hours; resumable): geotruss-capability --sim "
        "--json docs/data/capability_map.json --figure docs/figures/capability_map.png",
    )
    ap.add_argument(
        "--heights",
        default=DEFAULT_HEIGHTS,
        help="step heights [m]: start:stop:step (stop included) or a comma list "
        f"(default {DEFAULT_HEIGHTS})",
    )
    ap.add_argument(
        "--force-limits",
        default=DEFAULT_FORCE_LIMITS,
        help=f"member force limits [N], comma list (default {DEFAULT_FORCE_LIMITS})",
    )
    ap.add_argument("--json", type=Path, required=True, help="result file (resumed if present)")
    ap.add_argument("--figure", type=Path, default=None, help="write the map figure here")
    ap.add_argument(
        "--sim",
        action=argparse.BooleanOptionalAction,
        default=False,
        help="also climb every plan in the sim graph (minutes per cell; default: off)",
    )
    ap.add_argument(
        "--run-dir",
        type=Path,
        default=Path("runs/capability"),
        help="where the sim runs write their recordings and results",
    )
    ap.add_argument(
        "--sim-timeout", type=float, default=3600.0, help="wall-time limit of one climb [s]"
    )
    ap.add_argument(
        "--jobs", type=int, default=2, help="worker processes of the local cluster (default 2)"
    )
    ap.add_argument(
        "--scheduler",
        default=None,
        help="address of a running Dask scheduler (tcp://host:8786) to run the cells on its "
        "workers instead of a local cluster",
    )
    ap.add_argument(
        "--planner-params",
        type=Path,
        default=None,
        help="planner parameters file (default: geotruss_planner/config/planner.yaml)",
    )
    return ap


def _force_limits(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(p) for p in text.split(",") if p.strip())
    except ValueError as err:
        raise CapabilityError(f"--force-limits {text!r}: {err} (e.g. 54,250)") from err
    if not values:
        raise CapabilityError(f"--force-limits {text!r}: no force limit given")
    return values


def _line(r: CellResult) -> str:
    head = f"H={r.cell.height:.3f} m, F={r.cell.force_limit:g} N: {r.status.upper()}"
    if r.limit is not None:
        return f"{head} ({r.limit.bound}: {r.limit.detail})"
    parts = [] if r.plan is None else [r.plan.message]
    if r.sim is not None:
        parts.append(f"sim {'PASS' if r.sim.passed else 'FAIL'}: {r.sim.reason}")
    parts += list(r.errors)
    return f"{head} ({'; '.join(parts)}) in {r.time_s:.1f} s"


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.jobs < 1 or args.sim_timeout <= 0:
            raise CapabilityError("--jobs must be >= 1 and --sim-timeout > 0")
        cells = grid(parse_heights(args.heights), _force_limits(args.force_limits))
        values = planner_values(args.planner_params)
        cell_settings = CellSettings(
            values, bool(args.sim), str(args.run_dir.resolve()), args.sim_timeout
        )
        store = ResultStore(
            args.json, {"sim": bool(args.sim), "planner": {k: values[k] for k in sorted(values)}}
        )
    except CapabilityError as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    todo = store.pending(cells)
    where = f"scheduler {args.scheduler}" if args.scheduler else f"{args.jobs} local workers"
    print(
        f"[{PROG}] {len(cells)} cells, {len(cells) - len(todo)} already in {args.json}, "
        f"{len(todo)} to run on {where}",
        flush=True,
    )
    t0 = time.perf_counter()
    done = [0]

    def take(result: CellResult) -> None:
        store.add(result)
        done[0] += 1
        print(f"[{PROG}] {done[0]}/{len(todo)} {_line(result)}", flush=True)

    if todo:
        from .cluster import dask_client, run_cells

        with dask_client(args.scheduler, args.jobs) as client:
            run_cells(client, todo, cell_settings, take)
    store.write()
    keys = {c.key for c in cells}
    results = [r for k, r in store.results.items() if k in keys]
    if args.figure is not None:
        from .figure import plot_map

        what = "planned and executed in the sim" if args.sim else "planned"
        plot_map(results, args.figure, f"capability map ({what})")
        print(f"[{PROG}] figure: {args.figure}")
    print(f"[{PROG}] {len(todo)} cells in {time.perf_counter() - t0:.1f} s; result: {args.json}")
    return EXIT_OK
