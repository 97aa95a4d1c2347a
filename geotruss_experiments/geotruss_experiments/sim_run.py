"""``geotruss-sim-run``: one sim-in-the-loop step traversal through the whole ROS graph.

    geotruss-sim-run --height H [--scenario NAME] [--controller pg|ps|rf] [--json FILE]
                     [--render FILE] [--timeout S] [--out DIR] [--real-time-factor X]

1. Starts the ``sim`` graph of ``geotruss_bringup/config/graphs.yaml`` (planner, controller, sim
   bridge, recorder) as separate processes with :mod:`geotruss_bringup.launcher`, on a ROS
   domain id reserved for this run and DDS discovery limited to this machine; each node's
   output goes to ``OUT/logs/<node>.log``.
2. Requests the plan through ``/plan_step`` (height, source height, recompute policy and member
   force limit of the scenario; the planner keeps its own friction: perturbations are not told),
   waits until the sim has put the robot at the plan's start pose and the controller tracks it.
3. Runs until a verdict is reached: all four wheels on the top for the scenario's dwell (+0.5 s)
   with the controller's restoration finished, a tip-over, the controller finished without it,
   the scenario's sim-time limit, ``--timeout``
   of wall time, or a node dying.  Then stops every process (the recorder closes the MCAP).
4. Applies the pass rule (:func:`geotruss_recording.verdict.evaluate_run`) to the recorded,
   noise-free state (``/sim/truth`` when the scenario adds measurement noise, else
   ``/truss_state``) from the moment the robot was placed; QP times and E_perp/E come from the
   recorded ``/controller_status`` (:mod:`geotruss_recording.analyze`).
5. ``--render FILE`` (.mp4 or .gif) replays the recorded states into MuJoCo afterwards and
   writes the side-camera animation (headless EGL), so rendering never slows the run.

Exit codes: 0 passed, 1 failed (the reason is printed and in the JSON), 2 bad input.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from geotruss_bringup import graph_table, process_supervisor
from geotruss_core import ros_environment as rosenv
from geotruss_core.param_schema import ParamError
from geotruss_core.truss.contact import PHASE_NAMES, ContactPhase, Surface
from geotruss_planner.planner_params import SCHEMA as PLANNER_SCHEMA
from geotruss_sim.errors import ScenarioError, SimError
from geotruss_sim.scenarios import DEFAULT_SCENARIO_FILE, Scenario, get_scenario, load_scenarios

PROG = "geotruss-sim-run"
EXIT_PASS, EXIT_FAIL, EXIT_BAD_INPUT = 0, 1, 2
CONTROLLERS = ("pg", "ps", "rf")
PLAN_FINISHED = 5  # ControllerStatus.plan_phase when the plan is done
FAULT_NO_PLAN = 2
DWELL_MARGIN_S = 0.5  # s of sim time beyond the dwell before stopping a passing run
STATE_QUEUE_DEPTH = 100  # truth states kept between two polls of the driver
AFTER_FINISH_S = 20.0  # s of sim time to wait after the controller finished the plan
STALL_WALL_S = 60.0  # s of wall time without sim-time progress: the run is stuck
GRAPH_NODES = ("recorder", "sim", "planner", "controller")


def log(msg: str) -> None:
    print(f"[{PROG}] {msg}", file=sys.stderr, flush=True)


@dataclass
class LiveRun:
    """What the run monitor saw (wall and sim times)."""

    plan_ok: bool = False
    plan_message: str = ""
    plan_wall_s: float = float("nan")
    t_start: float = float("nan")  # sim time at the start pose (first state after the plan)
    t_end: float = float("nan")
    wall_start: float = float("nan")
    wall_end: float = float("nan")
    stop_reason: str = ""
    died: str = ""
    last_plan_phase: int = -1
    last_progress: float = float("nan")
    last_contact_phase: int = 255
    last_fault: str = ""
    last_note: str = ""  # the controller's last hold/wait reason (ControllerStatus.note)
    states: int = 0
    plan_phases: list[dict[str, Any]] = field(default_factory=list)

    @property
    def real_time_factor(self) -> float:
        dw = self.wall_end - self.wall_start
        dt = self.t_end - self.t_start
        return float(dt / dw) if dw > 0 and math.isfinite(dt) else float("nan")


# --- the graph ----------------------------------------------------------------------------------


class _Supervisor(process_supervisor.Supervisor):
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
                        "/truss_state:geotruss_msgs/msg/TrussState",
                        "/sim/truth:geotruss_msgs/msg/TrussState",
                        "/actuator_command:geotruss_msgs/msg/ActuatorCommand",
                        "/controller_status:geotruss_msgs/msg/ControllerStatus",
                        "/step_plan:geotruss_msgs/msg/StepPlan",
                        "/clock:rosgraph_msgs/msg/Clock",
                        "/sim/diagnostics:std_msgs/msg/Float64MultiArray",
                    ],
                    "publish_markers": False,
                    "step_height": float(scenario.height),
                    "scenario": scenario.name,
                    "run_label": f"geotruss-sim-run {scenario.name} {controller}",
                }
            )
    return graph


# --- monitoring ---------------------------------------------------------------------------------


def _body_tipped(nodes: np.ndarray) -> tuple[bool, str]:
    from geotruss_recording.verdict import VerdictLimits, body_roll_pitch

    lim = VerdictLimits()
    roll, pitch = body_roll_pitch(nodes[None])
    r, p = math.degrees(abs(roll[0])), math.degrees(abs(pitch[0]))
    if r > lim.max_roll_deg or p > lim.max_pitch_deg:
        return True, f"tip-over: roll {r:.0f} deg, pitch {p:.0f} deg"
    return False, ""


def drive(
    scenario: Scenario,
    sup: _Supervisor,
    live: LiveRun,
    *,
    wall_timeout: float,
    plan_timeout: float,
    graph_nodes: tuple[str, ...] = GRAPH_NODES,
    truth_topic: str = "",
) -> LiveRun:
    """Request the plan, watch the run, decide when it is over (the graph is running).

    The monitor samples the latest state and status at ~10 Hz (keep-last-1 subscriptions, so
    DDS drops the rest without costing this process any Python work); the verdict is computed
    afterwards from the complete recording.  ``live`` is filled in as the run goes, so an
    interrupted run still reports what happened.  ``graph_nodes``: the node names to wait for;
    ``truth_topic``: the state to watch ("" = :func:`truth_topic_of` the scenario).
    """
    import rclpy

    from geotruss_msgs.msg import ControllerStatus, TrussState
    from geotruss_msgs.srv import PlanStep

    t_wall0 = time.monotonic()
    rclpy.init(args=None)
    node = rclpy.create_node("sim_run", enable_rosout=False)
    st: dict[str, Any] = {"status": None, "n": 0, "top_since": None, "last": None, "cb": 0}
    truth_topic = truth_topic or truth_topic_of(scenario)

    def on_state(msg: Any) -> None:
        # every sample counts for the dwell, as in the verdict (a 1-sample lift-off interrupts it)
        t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        st["n"] += 1
        st["cb"] += 1
        st["last"] = (t, msg)
        if all(int(x) == Surface.TOP for x in msg.wheel_surface):
            if st["top_since"] is None:
                st["top_since"] = t
        else:
            st["top_since"] = None

    def on_status(msg: Any) -> None:
        st["cb"] += 1
        st["status"] = msg

    # deep enough to hold every state between two polls (0.1 s wall at RTF up to ~20)
    node.create_subscription(TrussState, truth_topic, on_state, STATE_QUEUE_DEPTH)
    node.create_subscription(ControllerStatus, "/controller_status", on_status, 1)
    client = node.create_client(PlanStep, "/plan_step")

    def clock() -> float:
        return st["last"][0] if st["last"] is not None else -1.0

    def spin(dt: float) -> None:
        time.sleep(dt)
        for _ in range(3):  # service response, then the queued messages (see below)
            rclpy.spin_once(node, timeout_sec=0.0)
        for _ in range(4 * STATE_QUEUE_DEPTH):  # drain: every queued state and status
            n = st["cb"]
            rclpy.spin_once(node, timeout_sec=0.0)
            if st["cb"] == n:
                break

    def died() -> bool:
        d = sup.dead()
        if d is not None:
            live.died = f"node '{d[0]}' exited with code {d[1]}"
            return True
        return False

    def over_time() -> bool:
        return time.monotonic() - t_wall0 > wall_timeout

    try:
        # 1. every node up, the plan service available
        log(f"waiting for the graph ({', '.join(graph_nodes)}) ...")
        while True:
            if died() or over_time():
                live.stop_reason = live.died or "wall-time limit before the graph came up"
                return live
            if client.service_is_ready() and set(graph_nodes) <= set(node.get_node_names()):
                break
            spin(0.2)
        # 2. the plan
        req = PlanStep.Request()
        req.target_height = float(scenario.height)
        req.source_height = float(scenario.plan.source_height)
        req.compare_full = bool(scenario.plan.compare_full)
        req.recompute_policy = scenario.plan.recompute_policy
        req.member_force_limit = float(scenario.member_force_limit)
        req.friction = 0.0
        log(
            f"requesting the plan: H={req.target_height:.3f} m, source "
            f"{req.source_height or 'default'}, policy {req.recompute_policy or 'auto'}, "
            f"F_max {req.member_force_limit:.0f} N"
        )
        t_req = time.monotonic()
        fut = client.call_async(req)
        while not fut.done():
            if died() or time.monotonic() - t_req > plan_timeout or over_time():
                live.stop_reason = live.died or f"no plan within {plan_timeout:.0f} s"
                return live
            spin(0.1)
        resp = fut.result()
        live.plan_wall_s = time.monotonic() - t_req
        live.plan_ok, live.plan_message = bool(resp.success), str(resp.message)
        live.plan_phases = [
            {
                "name": str(ph.name),
                "method": str(ph.method),
                "reason": str(ph.reason),
                "min_load_multiplier": float(ph.min_load_multiplier),
                "min_stroke_reserve_m": float(ph.min_stroke_reserve),
            }
            for ph in resp.plan.phases
        ]
        if not resp.success:
            live.stop_reason = f"planning failed: {resp.message}"
            return live
        log(f"plan ready in {live.plan_wall_s:.1f} s: {resp.message}")
        # 3. the sim places the robot and the controller takes the plan
        t_clock_plan = clock()
        while True:
            if died() or over_time():
                live.stop_reason = live.died or "wall-time limit before the run started"
                return live
            s = st["status"]
            started = (
                s is not None
                and int(s.fault_code) != FAULT_NO_PLAN
                and int(s.plan_phase) < PLAN_FINISHED
            )
            if started and clock() > t_clock_plan:
                break
            spin(0.05)
        live.t_start = st["last"][0]
        live.wall_start = time.monotonic()
        log(f"run started at sim t={live.t_start:.2f} s")
        # 4. run to a verdict
        last_progress_wall, last_clock = time.monotonic(), clock()
        finished_at: float | None = None
        next_log = time.monotonic() + 10.0
        while True:
            spin(0.1)
            if died():
                live.stop_reason = live.died
                break
            if over_time():
                live.stop_reason = f"wall-time limit {wall_timeout:.0f} s reached"
                break
            now = time.monotonic()
            if clock() > last_clock:
                last_clock, last_progress_wall = clock(), now
            elif now - last_progress_wall > STALL_WALL_S:
                live.stop_reason = f"sim time stood still for {STALL_WALL_S:.0f} s of wall time"
                break
            if st["last"] is None:
                continue
            t, msg = st["last"]
            since = st["top_since"]
            if (
                since is not None
                and t - since >= scenario.top_dwell_s + DWELL_MARGIN_S
                and finished_at is not None
            ):
                live.stop_reason = (
                    f"all four wheels on the top for "
                    f"{t - st['top_since']:.1f} s, restoration finished"
                )
                break
            nodes = np.array([[p.x, p.y, p.z] for p in msg.nodes])
            tipped, why = _body_tipped(nodes)
            if tipped:
                live.stop_reason = why
                break
            s = st["status"]
            if s is not None:
                live.last_plan_phase = int(s.plan_phase)
                live.last_progress = float(s.progress)
                if s.fault_text:
                    live.last_fault = str(s.fault_text)
                live.last_note = str(getattr(s, "note", ""))
                if int(s.plan_phase) >= PLAN_FINISHED and finished_at is None:
                    finished_at = t
            live.last_contact_phase = int(msg.phase)
            if finished_at is not None and t - finished_at > AFTER_FINISH_S:
                live.stop_reason = (
                    f"controller finished the plan; {AFTER_FINISH_S:.0f} s later "
                    "not all wheels on the top"
                )
                break
            if t - live.t_start > scenario.timeout_s:
                live.stop_reason = f"sim-time limit {scenario.timeout_s:.0f} s reached"
                break
            live.t_end, live.wall_end, live.states = t, now, st["n"]
            if now >= next_log:
                el = now - live.wall_start
                log(
                    f"sim t={t - live.t_start:6.1f} s  wall {el:6.1f} s  "
                    f"RTF {(t - live.t_start) / max(el, 1e-9):4.1f}  phase "
                    f"{PHASE_NAMES.get(ContactPhase(int(msg.phase)), 'unknown') if int(msg.phase) < 5 else 'unknown'}"  # noqa: E501
                    f"  plan phase {live.last_plan_phase}"
                )
                next_log = now + 10.0
        live.t_end = st["last"][0] if st["last"] is not None else float("nan")
        live.wall_end = time.monotonic()
        live.states = st["n"]
        return live
    except KeyboardInterrupt:
        live.stop_reason = "interrupted (Ctrl-C)"
        return live
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


# --- evaluation ---------------------------------------------------------------------------------


def _where(live: LiveRun) -> str:
    """Where the run was when it stopped: plan phase and progress, contact phase, fault."""
    from geotruss_core.step_plan import PHASE_ORDER

    k = live.last_plan_phase
    name = PHASE_ORDER[k] if 0 <= k < len(PHASE_ORDER) else ("finished" if k == 5 else "?")
    c = live.last_contact_phase
    contact = PHASE_NAMES[ContactPhase(c)] if 0 <= c < len(ContactPhase) else "unclassified"
    out = f"plan phase {name} at s={live.last_progress:.2f}, contacts: {contact}"
    out += f", controller: {live.last_fault}" if live.last_fault else ""
    return out + (f", sequencer: {live.last_note}" if live.last_note else "")


def _stalls(rec: Any) -> dict[str, Any]:
    """Sim-side limits from the last /sim/diagnostics: members that stalled at their thrust
    limit (force limit saturated while moving) or slipped at the holding limit, for how long."""
    from geotruss_core.truss.geometry import MEMBER_NAMES, WHEEL_NAMES

    msgs = rec.decoded("/sim/diagnostics")
    if not msgs:
        return {}
    d = list(msgs[-1][1].data)
    if len(d) != 50:
        return {"error": f"unexpected /sim/diagnostics layout ({len(d)} values)"}
    stall, hold = d[1:22], d[22:43]
    return {
        "stalled_s": {MEMBER_NAMES[e]: round(v, 2) for e, v in enumerate(stall) if v > 0.0},
        "holding_limit_s": {MEMBER_NAMES[e]: round(v, 2) for e, v in enumerate(hold) if v > 0.0},
        "max_member_step_penetration_m": d[43],
        "bad_command_entries": int(d[44]),
        "wheel_slip_total_m": dict(zip(WHEEL_NAMES, d[45:49], strict=True)),
        "max_contact_penetration_m": d[49],
    }


def _saturation_by_phase(status: Any) -> dict[str, Any]:
    """Fraction of control cycles with a member rate / wheel speed at its bound, per plan phase."""
    from geotruss_core.step_plan import PHASE_ORDER

    out: dict[str, Any] = {}
    if status is None or status.saturated.size == 0:
        return out
    sat = status.saturated
    for k in sorted(set(int(x) for x in status.plan_phase)):
        mask = status.plan_phase == k
        name = PHASE_ORDER[k] if 0 <= k < len(PHASE_ORDER) else ("finished" if k == 5 else str(k))
        members = sat[mask, :21]
        wheels = sat[mask, 21:]
        out[name] = {
            "cycles": int(mask.sum()),
            "member_rate_saturated_frac": float(members.any(axis=1).mean()),
            "wheel_speed_saturated_frac": float(wheels.any(axis=1).mean()),
            "most_saturated_member": int(np.argmax(members.sum(axis=0))) if members.any() else -1,
        }
    return out


def truth_topic_of(scenario: Scenario) -> str:
    """The noise-free state topic of a sim run: /sim/truth when the scenario adds noise."""
    return "/sim/truth" if scenario.noise.enabled else "/truss_state"


def evaluate(
    scenario: Scenario, controller: str, live: LiveRun, mcap: Path, truth_topic: str = ""
) -> dict[str, Any]:
    """The run's JSON (verdict, metrics) from the recording (of ``truth_topic``, "" =
    :func:`truth_topic_of` the scenario)."""
    from geotruss_recording import analyze
    from geotruss_recording.mcap_reader import read_recording
    from geotruss_recording.verdict import VerdictLimits, evaluate_run

    out: dict[str, Any] = {
        "height": scenario.height,
        "scenario": scenario.name,
        "controller": controller,
        "passed": False,
        "reason": "",
        "time_to_traverse_s": None,
        "real_time_factor": live.real_time_factor,
        "peak_member_force_N": None,
        "min_stroke_reserve_m": None,
        "E_perp_over_E": None,
        "qp_solve_ms": {"median": None, "p99": None},
        "mcap": str(mcap),
        "stop_reason": live.stop_reason,
        "plan": {
            "ok": live.plan_ok,
            "message": live.plan_message,
            "wall_s": live.plan_wall_s,
            "phases": live.plan_phases,
        },
        "scenario_definition": scenario.to_dict(),
        "sim_time_s": (live.t_end - live.t_start) if math.isfinite(live.t_end) else None,
        "wall_time_s": (live.wall_end - live.wall_start) if math.isfinite(live.wall_end) else None,
    }
    if not live.plan_ok or not math.isfinite(live.t_start):
        out["reason"] = live.stop_reason or "the run did not start"
        return out
    if not mcap.is_file():
        out["reason"] = f"no recording at {mcap} ({live.stop_reason})"
        return out
    truth = truth_topic or truth_topic_of(scenario)
    rec = read_recording(mcap, topics=[*analyze.ANALYZED_TOPICS, truth, "/sim/diagnostics"])
    data = analyze.extract(rec)
    summary, _ = analyze.summarize(
        data, force_limit=scenario.member_force_limit, top_dwell_s=scenario.top_dwell_s
    )
    states = rec.decoded(truth)
    t = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for _, m in states])
    keep = t >= live.t_start - 1e-9
    msgs = [m for (_, m), k in zip(states, keep, strict=True) if k]
    if not msgs:
        out["reason"] = f"no {truth} samples recorded after the start ({live.stop_reason})"
        return out
    t = t[keep]
    nodes = np.array([[[p.x, p.y, p.z] for p in m.nodes] for m in msgs])
    lengths = np.array([list(m.lengths) for m in msgs])
    forces = np.array([list(m.forces) for m in msgs])
    surf = np.array([list(m.wheel_surface) for m in msgs], dtype=np.int64)
    axle = np.array([list(m.axle_loads) for m in msgs])
    limits = VerdictLimits.from_params(
        scenario.params(), force_limit=scenario.member_force_limit, top_dwell_s=scenario.top_dwell_s
    )
    v = evaluate_run(t, nodes, lengths, forces, surf, limits)
    truth_log = np.array([ns * 1e-9 for (ns, _), k in zip(states, keep, strict=True) if k])
    ex, pve = _execution(rec, data, scenario, live, t, nodes, msgs, truth_log)
    reason = v.reason
    passed = v.passed and bool(ex["passed"])
    if v.passed and not ex["passed"]:
        reason = "; ".join(ex["failures"])
    elif not v.passed and not ex["passed"]:
        reason = f"{reason}; {'; '.join(ex['failures'])}"
    elif passed:
        reason = (
            f"{reason}; restoration finished; sideways slip <= "
            f"{1e3 * ex['max_sideways_slip_per_phase_m']:.2f} mm per wheel per phase"
        )
    if live.died:
        reason = f"{live.died}; {reason}"
    elif not passed:
        reason = f"{reason} (run stopped: {live.stop_reason}; {_where(live)})"
    qp = summary.get("qp_solve_ms") or {}
    out.update(
        {
            "passed": bool(passed and not live.died),
            "reason": reason,
            "time_to_traverse_s": v.time_to_traverse_s,
            "peak_member_force_N": v.peak_member_force_n,
            "peak_force_member": v.peak_force_member,
            "peak_force_time_s": v.peak_force_time_s,
            "min_stroke_reserve_m": v.min_stroke_reserve_m,
            "E_perp_over_E": summary.get("E_perp_over_E"),
            "qp_solve_ms": {"median": qp.get("median"), "p99": qp.get("p99")},
            "verdict": v.to_dict(),
            "verdict_topic": truth,
            "axle_loads_N": {
                "front_peak": float(axle[:, 0].max()),
                "rear_peak": float(axle[:, 1].max()),
                "front_min": float(axle[:, 0].min()),
                "rear_min": float(axle[:, 1].min()),
            },
            "contact_phases": analyze.phase_segments(
                t - t[0], np.array([int(m.phase) for m in msgs])
            ),
            "controller_faults": summary.get("faults"),
            "saturation_by_plan_phase": _saturation_by_phase(data.status),
            "member_stall": _stalls(rec),
            "last_plan_phase": live.last_plan_phase,
            "last_contact_phase": live.last_contact_phase,
            "execution": ex,
            "plan_vs_executed": pve,
            "force_margin_N": float(scenario.member_force_limit - v.peak_member_force_n),
        }
    )
    return out


def _on_truth_clock(
    rec: Any, status_t: np.ndarray, truth_t: np.ndarray, truth_log: np.ndarray
) -> np.ndarray:
    """Controller-status times on the truth states' clock.  In the sim graph both carry sim time;
    along the CAN path the controller stamps wall-clock time and /sim/truth sim time, so the
    status times are mapped through the recording's log times (receive times, one clock)."""
    status = rec.decoded("/controller_status")
    if not status or status_t.size != len(status) or truth_t.size < 2:
        return status_t
    if float(np.median(np.abs(status_t - np.clip(status_t, truth_t[0], truth_t[-1])))) < 1.0:
        return status_t  # already the truth clock
    if truth_log.size != truth_t.size:
        return status_t
    status_log = np.array([ns * 1e-9 for ns, _ in status])
    return np.interp(status_log, truth_log, truth_t)


def _execution(
    rec: Any,
    data: Any,
    scenario: Scenario,
    live: LiveRun,
    t: np.ndarray,
    nodes: np.ndarray,
    msgs: list[Any],
    truth_log: np.ndarray,
) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """The execution checks (slip, penetration, holding limit, restoration) and the plan
    against the execution (geotruss_recording.execution)."""
    from geotruss_recording import analyze, execution

    diag_msgs = rec.decoded("/sim/diagnostics")
    diag = np.array([list(m.data) for _, m in diag_msgs]) if diag_msgs else None
    if diag is not None and diag.ndim != 2:
        diag = None
    ss = data.status
    states = rec.decoded(analyze.STATE_TOPIC)
    stamp0 = (
        states[0][1].header.stamp.sec + 1e-9 * states[0][1].header.stamp.nanosec if states else 0.0
    )
    st = ss.t + stamp0 if ss is not None else np.zeros(0)  # absolute sim time, as t and diag
    st = _on_truth_clock(rec, st, t, truth_log)
    ph = ss.plan_phase if ss is not None else np.zeros(0, dtype=np.int64)
    ex = execution.execution_checks(diag=diag, status_t=st, plan_phase=ph, t_start=live.t_start)
    pve = None
    if data.plan is not None and ss is not None:
        from geotruss_rclpy.msg_conversions import plan_from_msg

        normals = np.array([list(m.wheel_normal_forces) for m in msgs])
        try:
            pve = execution.plan_vs_executed(
                plan_from_msg(data.plan),
                status_t=st,
                plan_phase=ph,
                progress=ss.progress,
                state_t=t,
                state_nodes=nodes,
                state_normals=normals,
                height=scenario.height,
                params=scenario.params(),
            )
        except Exception as err:  # noqa: BLE001 - the comparison must not lose the verdict
            pve = {"error": f"{type(err).__name__}: {err}"}
    return ex, pve


def _render(scenario: Scenario, mcap: Path, path: Path, t_start: float, fps: float) -> str:
    from geotruss_recording.mcap_reader import read_recording
    from geotruss_sim.render import render_states

    topic = "/sim/truth" if scenario.noise.enabled else "/truss_state"
    states = read_recording(mcap, topics=[topic]).decoded(topic)
    t = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for _, m in states])
    keep = t >= t_start - 1e-9
    msgs = [m for (_, m), k in zip(states, keep, strict=True) if k]
    if not msgs:
        raise SimError("no states to render")
    nodes = np.array([[[p.x, p.y, p.z] for p in m.nodes] for m in msgs])
    wheels = np.array([list(m.wheel_speeds) for m in msgs])
    t = t[keep]
    duration = float(t[-1] - t[0])
    speedup = max(1.0, duration / 40.0)  # at most a 40 s animation (~200 frames at 5 fps)
    res = render_states(scenario, t, nodes, path, wheel_speeds=wheels, fps=fps, speedup=speedup)
    return (
        f"{res.path} ({res.frames} frames at {res.fps:g} fps, {speedup:.1f}x speed, "
        f"rendered in {res.seconds:.0f} s)"
    )


# --- command line -------------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog=PROG,
        description="Plan a step, climb it in MuJoCo through the ROS graph, and judge "
        "the run (exit 0 pass, 1 fail, 2 bad input).",
    )
    ap.add_argument("--height", type=float, required=True, help="step height H [m]")
    ap.add_argument(
        "--scenario",
        default=None,
        help="scenario in geotruss_sim/config/scenarios.yaml (default: the first one "
        "of that height, else a plain step)",
    )
    ap.add_argument(
        "--controller",
        choices=CONTROLLERS,
        default="pg",
        help="pg: primitive-guided QP, ps: primitive subspace, rf: reference-free",
    )
    ap.add_argument("--json", type=Path, default=None, help="write the result JSON here")
    ap.add_argument(
        "--render",
        type=Path,
        default=None,
        help="write an animation (.mp4 or .gif) from the fixed side camera",
    )
    ap.add_argument("--timeout", type=float, default=1800.0, help="wall-time limit [s]")
    ap.add_argument("--plan-timeout", type=float, default=600.0, help="wall time for planning [s]")
    ap.add_argument(
        "--out",
        type=Path,
        default=None,
        help="run directory for the MCAP and logs (default runs/sim_<scenario>_...)",
    )
    ap.add_argument(
        "--real-time-factor",
        type=float,
        default=0.0,
        help="cap on sim speed (0 = as fast as the controller keeps up)",
    )
    ap.add_argument("--render-fps", type=float, default=5.0, help="animation frame rate")
    ap.add_argument(
        "--support-distance",
        type=float,
        default=None,
        help="the planner's support distance [m] (default: its configured 0.035; 0.30 m plans "
        "only at 0.015, and the sim rocked off a wheel at 0.017)",
    )
    ap.add_argument(
        "--pipelined",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="the sim steps while the controller computes: one period (20 ms) of actuation "
        "delay, as on the CAN bus, and a higher real-time factor on two cores (default: on; "
        "--no-pipelined answers every state before stepping)",
    )
    return ap


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    try:
        scenario = get_scenario(args.scenario, args.height)
        if not (args.timeout > 0 and args.plan_timeout > 0 and args.real_time_factor >= 0):
            raise ScenarioError("--timeout and --plan-timeout must be > 0, --real-time-factor >= 0")
        if args.render is not None and args.render.suffix.lower() not in (".mp4", ".gif"):
            raise ScenarioError(f"--render {args.render}: use a .mp4 or .gif file name")
    except ScenarioError as err:
        log(f"error: {err}")
        return EXIT_BAD_INPUT
    stamp = _dt.datetime.now(_dt.UTC).strftime("%Y%m%dT%H%M%SZ")
    default_out = Path("runs") / f"sim_{scenario.name}_{args.controller}_{stamp}"
    out_dir = (args.out or default_out).resolve()
    mcap = out_dir / "run.mcap"
    log(
        f"scenario '{scenario.name}' (H={scenario.height:.3f} m), controller {args.controller}; "
        f"run directory {out_dir}"
    )
    try:
        graph = build_graph(
            scenario,
            args.controller,
            mcap,
            args.real_time_factor,
            pipelined=args.pipelined,
            support_distance=args.support_distance,
        )
    except graph_table.GraphError as err:
        log(f"error: {err}")
        return EXIT_BAD_INPUT
    with rosenv.reserve_domain_id() as domain_id:
        rosenv.apply(domain_id=domain_id)
        try:
            nodes = graph_table.resolve_graph(graph, None, rosenv.ros_env(domain_id=domain_id))
        except graph_table.GraphError as err:
            log(f"error: {err}")
            return EXIT_BAD_INPUT
        log(
            f"starting graph 'sim' on ROS_DOMAIN_ID={domain_id} (discovery LOCALHOST); "
            f"logs in {out_dir / 'logs'}"
        )
        sup = _Supervisor(graph, nodes, out_dir / "logs")
        live = LiveRun()
        try:
            if sup.start():
                drive(
                    scenario, sup, live, wall_timeout=args.timeout, plan_timeout=args.plan_timeout
                )
            else:
                live.stop_reason = f"node {sup.died} could not start"
        except KeyboardInterrupt:
            live.stop_reason = "interrupted (Ctrl-C)"
        finally:
            log(f"stopping the graph ({live.stop_reason})")
            sup.stop()
    result = evaluate(scenario, args.controller, live, mcap)
    result["pipelined"] = bool(args.pipelined)  # one period of actuation delay (the default)
    if args.render is not None and math.isfinite(live.t_start) and mcap.is_file():
        try:
            result["render"] = _render(
                scenario, mcap, args.render.resolve(), live.t_start, args.render_fps
            )
        except SimError as err:
            result["render"] = f"failed: {err}"
            log(f"render failed: {err}")
    text = json.dumps(_clean(result), indent=2, allow_nan=False)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(text + "\n")
    (out_dir / "result.json").parent.mkdir(parents=True, exist_ok=True)
    (out_dir / "result.json").write_text(text + "\n")
    verdict = "PASS" if result["passed"] else "FAIL"
    qp = result["qp_solve_ms"]
    print(
        f"{verdict}: {scenario.name} H={scenario.height:.3f} m, controller {args.controller}: "
        f"{result['reason']}"
    )
    print(
        f"  time to traverse {_fmt(result['time_to_traverse_s'], 's')}, RTF "
        f"{_fmt(result['real_time_factor'])}, peak member force "
        f"{_fmt(result['peak_member_force_N'], 'N')}, min stroke reserve "
        f"{_fmt(None if result['min_stroke_reserve_m'] is None else 1e3 * result['min_stroke_reserve_m'], 'mm')}, "  # noqa: E501
        f"E_perp/E {_fmt(result['E_perp_over_E'])}, QP solve median/p99 "
        f"{_fmt(qp['median'])}/{_fmt(qp['p99'], 'ms')}"
    )
    print(f"  recording: {mcap}")
    if "render" in result:
        print(f"  animation: {result['render']}")
    if args.json is not None:
        print(f"  result: {args.json}")
    return EXIT_PASS if result["passed"] else EXIT_FAIL


def _fmt(v: Any, unit: str = "") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    return f"{v:.3g}{(' ' + unit) if unit else ''}"


def _clean(o: Any) -> Any:
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {str(k): _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        return _clean(o.item())
    if isinstance(o, np.ndarray):
        return _clean(o.tolist())
    return o


if __name__ == "__main__":
    raise SystemExit(main())
