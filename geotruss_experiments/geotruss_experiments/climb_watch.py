"""Watching a running climb: request the plan, execute it, decide when the run is over.

:func:`drive` runs four phases in order, each a small loop over :meth:`_Watch.take_messages`
(sleep, then take every queued truth state and controller status):

1. :func:`_wait_for_graph`: every node up, the plan service and the controller's
   ``execute_step`` action server available;
2. :func:`_request_plan`: the ``plan_step`` call of the scenario;
3. :func:`_wait_for_start`: the sim has placed the robot and the controller has stored the
   plan (it holds: a stored plan never moves the robot); then :func:`_send_goal` sends the
   ``ExecuteStep`` goal for the plan's height and the run starts when the goal is accepted;
4. :func:`_run_to_verdict`: one :func:`_poll` per loop, which checks, in this order, a node
   dying, the wall-time limit, a stall of sim time, the dwell on the top (after the controller
   finished), a tip-over, the time since the controller finished, the scenario's sim-time
   limit, and otherwise records the progress in :class:`LiveRun`.  The goal's feedback
   (phase, progress) is logged, and its result (the controller's verdict: finished, cancelled,
   aborted, with the counts) goes into :class:`LiveRun`; an aborted goal ends the run.  A run
   that stops before the controller finished cancels the goal, so the robot holds.

The dwell on the top is updated in the state callback (:meth:`_Feed.on_state`), so every
sample counts, as in the verdict.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from geotruss_core.truss.contact import PHASE_NAMES, ContactPhase, Surface
from geotruss_experiments.sim_graph import GRAPH_NODES, LogFileSupervisor, log
from geotruss_sim.scenarios import Scenario

PLAN_FINISHED = 5  # ControllerStatus.plan_phase when the plan is done
OUTCOME_NAMES = {0: "finished", 1: "cancelled", 2: "aborted"}  # ExecuteStep.Result.OUTCOME_*
DWELL_MARGIN_S = 0.5  # s of sim time beyond the dwell before stopping a passing run
STATE_QUEUE_DEPTH = 100  # truth states kept between two polls of the driver
AFTER_FINISH_S = 20.0  # s of sim time to wait after the controller finished the plan
STALL_WALL_S = 60.0  # s of wall time without sim-time progress: the run is stuck
PROGRESS_LOG_S = 10.0  # s of wall time between two progress lines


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
    goal_accepted: bool = False
    execute_outcome: str = ""  # ExecuteStep result: finished | cancelled | aborted ("" = none)
    execute_message: str = ""  # the result's message (the controller's verdict in words)
    execute_result: dict[str, Any] = field(default_factory=dict)  # the result's counts
    last_feedback: dict[str, Any] = field(default_factory=dict)
    states: int = 0
    plan_phases: list[dict[str, Any]] = field(default_factory=list)

    @property
    def real_time_factor(self) -> float:
        dw = self.wall_end - self.wall_start
        dt = self.t_end - self.t_start
        return float(dt / dw) if dw > 0 and math.isfinite(dt) else float("nan")


def truth_topic_of(scenario: Scenario) -> str:
    """The noise-free state topic of a sim run, as recorded in the root namespace: /sim/truth
    when the scenario adds noise (the watch subscribes to it relative, so a namespace applies)."""
    return "/sim/truth" if scenario.noise.enabled else "/truss_state"


# --- what the subscriptions delivered -----------------------------------------------------------


@dataclass
class _Feed:
    """The latest truth state and controller status, filled by the subscription callbacks.

    ``last``: (sim time [s], TrussState) of the newest state; ``top_since``: sim time [s] since
    which every state had all four wheels on the top (None: not on the top); ``states``: states
    taken; ``callbacks``: callbacks run (states and statuses)."""

    status: Any = None
    states: int = 0
    top_since: float | None = None
    last: tuple[float, Any] | None = None
    callbacks: int = 0

    def on_state(self, msg: Any) -> None:
        t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        self._take_state(t, msg)
        self._update_dwell(t, msg)

    def on_status(self, msg: Any) -> None:
        self.callbacks += 1
        self.status = msg

    def clock(self) -> float:
        """Sim time [s] of the newest state, -1 before the first."""
        return self.last[0] if self.last is not None else -1.0

    def _take_state(self, t: float, msg: Any) -> None:
        self.states += 1
        self.callbacks += 1
        self.last = (t, msg)

    def _update_dwell(self, t: float, msg: Any) -> None:
        # every sample counts for the dwell, as in the verdict (a 1-sample lift-off interrupts it)
        if all(int(x) == Surface.TOP for x in msg.wheel_surface):
            if self.top_since is None:
                self.top_since = t
        else:
            self.top_since = None


@dataclass
class _Watch:
    """The monitor's ROS node, its plan client and what it has seen so far."""

    rclpy: Any
    node: Any
    client: Any
    execute: Any  # ActionClient for ExecuteStep
    feed: _Feed
    sup: LogFileSupervisor
    live: LiveRun
    t_wall0: float  # monotonic wall time [s] at the start of :func:`drive`
    wall_timeout: float  # s of wall time for the whole run
    goal: Any = None  # the accepted ClientGoalHandle
    result_future: Any = None

    def take_messages(self, dt: float) -> None:
        """Sleep ``dt`` s, then run the callbacks of everything that arrived meanwhile."""
        time.sleep(dt)
        for _ in range(3):  # service response, then the queued messages (see below)
            self.rclpy.spin_once(self.node, timeout_sec=0.0)
        for _ in range(4 * STATE_QUEUE_DEPTH):  # drain: every queued state and status
            n = self.feed.callbacks
            self.rclpy.spin_once(self.node, timeout_sec=0.0)
            if self.feed.callbacks == n:
                break

    def died(self) -> bool:
        d = self.sup.dead()
        if d is not None:
            self.live.died = f"node '{d[0]}' exited with code {d[1]}"
            return True
        return False

    def over_time(self) -> bool:
        return time.monotonic() - self.t_wall0 > self.wall_timeout

    def halted(self, over_time_reason: str) -> str:
        """The stop reason if a node died (its exit) or the wall time ran out
        (``over_time_reason``), else ""."""
        if self.died():
            return self.live.died
        return over_time_reason if self.over_time() else ""


def _open_watch(
    sup: LogFileSupervisor, live: LiveRun, truth_topic: str, wall_timeout: float
) -> _Watch:
    """The monitor node with its two subscriptions and the plan client (starts rclpy)."""
    import rclpy
    from rclpy.action import ActionClient

    from geotruss_msgs.action import ExecuteStep
    from geotruss_msgs.msg import ControllerStatus, TrussState
    from geotruss_msgs.srv import PlanStep

    t_wall0 = time.monotonic()
    rclpy.init(args=None)
    node = rclpy.create_node("sim_run", enable_rosout=False)
    feed = _Feed()
    # deep enough to hold every state between two polls (0.1 s wall at RTF up to ~20)
    node.create_subscription(TrussState, truth_topic.lstrip("/"), feed.on_state, STATE_QUEUE_DEPTH)
    node.create_subscription(ControllerStatus, "controller_status", feed.on_status, 1)
    client = node.create_client(PlanStep, "plan_step")
    execute = ActionClient(node, ExecuteStep, "execute_step")
    return _Watch(rclpy, node, client, execute, feed, sup, live, t_wall0, wall_timeout)


def drive(
    scenario: Scenario,
    sup: LogFileSupervisor,
    live: LiveRun,
    *,
    wall_timeout: float,
    plan_timeout: float,
    graph_nodes: tuple[str, ...] = GRAPH_NODES,
    truth_topic: str = "",
) -> LiveRun:
    """Request the plan, watch the run, decide when it is over (the graph is running).

    The monitor takes the truth states and the latest controller status about every 0.1 s of
    wall time (the state queue holds all states in between; the status is keep-last-1, so DDS
    drops the rest without costing this process any Python work); the verdict is computed
    afterwards from the complete recording.  ``live`` is filled in as the run goes, so an
    interrupted run still reports what happened.  ``graph_nodes``: the node names to wait for;
    ``truth_topic``: the state to watch ("" = :func:`truth_topic_of` the scenario).
    """
    w = _open_watch(sup, live, truth_topic or truth_topic_of(scenario), wall_timeout)
    try:
        if (
            _wait_for_graph(w, graph_nodes)
            and _request_plan(w, scenario, plan_timeout)
            and _wait_for_start(w)
            and _send_goal(w, scenario)
        ):
            _run_to_verdict(w, scenario)
            _close_live(w)
        return live
    except KeyboardInterrupt:
        live.stop_reason = "interrupted (Ctrl-C)"
        return live
    finally:
        _cancel_goal(w)
        w.execute.destroy()
        w.node.destroy_node()
        w.rclpy.try_shutdown()


# --- phases 1-3: up to the start ----------------------------------------------------------------


def _wait_for_graph(w: _Watch, graph_nodes: tuple[str, ...]) -> bool:
    """Wait until every node is up and the plan service is available (False: stopped)."""
    log(f"waiting for the graph ({', '.join(graph_nodes)}) ...")
    while True:
        reason = w.halted("wall-time limit before the graph came up")
        if reason:
            w.live.stop_reason = reason
            return False
        if (
            w.client.service_is_ready()
            and w.execute.server_is_ready()
            and set(graph_nodes) <= set(w.node.get_node_names())
        ):
            return True
        w.take_messages(0.2)


def _plan_request(scenario: Scenario) -> Any:
    """The scenario's /plan_step request (the planner keeps its own friction)."""
    from geotruss_msgs.srv import PlanStep

    req = PlanStep.Request()
    req.target_height = float(scenario.height)
    req.source_height = float(scenario.plan.source_height)
    req.compare_full = bool(scenario.plan.compare_full)
    req.recompute_policy = scenario.plan.recompute_policy
    req.member_force_limit = float(scenario.member_force_limit)
    req.friction = 0.0
    return req


def _request_plan(w: _Watch, scenario: Scenario, plan_timeout: float) -> bool:
    """Call /plan_step and wait for the answer (False: no plan, or stopped)."""
    req = _plan_request(scenario)
    log(
        f"requesting the plan: H={req.target_height:.3f} m, source "
        f"{req.source_height or 'default'}, policy {req.recompute_policy or 'auto'}, "
        f"F_max {req.member_force_limit:.0f} N"
    )
    t_req = time.monotonic()
    fut = w.client.call_async(req)
    no_plan = f"no plan within {plan_timeout:.0f} s"
    while not fut.done():
        reason = w.halted(no_plan) or (no_plan if time.monotonic() - t_req > plan_timeout else "")
        if reason:
            w.live.stop_reason = reason
            return False
        w.take_messages(0.1)
    resp = fut.result()
    w.live.plan_wall_s = time.monotonic() - t_req
    _take_plan_answer(w.live, resp)
    if not resp.success:
        w.live.stop_reason = f"planning failed: {resp.message}"
        return False
    log(f"plan ready in {w.live.plan_wall_s:.1f} s: {resp.message}")
    return True


def _take_plan_answer(live: LiveRun, resp: Any) -> None:
    """The planner's answer into ``live``: success, message and the phases' methods."""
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


def _wait_for_start(w: _Watch) -> bool:
    """Wait until the controller has stored the plan, on a state newer than the plan (False:
    stopped).  The controller holds meanwhile: the plan waits for the goal."""
    t_clock_plan = w.feed.clock()
    while True:
        reason = w.halted("wall-time limit before the controller stored the plan")
        if reason:
            w.live.stop_reason = reason
            return False
        if _plan_stored(w.feed.status) and w.feed.clock() > t_clock_plan:
            return True
        w.take_messages(0.05)


def _plan_stored(status: Any) -> bool:
    """The controller holds with a plan stored and fresh state (FAULT_NONE: no plan is
    FAULT_NO_PLAN, a rejected one FAULT_BAD_PLAN, stale state FAULT_STALE_STATE)."""
    return status is not None and int(status.fault_code) == 0


def _send_goal(w: _Watch, scenario: Scenario) -> bool:
    """Send the ExecuteStep goal for the scenario's height; the run starts when it is accepted
    (False: refused or stopped).  Sets the run's start times."""
    from geotruss_msgs.action import ExecuteStep

    log(f"sending the ExecuteStep goal (H = {scenario.height:.3f} m)")
    fut = w.execute.send_goal_async(
        ExecuteStep.Goal(target_height=float(scenario.height)), feedback_callback=_feedback(w)
    )
    while not fut.done():
        reason = w.halted("wall-time limit before the goal was answered")
        if reason:
            w.live.stop_reason = reason
            return False
        w.take_messages(0.02)
    goal = fut.result()
    if not goal.accepted:
        w.live.stop_reason = "the controller rejected the ExecuteStep goal"
        return False
    w.goal, w.result_future = goal, goal.get_result_async()
    w.live.goal_accepted = True
    w.live.t_start = w.feed.clock()  # the newest state's time
    w.live.wall_start = time.monotonic()
    log(f"goal accepted: run started at sim t={w.live.t_start:.2f} s")
    return True


def _feedback(w: _Watch) -> Any:
    def on_feedback(msg: Any) -> None:
        fb = msg.feedback
        w.live.last_feedback = {
            "plan_phase": int(fb.plan_phase),
            "progress": float(fb.progress),
            "contact_phase": int(fb.contact_phase),
            "elapsed_s": float(fb.elapsed_s),
            "fault_code": int(fb.fault_code),
            "note": str(fb.note),
        }

    return on_feedback


def _take_result(w: _Watch) -> None:
    """The goal's result into ``live`` once it has arrived."""
    if w.result_future is None or not w.result_future.done() or w.live.execute_outcome:
        return
    res = w.result_future.result().result
    w.live.execute_outcome = OUTCOME_NAMES.get(int(res.outcome), str(int(res.outcome)))
    w.live.execute_message = str(res.message)
    w.live.execute_result = {
        "success": bool(res.success),
        "plan_phase": int(res.plan_phase),
        "progress": float(res.progress),
        "duration_s": float(res.duration_s),
        "cycles": int(res.cycles),
        "stopped_cycles": int(res.stopped_cycles),
        "qp_failures": int(res.qp_failures),
        "max_slack_norm": float(res.max_slack_norm),
        "saturated_cycles": int(res.saturated_cycles),
    }
    log(f"ExecuteStep result: {w.live.execute_message}")


def _cancel_goal(w: _Watch) -> None:
    """Cancel a goal still executing (the run stopped before the controller finished), so the
    robot holds; waits briefly for the result."""
    if w.goal is None or w.live.execute_outcome:
        return
    try:
        w.goal.cancel_goal_async()
        end = time.monotonic() + 2.0
        while time.monotonic() < end and not w.result_future.done():
            w.rclpy.spin_once(w.node, timeout_sec=0.05)
        _take_result(w)
    except Exception as err:  # noqa: BLE001 - the graph may already be going down
        log(f"cancelling the goal: {err}")


# --- phase 4: run to a verdict ------------------------------------------------------------------


@dataclass
class _Progress:
    """The run loop's own bookkeeping (monotonic wall and sim times [s])."""

    last_clock: float  # newest sim time seen
    last_progress_wall: float  # wall time when the sim time last advanced
    next_log: float  # wall time of the next progress line
    finished_at: float | None = None  # sim time at which the controller finished the plan


def _run_to_verdict(w: _Watch, scenario: Scenario) -> None:
    """Poll until a stop reason appears; it goes to ``live.stop_reason``."""
    progress = _Progress(
        last_progress_wall=time.monotonic(),
        last_clock=w.feed.clock(),
        next_log=time.monotonic() + PROGRESS_LOG_S,
    )
    while True:
        w.take_messages(0.1)
        reason = _poll(w, scenario, progress)
        if reason:
            w.live.stop_reason = reason
            return


def _poll(w: _Watch, scenario: Scenario, progress: _Progress) -> str:
    """One look at the run: the stop reason, or "" to go on."""
    reason = w.halted(f"wall-time limit {w.wall_timeout:.0f} s reached")
    if reason:
        return reason
    now = time.monotonic()
    reason = _check_stall(progress, w.feed.clock(), now)
    if reason or w.feed.last is None:
        return reason
    t, msg = w.feed.last
    reason = _check_dwell(w.feed, scenario, progress, t) or _check_tip(msg)
    if reason:
        return reason
    _take_status(w.live, w.feed.status, progress, t)
    _take_result(w)
    if w.live.execute_outcome and w.live.execute_outcome != "finished":
        return f"ExecuteStep {w.live.execute_outcome}: {w.live.execute_message}"
    if w.live.execute_outcome == "finished" and progress.finished_at is None:
        progress.finished_at = t
    w.live.last_contact_phase = int(msg.phase)
    reason = _check_after_finish(progress, t) or _check_sim_time(w.live, scenario, t)
    if reason:
        return reason
    w.live.t_end, w.live.wall_end, w.live.states = t, now, w.feed.states
    _log_progress(w.live, progress, t, now, int(msg.phase))
    return ""


def _check_stall(progress: _Progress, clock: float, now: float) -> str:
    """Note sim-time progress; a stop reason once it stood still for STALL_WALL_S of wall time."""
    if clock > progress.last_clock:
        progress.last_clock, progress.last_progress_wall = clock, now
    elif now - progress.last_progress_wall > STALL_WALL_S:
        return f"sim time stood still for {STALL_WALL_S:.0f} s of wall time"
    return ""


def _check_dwell(feed: _Feed, scenario: Scenario, progress: _Progress, t: float) -> str:
    """A stop reason once all four wheels stayed on the top for the dwell (+ margin) and the
    controller has finished (its restoration done)."""
    since = feed.top_since
    if (
        since is not None
        and t - since >= scenario.top_dwell_s + DWELL_MARGIN_S
        and progress.finished_at is not None
    ):
        return f"all four wheels on the top for {t - since:.1f} s, restoration finished"
    return ""


def _check_tip(msg: Any) -> str:
    """A stop reason if the body's roll or pitch in the state is beyond the verdict's limits."""
    nodes = np.array([[p.x, p.y, p.z] for p in msg.nodes])
    tipped, why = _body_tipped(nodes)
    return why if tipped else ""


def _body_tipped(nodes: np.ndarray) -> tuple[bool, str]:
    from geotruss_recording.verdict import VerdictLimits, body_roll_pitch

    lim = VerdictLimits()
    roll, pitch = body_roll_pitch(nodes[None])
    r, p = math.degrees(abs(roll[0])), math.degrees(abs(pitch[0]))
    if r > lim.max_roll_deg or p > lim.max_pitch_deg:
        return True, f"tip-over: roll {r:.0f} deg, pitch {p:.0f} deg"
    return False, ""


def _take_status(live: LiveRun, status: Any, progress: _Progress, t: float) -> None:
    """The controller's latest status into ``live``; notes when it finished the plan."""
    if status is None:
        return
    live.last_plan_phase = int(status.plan_phase)
    live.last_progress = float(status.progress)
    if status.fault_text:
        live.last_fault = str(status.fault_text)
    live.last_note = str(getattr(status, "note", ""))
    if int(status.plan_phase) >= PLAN_FINISHED and progress.finished_at is None:
        progress.finished_at = t


def _check_after_finish(progress: _Progress, t: float) -> str:
    """A stop reason once the controller finished AFTER_FINISH_S of sim time ago."""
    if progress.finished_at is not None and t - progress.finished_at > AFTER_FINISH_S:
        return (
            f"controller finished the plan; {AFTER_FINISH_S:.0f} s later not all wheels on the top"
        )
    return ""


def _check_sim_time(live: LiveRun, scenario: Scenario, t: float) -> str:
    """A stop reason once the run is past the scenario's sim-time limit."""
    if t - live.t_start > scenario.timeout_s:
        return f"sim-time limit {scenario.timeout_s:.0f} s reached"
    return ""


def _log_progress(live: LiveRun, progress: _Progress, t: float, now: float, phase: int) -> None:
    """A progress line every PROGRESS_LOG_S of wall time."""
    if now < progress.next_log:
        return
    el = now - live.wall_start
    log(
        f"sim t={t - live.t_start:6.1f} s  wall {el:6.1f} s  "
        f"RTF {(t - live.t_start) / max(el, 1e-9):4.1f}  phase {_contact_phase_name(phase)}"
        f"  plan phase {live.last_feedback.get('plan_phase', live.last_plan_phase)}"
        f"  progress {live.last_feedback.get('progress', float('nan')):.2f}"
    )
    progress.next_log = now + PROGRESS_LOG_S


def _contact_phase_name(phase: int) -> str:
    return PHASE_NAMES.get(ContactPhase(phase), "unknown") if phase < 5 else "unknown"


def _close_live(w: _Watch) -> None:
    """The run's end times and state count into ``live``."""
    w.live.t_end = w.feed.last[0] if w.feed.last is not None else float("nan")
    w.live.wall_end = time.monotonic()
    w.live.states = w.feed.states
