"""``geotruss-hil-run``: one step traversal along the CAN path (hardware-in-the-loop).

    geotruss-hil-run --height H [--scenario NAME] [--controller pg|ps|rf] [--json FILE]
                     [--timeout S] [--plan-timeout S] [--out DIR] [--duration S]

controller -> ``/actuator_command`` -> hardware bridge -> set-point frames on a virtual CAN bus ->
25 emulated modules stepping a MuJoCo :class:`~geotruss_sim.sim.TrussSim` of the scenario ->
feedback frames -> bridge -> ``/truss_state`` -> controller.

1. Starts the ``robot`` graph of ``geotruss_bringup/config/graphs.yaml`` (planner, controller,
   hw_bridge, recorder; wall-clock time, no ``/clock``) as separate processes, with the
   hw_bridge run as ``geotruss-hil-bridge-node`` (:mod:`geotruss_experiments.hil_node`:
   ``emulate: true`` on a ``virtual`` channel of its own, physics = the scenario's TrussSim).
   Domain id, logs and supervision as in ``geotruss-sim-run``
   (its :class:`~geotruss_experiments.sim_graph.LogFileSupervisor`).
2. Requests the plan over ``/plan_step`` and watches the run with
   :func:`geotruss_experiments.climb_watch.drive` (``/sim/truth`` of the HIL node, which starts
   once the robot is placed at the plan's start pose and settled, like the sim node's).
3. Judges it with :func:`geotruss_experiments.run_evaluation.evaluate` (the same
   :func:`geotruss_recording.verdict.evaluate_run` pass rule and JSON fields as
   ``geotruss-sim-run``), on the recorded ``/sim/truth``, and adds ``can``: frames on the bus by
   kind, measured bus load, bridge / emulator counters and fault events (from the HIL node's
   statistics file).  /sim/truth is stamped with sim time: the real-time factor is sim time
   over wall time.
4. The run directory holds the bag (``metadata.yaml`` + ``run.mcap``, with ``joint_states`` and
   ``/tf``), ``can.log`` (every CAN frame of the run, candump ``-L`` format: ``canplayer -I``,
   ``can.LogReader``), ``can_stats.json``, ``result.json`` and ``logs/``.
5. Beside the verdict, ``state_estimation``: the bridge's estimate scored against the sim's
   truth over the whole run (:mod:`geotruss_experiments.hil_scoring`): contact-flag and surface
   agreement, largest pose error, largest wheel-load error, estimator update time.

The controller sees only the bridge's ``/truss_state``: the measured shape and the state
estimator's pose, contacts and loads, from sensor-model feedback (see
:mod:`geotruss_experiments.hil_node`).  The sim's truth goes only to the verdict and the scorer.

``--duration S`` stops the run S wall seconds after it started (smoke tests); the verdict is
then normally a fail ("did not reach the top") and ``stop_reason`` says why it stopped.

Exit codes: 0 passed, 1 failed, 2 bad input.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import sys
import uuid
from pathlib import Path
from typing import Any

from geotruss_bringup import graph_table
from geotruss_core import ros_environment as rosenv
from geotruss_experiments import climb_watch, run_evaluation, sim_graph, sim_run
from geotruss_recording.config import STANDARD_TOPICS
from geotruss_sim.errors import ScenarioError
from geotruss_sim.scenarios import Scenario, get_scenario

PROG = "geotruss-hil-run"
GRAPH = "robot"
HIL_EXECUTABLE = "geotruss-hil-bridge-node"
GRAPH_NODES = ("recorder", "hw_bridge", "planner", "controller")
TRUTH_TOPIC = "/sim/truth"
CAN_LOG_NAME = "can.log"
RECORDED_TOPICS = [
    "truss_state:geotruss_msgs/msg/TrussState",
    "sim/truth:geotruss_msgs/msg/TrussState",
    "actuator_command:geotruss_msgs/msg/ActuatorCommand",
    "controller_status:geotruss_msgs/msg/ControllerStatus",
    "step_plan:geotruss_msgs/msg/StepPlan",
    "sim/diagnostics:std_msgs/msg/Float64MultiArray",
    "diagnostics:diagnostic_msgs/msg/DiagnosticArray",
    *STANDARD_TOPICS,
]


def log(msg: str) -> None:
    print(f"[{PROG}] {msg}", file=sys.stderr, flush=True)


def sim_settle_s() -> float:
    """The sim node's ``settle_s`` (geotruss_sim/config/sim.yaml), so both paths settle alike."""
    from geotruss_sim.sim_params import SCHEMA

    d = graph_table.package_config_dir("geotruss_sim")
    if d is None or not (d / "sim.yaml").is_file():
        return float(SCHEMA.defaults()["settle_s"])
    return float(SCHEMA.load(d / "sim.yaml")["settle_s"])


def build_graph(
    scenario: Scenario,
    controller: str,
    mcap: Path,
    stats: Path,
    channel: str,
    graph_file: Path | None = None,
) -> graph_table.Graph:
    """The ``robot`` graph with the hw_bridge replaced by the HIL bridge, and this run's
    parameters on each node."""
    gf = graph_file or graph_table.default_graph_file()
    graphs = graph_table.load_graphs(gf)
    if GRAPH not in graphs:
        raise graph_table.GraphError(f"{gf}: no '{GRAPH}' graph")
    graph = graphs[GRAPH]
    names = {n.name for n in graph.nodes}
    missing = [n for n in GRAPH_NODES if n not in names]
    if missing:
        raise graph_table.GraphError(f"{gf}: graph '{GRAPH}' lacks node(s) {missing}")
    for spec in graph.nodes:
        p = spec.parameters
        if spec.name == "hw_bridge":
            spec.executable = HIL_EXECUTABLE
            spec.command = None
            spec.args = [
                "--scenario",
                scenario.name,
                "--height",
                repr(float(scenario.height)),
                "--settle-s",
                repr(sim_settle_s()),
                "--stats",
                str(stats),
            ]
            p.update(
                {
                    "interface": "virtual",
                    "channel": channel,
                    "emulate": True,
                    "physics": "",
                    "autostart": True,
                    # every frame on the virtual bus, candump -L format, in the run directory
                    "can_log": str(mcap.parent / CAN_LOG_NAME),
                }
            )
            spec.env = {**spec.env, "MUJOCO_GL": "egl"}
        elif spec.name == "controller":
            p["controller"] = controller
        elif spec.name == "planner":
            p["step_distance"] = float(scenario.wall_x)
        elif spec.name == "recorder":
            p.update(
                {
                    "output": str(mcap),
                    "topics": RECORDED_TOPICS,
                    "publish_markers": False,
                    "step_height": float(scenario.height),
                    "scenario": scenario.name,
                    "run_label": f"{PROG} {scenario.name} {controller}",
                }
            )
    return graph


def can_summary(stats_file: Path) -> dict[str, Any]:
    """The HIL node's CAN statistics (:mod:`geotruss_experiments.hil_node`), or why they are
    missing."""
    if not stats_file.is_file():
        return {"error": f"no CAN statistics at {stats_file}"}
    try:
        st: dict[str, Any] = json.loads(stats_file.read_text())
    except (OSError, ValueError) as err:
        return {"error": f"{stats_file}: {err}"}
    latched = [e for e in st.get("fault_events", []) if e.get("latched")]
    errors = [e for e in st.get("fault_events", []) if e.get("severity") in ("ERROR", "FATAL")]
    st["faults"] = {
        "latched": len(latched),
        "errors": len(errors),
        "by_code": st.get("fault_event_counts", {}),
        "first_latched": latched[0]["text"] if latched else None,
    }
    return st


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog=PROG,
        description="Plan a step and climb it along the CAN path: controller -> "
        "hardware bridge -> virtual CAN -> emulated modules backed by MuJoCo (exit 0 pass, "
        "1 fail, 2 bad input).",
    )
    ap.add_argument("--height", type=float, required=True, help="step height H [m]")
    ap.add_argument("--scenario", default=None, help="scenario in geotruss_sim scenarios.yaml")
    ap.add_argument("--controller", choices=sim_run.CONTROLLERS, default="pg")
    ap.add_argument("--json", type=Path, default=None, help="write the result JSON here")
    ap.add_argument("--timeout", type=float, default=1800.0, help="wall-time limit [s]")
    ap.add_argument("--plan-timeout", type=float, default=600.0, help="wall time for planning")
    ap.add_argument("--out", type=Path, default=None, help="run directory (MCAP, logs)")
    ap.add_argument(
        "--duration",
        type=float,
        default=0.0,
        help="stop this many wall seconds after the start (0 = run to a verdict)",
    )
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    try:
        scenario = get_scenario(args.scenario, args.height)
        if not (args.timeout > 0 and args.plan_timeout > 0 and args.duration >= 0):
            raise ScenarioError("--timeout and --plan-timeout must be > 0, --duration >= 0")
    except ScenarioError as err:
        log(f"error: {err}")
        return sim_run.EXIT_BAD_INPUT
    stamp = _dt.datetime.now(_dt.UTC).strftime("%Y%m%dT%H%M%SZ")
    out_dir = (
        args.out or Path("runs") / f"hil_{scenario.name}_{args.controller}_{stamp}"
    ).resolve()
    mcap, stats = out_dir / "run.mcap", out_dir / "can_stats.json"
    out_dir.mkdir(parents=True, exist_ok=True)
    stats.unlink(missing_ok=True)
    channel = f"hil-{uuid.uuid4().hex[:12]}"
    log(
        f"scenario '{scenario.name}' (H={scenario.height:.3f} m), controller {args.controller}, "
        f"CAN path on virtual channel {channel}; run directory {out_dir}"
    )
    try:
        graph = build_graph(scenario, args.controller, mcap, stats, channel)
    except graph_table.GraphError as err:
        log(f"error: {err}")
        return sim_run.EXIT_BAD_INPUT
    # A plain step (not in the scenario file) reaches the HIL node by height only.
    from geotruss_sim.scenarios import DEFAULT_SCENARIO_FILE, load_scenarios

    if scenario.name not in load_scenarios(DEFAULT_SCENARIO_FILE):
        hw = next(n for n in graph.nodes if n.name == "hw_bridge")
        hw.args = hw.args[2:]
    wall_timeout = args.timeout
    with rosenv.reserve_domain_id() as domain_id:
        rosenv.apply(domain_id=domain_id)
        try:
            nodes = graph_table.resolve_graph(graph, None, rosenv.ros_env(domain_id=domain_id))
        except graph_table.GraphError as err:
            log(f"error: {err}")
            return sim_run.EXIT_BAD_INPUT
        log(
            f"starting graph '{GRAPH}' (hw_bridge = {HIL_EXECUTABLE}) on ROS_DOMAIN_ID="
            f"{domain_id} (discovery LOCALHOST); logs in {out_dir / 'logs'}"
        )
        sup = sim_graph.LogFileSupervisor(graph, nodes, out_dir / "logs")
        live = climb_watch.LiveRun()
        scen = scenario
        if args.duration > 0:
            # the run stops on the scenario's time limit: robot time = wall time here
            scen = scenario.with_(timeout_s=float(args.duration))
        try:
            if sup.start():
                climb_watch.drive(
                    scen,
                    sup,
                    live,
                    wall_timeout=wall_timeout,
                    plan_timeout=args.plan_timeout,
                    graph_nodes=GRAPH_NODES,
                    truth_topic=TRUTH_TOPIC,
                )
            else:
                live.stop_reason = f"node {sup.died} could not start"
        except KeyboardInterrupt:
            live.stop_reason = "interrupted (Ctrl-C)"
        finally:
            log(f"stopping the graph ({live.stop_reason})")
            sup.stop()
    result = run_evaluation.evaluate(scenario, args.controller, live, mcap, truth_topic=TRUTH_TOPIC)
    result["path"] = (
        "controller -> /actuator_command -> hw_bridge -> virtual CAN -> 25 emulated "
        "modules -> MuJoCo TrussSim; feedback through the sensor model (noise, bias, "
        "quantisation, 1 period latency); the controller's state: member lengths/rates/"
        "forces and wheel speeds from CAN feedback, pose (odom), wheel contacts, surfaces, "
        "loads and phase from the bridge's state estimator; sim truth only to the verdict "
        "and the estimator's score"
    )
    result["clock"] = (
        "ROS graph on the wall clock; emulated modules and physics stepped in "
        "lockstep with the bridge's 50 Hz wall-clock cycle (real time at best); "
        "verdict times are sim (robot) time; RTF = sim time / wall time"
    )
    result["can"] = can_summary(stats)
    result["state_estimation"] = result["can"].pop("state_estimation", None)
    if args.duration > 0:
        result["duration_limit_s"] = args.duration
    text = json.dumps(sim_run._clean(result), indent=2, allow_nan=False)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(text + "\n")
    (out_dir / "result.json").write_text(text + "\n")
    can = result["can"]
    verdict = "PASS" if result["passed"] else "FAIL"
    print(
        f"{verdict}: {scenario.name} H={scenario.height:.3f} m, controller {args.controller}, "
        f"CAN path: {result['reason']}"
    )
    fmt = sim_run._fmt
    print(
        f"  time to traverse {fmt(result['time_to_traverse_s'], 's')}, RTF "
        f"{fmt(result['real_time_factor'])}, peak member force "
        f"{fmt(result['peak_member_force_N'], 'N')}, E_perp/E {fmt(result['E_perp_over_E'])}"
    )
    if "error" not in can:
        print(
            f"  CAN: {can.get('frames_total')} frames ({fmt(can.get('frames_per_s'))}/s of "
            f"wall time), bus load per robot second "
            f"{fmt(100 * (can.get('bus_load_robot_time') or math.nan))} % (worst-case stuffing "
            f"{fmt(100 * (can.get('bus_load_robot_time_worst_case_stuffing') or math.nan))} "
            f"%), faults {can['faults']}"
        )
    else:
        print(f"  CAN: {can['error']}")
    est = result["state_estimation"] or {}
    sc = est.get("score") or {}
    if sc:
        print(
            f"  state estimate vs sim truth: contact flags agree "
            f"{100 * est['contact_agreement_all']:.2f} % of {sc['cycles']} cycles (target "
            f"{100 * est['contact_target']:g} %), surfaces {100 * sc['surface_agreement']:.2f} %, "
            f"largest pose error {fmt(1e3 * sc['max_position_error'])} mm / "
            f"{fmt(math.degrees(sc['max_angle_error']))} deg, largest wheel-load error "
            f"{fmt(sc['max_normal_force_error'], 'N')}"
        )
    else:
        print("  state estimate: not scored (no estimate while the robot was placed)")
    print(f"  recording: {mcap}")
    print(f"  CAN log: {out_dir / CAN_LOG_NAME}")
    if args.json is not None:
        print(f"  result: {args.json}")
    return sim_run.EXIT_PASS if result["passed"] else sim_run.EXIT_FAIL


if __name__ == "__main__":
    raise SystemExit(main())
