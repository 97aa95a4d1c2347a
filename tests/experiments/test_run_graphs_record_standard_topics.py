"""geotruss-sim-run and geotruss-hil-run: their graphs run the state publisher, their recorders
take joint_states and TF, and the HIL bridge writes the CAN log into the run directory."""

from __future__ import annotations

from pathlib import Path

from geotruss_experiments import hil_run, sim_graph
from geotruss_recording.config import STANDARD_TOPICS
from geotruss_sim.scenarios import get_scenario


def test_sim_run_graph_records_the_standard_topics(tmp_path: Path) -> None:
    graph = sim_graph.build_graph(get_scenario("source", 0.10), "pg", tmp_path / "run.mcap", 0.0)
    nodes = {n.name: n for n in graph.nodes}
    assert nodes["truss_state_publisher"].executable == "geotruss-state-publisher"
    assert set(STANDARD_TOPICS) <= set(nodes["recorder"].parameters["topics"])


def test_hil_run_graph_records_the_standard_topics_and_logs_can(tmp_path: Path) -> None:
    mcap = tmp_path / "hil" / "run.mcap"
    graph = hil_run.build_graph(
        get_scenario("source", 0.10), "pg", mcap, tmp_path / "hil" / "stats.json", "ch"
    )
    nodes = {n.name: n for n in graph.nodes}
    assert "truss_state_publisher" in nodes
    assert set(STANDARD_TOPICS) <= set(nodes["recorder"].parameters["topics"])
    assert nodes["recorder"].parameters["output"] == str(mcap)
    assert nodes["hw_bridge"].parameters["can_log"] == str(mcap.parent / "can.log")
