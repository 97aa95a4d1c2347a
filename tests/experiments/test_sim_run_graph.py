"""geotruss-sim-run's graph: per-run parameters reach the right node, bad ones are refused."""

from __future__ import annotations

from pathlib import Path

import pytest

from geotruss_bringup import graph_table
from geotruss_experiments.sim_graph import build_graph
from geotruss_experiments.sim_run import main
from geotruss_sim.scenarios import get_scenario


def _planner_params(graph: graph_table.Graph) -> dict[str, object]:
    return next(n.parameters for n in graph.nodes if n.name == "planner")


def test_support_distance_goes_to_the_planner(tmp_path: Path) -> None:
    scenario = get_scenario("enhanced", 0.30)
    default = build_graph(scenario, "pg", tmp_path / "run.mcap", 0.0)
    assert "support_distance" not in _planner_params(default)  # the planner's YAML value
    graph = build_graph(scenario, "pg", tmp_path / "run.mcap", 0.0, support_distance=0.015)
    assert _planner_params(graph)["support_distance"] == pytest.approx(0.015)


def test_a_support_distance_out_of_range_exits_2_naming_the_range(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["--height", "0.30", "--support-distance", "0.5"]) == 2
    assert "outside the valid range (float in [0.0, 0.2] m)" in capsys.readouterr().err
