"""The ``sim`` graph of a sim-in-the-loop run and the supervisor of its node processes.

:func:`build_graph` puts this run's parameters on the ``sim`` graph of
``geotruss_bringup/config/graphs.yaml`` (planner, controller, sim bridge, recorder);
:class:`LogFileSupervisor` starts its nodes as separate processes with each node's output in
``logs/<node>.log``.  :func:`log` is the runner's stderr line (``geotruss-sim-run`` and
``geotruss-hil-run`` share it).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

from geotruss_bringup import graph_table, process_supervisor
from geotruss_core.param_schema import ParamError
from geotruss_planner.planner_params import SCHEMA as PLANNER_SCHEMA
from geotruss_recording.config import STANDARD_TOPICS
from geotruss_sim.scenarios import DEFAULT_SCENARIO_FILE, Scenario, load_scenarios

PROG = "geotruss-sim-run"
GRAPH_NODES = ("recorder", "sim", "planner", "controller")


def log(msg: str) -> None:
    print(f"[{PROG}] {msg}", file=sys.stderr, flush=True)


class LogFileSupervisor(process_supervisor.Supervisor):
    """The launcher's supervisor with each node's output sent to ``logs/<node>.log``."""

    def __init__(self, graph: graph_table.Graph, nodes: list[graph_table.ResolvedNode], logs: Path):
        super().__init__(graph, nodes)
        self.logs = logs
        self._files: list[Any] = []

    def start(self) -> bool:
        self.logs.mkdir(parents=True, exist_ok=True)
        for rn in self.nodes:
            f = open(self.logs / f"{rn.spec.name}.log", "wb")  # noqa: SIM115 - closed in stop()
            self._files.append(f)
            try:
                proc = subprocess.Popen(
                    rn.argv,
                    env=rn.env,
                    start_new_session=True,
                    stdout=f,
                    stderr=subprocess.STDOUT,
                    preexec_fn=process_supervisor.set_parent_death_signal,
                )
            except OSError as exc:
                log(f"node '{rn.spec.name}' could not start: {exc}")
                self.died = (rn.spec.name, -1)
                return False
            self.procs[rn.spec.name] = proc
        return True

    def dead(self) -> tuple[str, int] | None:
        for name, proc in self.procs.items():
            code = proc.poll()
            if code is not None:
                return name, code
        return None

    def stop(self) -> None:
        try:
            super().stop()
        finally:
            for f in self._files:
                f.close()


def build_graph(
    scenario: Scenario,
    controller: str,
    mcap: Path,
    rtf: float,
    graph_file: Path | None = None,
    pipelined: bool = True,
    support_distance: float | None = None,
) -> graph_table.Graph:
    """The ``sim`` graph with this run's parameters on each node (``support_distance`` [m]: the
    planner's, None for its configured one)."""
    gf = graph_file or graph_table.default_graph_file()
    graphs = graph_table.load_graphs(gf)
    if "sim" not in graphs:
        raise graph_table.GraphError(f"{gf}: no 'sim' graph")
    graph = graphs["sim"]
    names = {n.name for n in graph.nodes}
    missing = [n for n in GRAPH_NODES if n not in names]
    if missing:
        raise graph_table.GraphError(f"{gf}: graph 'sim' lacks node(s) {missing}")
    in_file = scenario.name in load_scenarios(DEFAULT_SCENARIO_FILE)
    for spec in graph.nodes:
        p = spec.parameters
        if spec.name == "sim":
            p.update(
                {
                    "scenario": scenario.name if in_file else "source",
                    "height": 0.0 if in_file else float(scenario.height),
                    "member_force_limit": float(scenario.member_force_limit),
                    "wait_for_plan": True,
                    "lockstep": True,
                    "pipelined": bool(pipelined),
                    "real_time_factor": float(rtf),
                }
            )
        elif spec.name == "controller":
            p["controller"] = controller
        elif spec.name == "planner":
            p["step_distance"] = float(scenario.wall_x)
            # the planner needs no sim time: on it, it would take every /clock message (50 Hz of
            # sim time, i.e. hundreds per wall second) through its executor for nothing
            p["use_sim_time"] = False
            if support_distance is not None:
                try:
                    p["support_distance"] = PLANNER_SCHEMA.check_value(
                        "support_distance", float(support_distance)
                    )
                except ParamError as err:
                    raise graph_table.GraphError(f"--support-distance: {err}") from err
        elif spec.name == "recorder":
            p.update(
                {
                    "output": str(mcap),
                    "topics": [
                        "truss_state:geotruss_msgs/msg/TrussState",
                        "sim/truth:geotruss_msgs/msg/TrussState",
                        "actuator_command:geotruss_msgs/msg/ActuatorCommand",
                        "controller_status:geotruss_msgs/msg/ControllerStatus",
                        "step_plan:geotruss_msgs/msg/StepPlan",
                        "/clock:rosgraph_msgs/msg/Clock",
                        "sim/diagnostics:std_msgs/msg/Float64MultiArray",
                        *STANDARD_TOPICS,
                    ],
                    "publish_markers": False,
                    "step_height": float(scenario.height),
                    "scenario": scenario.name,
                    "run_label": f"geotruss-sim-run {scenario.name} {controller}",
                }
            )
    return graph
