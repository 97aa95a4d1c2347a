"""The capability map: cells, the bounds that prove a cell impossible, the resumable result
file, and a short run of the CLI on a local Dask cluster."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from geotruss_core.truss.contact import GEOMETRIC_HEIGHT_LIMIT, Surface
from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    MEMBERS,
    NODE_NAMES,
    WHEEL_NODES,
    node_masses,
    nominal_nodes,
)
from geotruss_core.truss.statics import load_multiplier
from geotruss_experiments.capability import CapabilityError, Cell, CellResult, PlanOutcome, main
from geotruss_experiments.capability.cells import grid, parse_heights
from geotruss_experiments.capability.limits import lifted_wheel_force_bound, proven_limit
from geotruss_experiments.capability.result_store import ResultStore


def test_heights_and_cells_are_validated() -> None:
    assert parse_heights("0.05:0.08:0.01") == (0.05, 0.06, 0.07, 0.08)
    assert parse_heights("0.10,0.2") == (0.10, 0.2)
    for bad in ("0.1:0.05:0.01", "0.1:0.2:0", "a,b", ""):
        with pytest.raises(CapabilityError):
            parse_heights(bad)
    with pytest.raises(CapabilityError, match=r"height must be in \[0.01, 1.0\] m"):
        Cell(float("nan"), 54.0)
    with pytest.raises(CapabilityError, match="force limit must be in"):
        Cell(0.10, 0.5)
    cells = grid((0.2, 0.1, 0.1), (250.0, 54.0))
    assert [(c.height, c.force_limit) for c in cells] == [
        (0.1, 54.0),
        (0.2, 54.0),
        (0.1, 250.0),
        (0.2, 250.0),
    ]


def test_geometric_reach_rules_out_only_heights_above_the_limit() -> None:
    assert proven_limit(Cell(0.46, 54.0)) is None
    above = proven_limit(Cell(GEOMETRIC_HEIGHT_LIMIT + 0.01, 54.0))
    assert above is not None and above.bound == "geometric reach"


@pytest.mark.parametrize("lifted", WHEEL_NODES)
def test_lifted_wheel_bound_holds_in_the_load_lp(lifted: int) -> None:
    """The bound is independent of the configuration: the load LP's gravity scale with that
    wheel lifted never exceeds deg * F / (m g), whatever the shape."""
    masses = node_masses(DEFAULT_PARAMS)
    degree = np.bincount(MEMBERS.ravel(), minlength=len(NODE_NAMES))
    rng = np.random.default_rng(lifted)
    base = nominal_nodes(DEFAULT_PARAMS)
    surfaces = tuple(Surface.NONE if n == lifted else Surface.GROUND for n in WHEEL_NODES)
    for trial in range(3):
        nodes = base.copy()
        if trial:  # lift the wheel node and move the free nodes: another shape, same topology
            nodes[lifted, 2] += 0.03
            free = [i for i in range(len(NODE_NAMES)) if i not in WHEEL_NODES]
            nodes[free] += rng.normal(scale=0.01, size=(len(free), 3))
        for force_limit in (1.0, 3.0, 54.0):
            res = load_multiplier(nodes, surfaces, force_limit=force_limit)
            assert res.success
            cap = degree[lifted] * force_limit / (masses[lifted] * DEFAULT_PARAMS.gravity)
            assert res.beta <= cap + 1e-9
    need, _ = lifted_wheel_force_bound()
    below = proven_limit(Cell(0.10, 0.95 * need))
    assert below is not None and below.bound == "lifted wheel equilibrium"
    assert proven_limit(Cell(0.10, 1.05 * need)) is None


def _result(h: float, f: float, ok: bool) -> CellResult:
    return CellResult(Cell(h, f), PlanOutcome(ok, "m", 10, 0.1, ("P1",), ()), time_s=0.2)


def test_result_store_resumes_and_refuses_other_settings(tmp_path: Path) -> None:
    path = tmp_path / "cap.json"
    store = ResultStore(path, {"sim": False})
    store.add(_result(0.10, 54.0, True))
    store.add(_result(0.20, 54.0, False))
    again = ResultStore(path, {"sim": False})
    assert [c.key for c in again.pending(grid((0.10, 0.20, 0.30), (54.0,)))] == ["300mm_54N"]
    assert again.results["100mm_54N"].status == "planned"
    assert again.results["200mm_54N"].status == "unknown"
    doc = json.loads(path.read_text())
    assert doc["summary"]["54"] == {
        "cells": 2,
        "executed": 0,
        "planned": 1,
        "impossible": 0,
        "unknown": 1,
        "highest_planned_m": 0.10,
    }
    with pytest.raises(CapabilityError, match="other settings"):
        ResultStore(path, {"sim": True})
    path.write_text(path.read_text()[:40])
    with pytest.raises(CapabilityError, match="not a readable capability file"):
        ResultStore(path, {"sim": False})


def test_cli_runs_cells_on_a_local_dask_cluster_and_resumes(tmp_path: Path) -> None:
    """Four cells on one Dask worker: three ruled out by a bound, one the planner service
    refuses (above its max_height, so no solve): unknown, with the planner's message.  The
    second run has nothing left to do; bad input exits 2."""
    need, _ = lifted_wheel_force_bound()
    out, fig = tmp_path / "cap.json", tmp_path / "cap.png"
    argv = [
        "--heights",
        f"0.50,{GEOMETRIC_HEIGHT_LIMIT + 0.05:.2f}",
        "--force-limits",
        f"54,{0.5 * need:.3f}",
        "--jobs",
        "1",
        "--json",
        str(out),
        "--figure",
        str(fig),
    ]
    assert main(argv) == 0
    doc = json.loads(out.read_text())
    cells = doc["cells"]
    assert len(cells) == 4
    assert cells["500mm_54N"]["status"] == "unknown"
    assert "target_height must be" in cells["500mm_54N"]["plan"]["message"]
    bounds = sorted(v["limit"]["bound"] for k, v in cells.items() if k != "500mm_54N")
    assert bounds == ["geometric reach", "geometric reach", "lifted wheel equilibrium"]
    assert fig.stat().st_size > 1000
    assert main(argv) == 0
    assert json.loads(out.read_text())["cells"] == cells
    assert main(["--heights", "0.1:0.0:0.01", "--json", str(out)]) == 2
