"""Judging a recorded climb: the verdict, the execution checks and the metrics of the run's JSON.

:func:`evaluate` applies the pass rule (:func:`geotruss_recording.verdict.evaluate_run`) to the
recorded, noise-free state from the moment the robot was placed, adds the execution checks and
the plan against the execution (:mod:`geotruss_recording.execution`), the controller's QP times
and E_perp/E (:mod:`geotruss_recording.analyze`), saturation per plan phase and the sim's
member stalls.  :func:`render` replays the recorded states into a MuJoCo animation.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from geotruss_core.truss.contact import PHASE_NAMES, ContactPhase
from geotruss_experiments.climb_watch import LiveRun, truth_topic_of
from geotruss_sim.errors import SimError
from geotruss_sim.scenarios import Scenario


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
        # the controller's ExecuteStep answer (its own verdict; the pass rule is the recording's)
        "execute_step": {
            "accepted": live.goal_accepted,
            "outcome": live.execute_outcome,
            "message": live.execute_message,
            **live.execute_result,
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


def render(scenario: Scenario, mcap: Path, path: Path, t_start: float, fps: float) -> str:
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
