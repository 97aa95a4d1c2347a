"""One cell of the capability map: the proven bounds, the plan the service would give, and the
sim climb of that plan.

ROS-free in this process: the plan comes from the planner's own ``plan_step`` core with the
planner node's configuration (``geotruss_planner/config/planner.yaml``), so a cell's plan is the
one a robot would get; the sim climb runs ``geotruss-sim-run`` (its own ROS graph on its own
domain) as a child process and reads its result JSON.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from geotruss_bringup import graph_table
from geotruss_planner.planner_params import SCHEMA as PLANNER_SCHEMA
from geotruss_planner.planner_params import options_from
from geotruss_planner.planning.core import PlannerError, PlannerOptions
from geotruss_planner.planning.service import PlanCache, PlanRequest, plan_step, validate_request

from .cells import Cell, CellResult, PlanOutcome, SimOutcome
from .errors import CapabilityError
from .limits import proven_limit


@dataclass(frozen=True)
class CellSettings:
    """How every cell is evaluated.

    planner_values: the planner node's checked parameters; sim: run the climb of each plan;
    run_dir: where each sim run writes its recording and result; sim_timeout_s: wall-time limit
    of one climb [s]."""

    planner_values: dict[str, Any]
    sim: bool
    run_dir: str
    sim_timeout_s: float = 3600.0


def planner_values(params_file: Path | None = None) -> dict[str, Any]:
    """The planner node's parameters from ``params_file`` (default: the package's planner.yaml),
    checked against its schema."""
    if params_file is None:
        cfg = graph_table.package_config_dir("geotruss_planner")
        if cfg is None:
            raise CapabilityError("geotruss_planner's config directory was not found")
        params_file = cfg / "planner.yaml"
    try:
        return PLANNER_SCHEMA.load(params_file)
    except (OSError, ValueError) as err:
        raise CapabilityError(f"{params_file}: {err}") from err


#: One plan cache per worker process and force limit: the source library is solved once per
#: worker (its cost is the library's, reported apart from each cell's own).
_CACHES: dict[tuple[float, str], PlanCache] = {}


def _cache(opt: PlannerOptions, source_height: float) -> PlanCache:
    """This worker's plan cache for ``opt``, with the source library solved ahead (as the planner
    node does at start-up), so that no cell pays for it."""
    key = (opt.force_limit, repr(opt))
    if key not in _CACHES:
        cache = PlanCache()
        with cache.lock:
            cache.prepare(source_height, opt)
        _CACHES[key] = cache
    return _CACHES[key]


def plan_cell(cell: Cell, values: dict[str, Any]) -> PlanOutcome:
    """The plan_step answer at the cell, as the planner node would serve it."""
    base = replace(options_from(values), force_limit=cell.force_limit)
    source_height, max_height = float(values["source_height"]), float(values["max_height"])
    req = PlanRequest(target_height=cell.height, member_force_limit=cell.force_limit)
    try:  # a request the service refuses at once needs no library
        validate_request(req, source_height, max_height, base)
    except PlannerError as err:
        return PlanOutcome(False, str(err), 0, 0.0)
    res = plan_step(
        req,
        _cache(base, source_height),
        default_source=source_height,
        max_height=max_height,
        base=base,
    )
    phases = () if res.plan is None else res.plan.phases
    return PlanOutcome(
        success=bool(res.success),
        message=res.message,
        objective_evaluations=int(res.cost.request.objective_evaluations),
        time_s=float(res.time_s),
        library_objective_evaluations=int(res.cost.library.objective_evaluations),
        library_time_s=float(res.cost.library.time_s),
        projected_phases=tuple(p.name for p in phases if p.method == "projected"),
        recomputed_phases=tuple(p.name for p in phases if p.method != "projected"),
    )


def sim_command(cell: Cell, result_json: Path, out_dir: Path, timeout_s: float) -> list[str]:
    """The ``geotruss-sim-run`` command line of a cell's climb."""
    return [
        sys.executable,
        "-m",
        "geotruss_experiments.sim_run",
        "--height",
        f"{cell.height:.6g}",
        "--member-force-limit",
        f"{cell.force_limit:.6g}",
        "--json",
        str(result_json),
        "--out",
        str(out_dir),
        "--timeout",
        f"{timeout_s:.0f}",
    ]


def sim_cell(cell: Cell, run_dir: Path, timeout_s: float) -> SimOutcome:
    """Climb the cell's step in the sim graph; the verdict from its result JSON."""
    out = run_dir / cell.key
    result_json = out / "result.json"
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    with open(out / "sim_run.log", "w") as log:
        proc = subprocess.run(
            sim_command(cell, result_json, out, timeout_s),
            stdout=log,
            stderr=subprocess.STDOUT,
            timeout=timeout_s + 300.0,
            check=False,
        )
    wall = time.perf_counter() - t0
    try:
        doc = json.loads(result_json.read_text())
    except (OSError, ValueError) as err:
        return SimOutcome(
            False,
            f"geotruss-sim-run exited {proc.returncode} without a result ({err}); "
            f"log {out / 'sim_run.log'}",
            None,
            None,
            str(result_json),
            wall,
        )
    return SimOutcome(
        passed=bool(doc.get("passed")),
        reason=str(doc.get("reason", "")),
        peak_member_force_n=doc.get("peak_member_force_N"),
        real_time_factor=doc.get("real_time_factor"),
        result_json=str(result_json),
        wall_time_s=wall,
    )


def evaluate_cell(cell: Cell, settings: CellSettings) -> CellResult:
    """A cell's bounds, plan and (with ``settings.sim`` and a plan) sim climb."""
    t0 = time.perf_counter()
    worker = f"{socket.gethostname()}:{os.getpid()}"
    limit = proven_limit(cell)
    if limit is not None:
        return CellResult(cell, None, None, limit, time.perf_counter() - t0, worker)
    errors: list[str] = []
    try:
        plan = plan_cell(cell, settings.planner_values)
    except Exception as err:  # noqa: BLE001 - one cell's failure must not end the map
        errors.append(f"plan_step raised {err!r}")
        plan = None
    sim = None
    if settings.sim and plan is not None and plan.success:
        try:
            sim = sim_cell(cell, Path(settings.run_dir), settings.sim_timeout_s)
        except (OSError, subprocess.SubprocessError) as err:
            errors.append(f"sim run failed to run: {err!r}")
    return CellResult(cell, plan, sim, None, time.perf_counter() - t0, worker, tuple(errors))
