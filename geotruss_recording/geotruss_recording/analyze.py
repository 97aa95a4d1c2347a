"""``geotruss-analyze RUN.mcap --out DIR [--json FILE]``: offline analysis of a recorded run.

ROS-free: messages are decoded with ``mcap_ros2`` from the schemas embedded in the file.
Writes ``DIR/summary.txt``, ``DIR/summary.json`` and PNG plots (matplotlib, Agg backend).

What is computed (see ``summary.json``):

- the verdict of :func:`geotruss_recording.verdict.evaluate_run` on ``/truss_state``, with
  the stroke limits of ``TrussParams`` and the force limit of the recorded plan
  (``StepPlan.member_force_limit``; 54 N when no plan was recorded or it holds 0);
- time to traverse, peak member force (and which member, when), axle loads (peak, mean);
- member-length tracking error: ``ControllerStatus.tracking_error`` = ||l - l_ref(s, H)||_inf
  against the plan's reference, as the controller computed it (max, RMS, p95);
- QP setup / solve time statistics from ``ControllerStatus`` (median, p99, mean, max);
- E_perp/E: ``energy_weighted`` = sum_k r_k ||u_k||^2 / sum_k ||u_k||^2, with r_k the status'
  ``e_perp_ratio`` and u_k the member rates of the ``ActuatorCommand`` nearest in time.  As
  r_k = ||u_perp,k||^2 / ||u_k||^2, this is the run's total off-primitive command energy over its
  total command energy (the paper's E_perp/E).  ``simple_mean`` is the plain mean of r_k.  The
  headline ``E_perp_over_E`` is the energy-weighted value (the simple mean when no commands);
- the contact-phase timeline (``TrussState.phase``, the controller's ``plan_phase``).

Time axis: header stamps (sim time under ``use_sim_time``) relative to the first truss state;
topics whose stamps are all zero use the receive (log) time instead.

A truncated file (recorder killed) is analysed up to its last complete chunk, with a warning
saying how many messages and bytes were read.  Missing topics skip their plots, and the summary
says which and why.  Exit codes: 0 analysed (pass or fail; ``--strict``: 1 on fail),
2 bad input (missing file, not an MCAP, unreadable output directory).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from geotruss_core.truss.geometry import DEFAULT_PARAMS, MEMBER_NAMES, WHEEL_NAMES

from .errors import RecordingError
from .markers import PHASE_NAMES
from .mcap_reader import Recording, read_recording
from .verdict import RunVerdict, VerdictLimits, body_roll_pitch, evaluate_run

STATE_TOPIC = "/truss_state"
COMMAND_TOPIC = "/actuator_command"
STATUS_TOPIC = "/controller_status"
PLAN_TOPIC = "/step_plan"
DEFAULT_FORCE_LIMIT = 54.0
ANALYZED_TOPICS = (STATE_TOPIC, COMMAND_TOPIC, STATUS_TOPIC, PLAN_TOPIC)
F = NDArray[np.float64]


def _stamp_s(msg: Any) -> float:
    st = msg.header.stamp
    return float(st.sec) + 1e-9 * float(st.nanosec)


@dataclass(frozen=True)
class TimeBase:
    stamp0: float  # first truss-state stamp [s]
    log0: float  # first truss-state log time [s]

    def times(self, decoded: Sequence[tuple[int, Any]]) -> tuple[F, str]:
        stamps = np.array([_stamp_s(m) for _, m in decoded], dtype=np.float64)
        if stamps.size and np.any(stamps != 0.0):
            return stamps - self.stamp0, "header.stamp"
        logs = np.array([ns * 1e-9 for ns, _ in decoded], dtype=np.float64)
        return logs - self.log0, "log_time"


@dataclass(frozen=True)
class StateSeries:
    t: F
    time_source: str
    nodes: F  # (N, 9, 3)
    lengths: F
    rates: F
    forces: F
    wheel_speeds: F
    wheel_contact: NDArray[np.bool_]
    wheel_surface: NDArray[np.int64]
    wheel_normal_forces: F
    axle_loads: F
    phase: NDArray[np.int64]


@dataclass(frozen=True)
class StatusSeries:
    t: F
    time_source: str
    controller: str
    contact_phase: NDArray[np.int64]
    plan_phase: NDArray[np.int64]
    progress: F
    qp_setup_ms: F
    qp_solve_ms: F
    qp_iterations: NDArray[np.int64]
    slack_norm: F
    e_perp_ratio: F
    tracking_error: F
    saturated: NDArray[np.bool_]
    fault_code: NDArray[np.int64]
    fault_texts: tuple[str, ...]


@dataclass(frozen=True)
class CommandSeries:
    t: F
    time_source: str
    member_rates: F
    wheel_speeds: F
    stop: NDArray[np.bool_]


@dataclass(frozen=True)
class RunData:
    recording: Recording
    state: StateSeries | None
    status: StatusSeries | None
    command: CommandSeries | None
    plan: Any | None
    notes: tuple[str, ...] = field(default_factory=tuple)


def _arr(values: Sequence[Any], dtype: Any = np.float64) -> NDArray[Any]:
    return np.asarray([list(v) for v in values], dtype=dtype)


def extract(rec: Recording) -> RunData:
    """Decode the analysed topics into arrays; topics absent or empty give ``None``."""
    notes: list[str] = []
    states = rec.decoded(STATE_TOPIC)
    if states:
        base = TimeBase(_stamp_s(states[0][1]), states[0][0] * 1e-9)
    else:
        base = TimeBase(0.0, 0.0)
        notes.append(f"no {STATE_TOPIC} messages: verdict, lengths, forces and contacts skipped")
    state = None
    if states:
        msgs = [m for _, m in states]
        t, src = base.times(states)
        state = StateSeries(
            t=t,
            time_source=src,
            nodes=np.array([[[p.x, p.y, p.z] for p in m.nodes] for m in msgs], dtype=np.float64),
            lengths=_arr([m.lengths for m in msgs]),
            rates=_arr([m.rates for m in msgs]),
            forces=_arr([m.forces for m in msgs]),
            wheel_speeds=_arr([m.wheel_speeds for m in msgs]),
            wheel_contact=_arr([m.wheel_contact for m in msgs], bool),
            wheel_surface=_arr([m.wheel_surface for m in msgs], np.int64),
            wheel_normal_forces=_arr([m.wheel_normal_forces for m in msgs]),
            axle_loads=_arr([m.axle_loads for m in msgs]),
            phase=np.array([int(m.phase) for m in msgs], dtype=np.int64),
        )
    status = None
    decoded = rec.decoded(STATUS_TOPIC)
    if decoded:
        msgs = [m for _, m in decoded]
        t, src = base.times(decoded)
        status = StatusSeries(
            t=t,
            time_source=src,
            controller=str(msgs[-1].controller),
            contact_phase=np.array([int(m.contact_phase) for m in msgs], dtype=np.int64),
            plan_phase=np.array([int(m.plan_phase) for m in msgs], dtype=np.int64),
            progress=np.array([m.progress for m in msgs], dtype=np.float64),
            qp_setup_ms=np.array([m.qp_setup_ms for m in msgs], dtype=np.float64),
            qp_solve_ms=np.array([m.qp_solve_ms for m in msgs], dtype=np.float64),
            qp_iterations=np.array([int(m.qp_iterations) for m in msgs], dtype=np.int64),
            slack_norm=np.array([m.slack_norm for m in msgs], dtype=np.float64),
            e_perp_ratio=np.array([m.e_perp_ratio for m in msgs], dtype=np.float64),
            tracking_error=np.array([m.tracking_error for m in msgs], dtype=np.float64),
            saturated=_arr([m.saturated for m in msgs], bool),
            fault_code=np.array([int(m.fault_code) for m in msgs], dtype=np.int64),
            fault_texts=tuple(sorted({str(m.fault_text) for m in msgs if m.fault_text})),
        )
    else:
        notes.append(f"no {STATUS_TOPIC} messages: QP times, E_perp/E, tracking error skipped")
    command = None
    decoded = rec.decoded(COMMAND_TOPIC)
    if decoded:
        msgs = [m for _, m in decoded]
        t, src = base.times(decoded)
        command = CommandSeries(
            t=t,
            time_source=src,
            member_rates=_arr([m.member_rates for m in msgs]),
            wheel_speeds=_arr([m.wheel_speeds for m in msgs]),
            stop=np.array([bool(m.stop) for m in msgs], dtype=bool),
        )
    else:
        notes.append(f"no {COMMAND_TOPIC} messages: command plots skipped")
    plans = rec.decoded(PLAN_TOPIC)
    plan = plans[-1][1] if plans else None
    if plan is None:
        notes.append(f"no {PLAN_TOPIC} message: force limit {DEFAULT_FORCE_LIMIT:g} N assumed")
    return RunData(rec, state, status, command, plan, tuple(notes))


def _stats(x: F) -> dict[str, float] | None:
    x = x[np.isfinite(x)]
    if x.size == 0:
        return None
    return {
        "median": float(np.median(x)),
        "p99": float(np.percentile(x, 99)),
        "mean": float(np.mean(x)),
        "max": float(np.max(x)),
        "n": int(x.size),
    }


def e_perp_summary(status: StatusSeries | None, command: CommandSeries | None) -> dict[str, Any]:
    """E_perp/E, energy-weighted and simple mean (see the module docstring)."""
    if status is None or status.e_perp_ratio.size == 0:
        return {"energy_weighted": None, "simple_mean": None, "cycles": 0, "method": "no status"}
    r = status.e_perp_ratio
    ok = np.isfinite(r)
    simple = float(np.mean(r[ok])) if ok.any() else None
    weighted = None
    method = "simple mean of ControllerStatus.e_perp_ratio (no commands recorded)"
    if command is not None and command.t.size:
        order = np.argsort(command.t)
        ct = command.t[order]
        idx = np.clip(np.searchsorted(ct, status.t), 0, ct.size - 1)
        prev = np.clip(idx - 1, 0, ct.size - 1)
        nearest = np.where(np.abs(ct[prev] - status.t) < np.abs(ct[idx] - status.t), prev, idx)
        energy = np.sum(command.member_rates[order][nearest] ** 2, axis=1)
        w = np.where(ok, energy, 0.0)
        if w.sum() > 0.0:
            weighted = float(np.sum(w * np.where(ok, r, 0.0)) / w.sum())
            method = (
                "sum(e_perp_ratio * |u|^2) / sum(|u|^2), u = member rates of the nearest command"
            )
    return {
        "energy_weighted": weighted,
        "simple_mean": simple,
        "cycles": int(ok.sum()),
        "method": method,
    }


def phase_segments(t: F, phase: NDArray[np.int64]) -> list[dict[str, Any]]:
    """Runs of a constant phase: ``[{phase, name, t_start, t_end}]``."""
    out: list[dict[str, Any]] = []
    if t.size == 0:
        return out
    cuts = np.flatnonzero(np.diff(phase) != 0) + 1
    starts = np.concatenate(([0], cuts))
    ends = np.concatenate((cuts - 1, [t.size - 1]))
    for a, b in zip(starts, ends, strict=True):
        p = int(phase[a])
        out.append(
            {
                "phase": p,
                "name": PHASE_NAMES.get(p, str(p)),
                "t_start": float(t[a]),
                "t_end": float(t[b]),
            }
        )
    return out


def _force_limit(plan: Any | None, override: float | None) -> tuple[float, str]:
    if override is not None:
        return float(override), "--force-limit"
    if plan is not None:
        v = float(getattr(plan, "member_force_limit", 0.0))
        if math.isfinite(v) and v > 0.0:
            return v, "StepPlan.member_force_limit"
    return DEFAULT_FORCE_LIMIT, "default (no plan recorded)"


def _finite_or_none(v: float | None) -> float | None:
    return None if v is None or not math.isfinite(v) else float(v)


def summarize(
    data: RunData, *, force_limit: float | None = None, top_dwell_s: float = 3.0
) -> tuple[dict[str, Any], RunVerdict | None]:
    """The ``summary.json`` content and the verdict (None when no truss state was recorded)."""
    rec = data.recording
    rep = rec.report
    limit, limit_src = _force_limit(data.plan, force_limit)
    limits = VerdictLimits.from_params(DEFAULT_PARAMS, force_limit=limit, top_dwell_s=top_dwell_s)
    verdict = None
    s: dict[str, Any] = {
        "file": str(rep.path),
        "read": {
            "complete": rep.complete,
            "messages_read": rep.messages_read,
            "bytes_read": rep.bytes_read,
            "file_bytes": rep.file_bytes,
            "percent_read": round(rep.percent_read, 2),
            "warning": rep.warning(),
        },
        "topics": {
            t: {"type": c.type_name, "count": rec.count(t)} for t, c in sorted(rec.channels.items())
        },
        "metadata": {name: dict(recs[-1]) for name, recs in rec.metadata.items() if recs},
        "force_limit_N": limit,
        "force_limit_source": limit_src,
        "notes": list(data.notes),
    }
    st = data.state
    if st is not None:
        verdict = evaluate_run(st.t, st.nodes, st.lengths, st.forces, st.wheel_surface, limits)
        s["passed"] = verdict.passed
        s["reason"] = verdict.reason
        s["verdict"] = verdict.to_dict()
        s["time_to_traverse_s"] = verdict.time_to_traverse_s
        s["peak_member_force_N"] = _finite_or_none(verdict.peak_member_force_n)
        s["peak_force_member"] = (
            MEMBER_NAMES[verdict.peak_force_member] if verdict.peak_force_member >= 0 else None
        )
        s["min_stroke_reserve_m"] = _finite_or_none(verdict.min_stroke_reserve_m)
        s["duration_s"] = verdict.duration_s
        s["time_source"] = st.time_source
        s["axle_loads_N"] = {
            "front_peak": float(np.max(st.axle_loads[:, 0])),
            "rear_peak": float(np.max(st.axle_loads[:, 1])),
            "front_mean": float(np.mean(st.axle_loads[:, 0])),
            "rear_mean": float(np.mean(st.axle_loads[:, 1])),
        }
        s["contact_phases"] = phase_segments(st.t, st.phase)
    else:
        s["passed"] = False
        s["reason"] = f"no {STATE_TOPIC} recorded"
        s["time_to_traverse_s"] = None
        s["peak_member_force_N"] = None
        s["min_stroke_reserve_m"] = None
    ss = data.status
    e = e_perp_summary(ss, data.command)
    s["E_perp_over_E"] = (
        e["energy_weighted"] if e["energy_weighted"] is not None else e["simple_mean"]
    )
    s["E_perp"] = e
    if ss is not None:
        s["controller"] = ss.controller
        s["qp_solve_ms"] = _stats(ss.qp_solve_ms)
        s["qp_setup_ms"] = _stats(ss.qp_setup_ms)
        te = ss.tracking_error[np.isfinite(ss.tracking_error)]
        s["tracking_error_m"] = (
            {
                "max": float(te.max()),
                "rms": float(np.sqrt(np.mean(te**2))),
                "p95": float(np.percentile(te, 95)),
                "source": "ControllerStatus.tracking_error = ||l - l_ref(s, H)||_inf",
            }
            if te.size
            else None
        )
        s["faults"] = {
            "cycles_with_fault": int(np.count_nonzero(ss.fault_code)),
            "codes": sorted({int(c) for c in ss.fault_code if c}),
            "texts": list(ss.fault_texts),
        }
        s["saturated_cycles"] = int(np.count_nonzero(ss.saturated.any(axis=1)))
        s["plan_phases"] = phase_segments(ss.t, ss.plan_phase)
    else:
        s["qp_solve_ms"] = None
        s["tracking_error_m"] = None
    if data.plan is not None:
        p = data.plan
        s["plan"] = {
            "source_height": float(p.source_height),
            "target_height": float(p.target_height),
            "step_distance": float(p.step_distance),
            "member_force_limit": float(p.member_force_limit),
            "phases": [
                {"name": str(ph.name), "method": str(ph.method), "reason": str(ph.reason)}
                for ph in p.phases
            ],
        }
        if st is not None and ss is not None:
            s["plan_vs_executed"] = _plan_vs_executed(data)
    return s, verdict


def _plan_vs_executed(data: RunData) -> dict[str, Any]:
    """Planned knots against the recorded state when the controller reached them
    (:func:`.execution.plan_vs_executed`; times relative to the first state, as the series)."""
    from geotruss_rclpy.msg_conversions import plan_from_msg

    from .execution import plan_vs_executed

    st, ss = data.state, data.status
    assert st is not None and ss is not None
    try:
        plan = plan_from_msg(data.plan)
        return plan_vs_executed(
            plan,
            status_t=ss.t,
            plan_phase=ss.plan_phase,
            progress=ss.progress,
            state_t=st.t,
            state_nodes=st.nodes,
            state_normals=st.wheel_normal_forces,
            height=float(plan.target_height),
        )
    except Exception as err:  # noqa: BLE001 - a bad plan message must not lose the summary
        return {"error": f"{type(err).__name__}: {err}"}


# --- plots ---------------------------------------------------------------------------------------


def _plot_funcs(data: RunData, summary: dict[str, Any]) -> dict[str, Callable[[Any], None] | str]:
    """name -> function drawing on a new figure, or the reason the plot is skipped."""
    st, ss, cmd = data.state, data.status, data.command
    out: dict[str, Callable[[Any], None] | str] = {}
    no_state = f"no {STATE_TOPIC} recorded"
    no_status = f"no {STATUS_TOPIC} recorded"
    limit = float(summary["force_limit_N"])

    def lengths(fig: Any) -> None:
        assert st is not None
        ax = fig.subplots()
        ax.plot(st.t, st.lengths, lw=0.8)
        for y in (DEFAULT_PARAMS.length_min, DEFAULT_PARAMS.length_max):
            ax.axhline(y, color="k", ls="--", lw=1)
        ax.set(xlabel="t [s]", ylabel="member length [m]", title="Member lengths (stroke dashed)")

    def forces(fig: Any) -> None:
        assert st is not None
        ax = fig.subplots()
        ax.plot(st.t, st.forces, lw=0.8)
        for y in (-limit, limit):
            ax.axhline(y, color="r", ls="--", lw=1)
        ax.set(
            xlabel="t [s]",
            ylabel="axial force [N] (+ tension)",
            title=f"Member forces (limit ±{limit:g} N)",
        )

    def axle(fig: Any) -> None:
        assert st is not None
        ax = fig.subplots()
        ax.plot(st.t, st.axle_loads[:, 0], label="front axle")
        ax.plot(st.t, st.axle_loads[:, 1], label="rear axle")
        ax.legend()
        ax.set(xlabel="t [s]", ylabel="normal load [N]", title="Axle loads")

    def timeline(fig: Any) -> None:
        assert st is not None
        ax1, ax2, ax3 = fig.subplots(
            3, 1, sharex=True, gridspec_kw={"height_ratios": [1, 0.8, 1.3]}
        )
        ax1.step(st.t, np.where(st.phase > 4, 5, st.phase), where="post")
        ax1.set_yticks(range(6), ["GROUND", "F_WALL", "F_TOP", "R_WALL", "TOP", "UNKNOWN"])
        ax1.set_title("Contact-phase timeline (TrussState.phase)", fontsize=9)
        if ss is not None:
            ax2.step(ss.t, ss.plan_phase, where="post", color="tab:purple")
        ax2.set_yticks(range(6), ["P1", "P2", "P3", "P4", "restore", "done"])
        ax2.set_title(
            "plan phase tracked by the controller" + ("" if ss else ": not recorded"), fontsize=9
        )
        colors = {0: "0.15", 1: "0.6", 2: "tab:orange", 3: "tab:green"}
        dt = float(np.median(np.diff(st.t))) if st.t.size > 1 else 0.02
        for w in range(4):
            for a, b in _runs_by_value(st.wheel_surface[:, w]):
                code = int(st.wheel_surface[a, w])
                ax3.broken_barh(
                    [(st.t[a], st.t[b] - st.t[a] + dt)], (w - 0.4, 0.8), color=colors.get(code, "m")
                )
        ax3.set_yticks(range(4), list(WHEEL_NAMES))
        ax3.set(xlabel="t [s]")
        ax3.set_title("wheel surface: dark none, grey ground, orange wall, green top", fontsize=9)

    def attitude(fig: Any) -> None:
        assert st is not None
        roll, pitch = body_roll_pitch(st.nodes)
        ax1, ax2 = fig.subplots(2, 1, sharex=True)
        ax1.plot(st.t, np.degrees(roll), label="roll")
        ax1.plot(st.t, np.degrees(pitch), label="pitch")
        ax1.legend()
        ax1.set(ylabel="[deg]", title="Body attitude from node positions")
        ax2.plot(st.t, st.nodes[:, :, 2].min(axis=1))
        ax2.set(xlabel="t [s]", ylabel="lowest node z [m]")

    def tracking(fig: Any) -> None:
        assert ss is not None
        ax = fig.subplots()
        ax.plot(ss.t, ss.tracking_error * 1e3)
        ax.set(
            xlabel="t [s]", ylabel="||l - l_ref||_inf [mm]", title="Member-length tracking error"
        )

    def qp(fig: Any) -> None:
        assert ss is not None
        ax1, ax2 = fig.subplots(1, 2, gridspec_kw={"width_ratios": [2, 1]})
        ax1.plot(ss.t, ss.qp_solve_ms, lw=0.6, label="solve")
        ax1.plot(ss.t, ss.qp_setup_ms, lw=0.6, label="setup")
        ax1.legend()
        ax1.set(xlabel="t [s]", ylabel="[ms]", title="QP time per cycle")
        ax2.hist(ss.qp_solve_ms[np.isfinite(ss.qp_solve_ms)], bins=40)
        ax2.set(xlabel="solve [ms]", ylabel="cycles")

    def eperp(fig: Any) -> None:
        assert ss is not None
        ax = fig.subplots()
        ax.plot(ss.t, ss.e_perp_ratio)
        ax.set(
            xlabel="t [s]",
            ylabel="E_perp/E per cycle",
            title=f"Off-primitive command energy (run: {summary['E_perp_over_E']})",
        )

    def commands(fig: Any) -> None:
        assert cmd is not None
        ax1, ax2 = fig.subplots(2, 1, sharex=True)
        ax1.plot(cmd.t, cmd.member_rates * 1e3, lw=0.6)
        ax1.set(ylabel="member rate [mm/s]", title="Actuator commands")
        ax2.plot(cmd.t, cmd.wheel_speeds, lw=0.8)
        ax2.set(xlabel="t [s]", ylabel="wheel speed [rad/s]")

    for name, fn, need in (
        ("member_lengths", lengths, st),
        ("member_forces", forces, st),
        ("axle_loads", axle, st),
        ("contact_timeline", timeline, st),
        ("attitude", attitude, st),
    ):
        out[name] = fn if need is not None else no_state
    for name, fn in (("tracking_error", tracking), ("qp_solve_time", qp), ("e_perp", eperp)):
        out[name] = fn if ss is not None else no_status
    out["commands"] = commands if cmd is not None else f"no {COMMAND_TOPIC} recorded"
    pve = summary.get("plan_vs_executed") or {}
    knots = [k for k in pve.get("knots", []) if k.get("reached")]

    def plan_exec(fig: Any) -> None:
        t = np.array([k["t"] for k in knots])
        ax1, ax2 = fig.subplots(2, 1, sharex=True)
        py = np.array([k["planned_axle_yaw_deg"] for k in knots])
        ey = np.array([k["executed_axle_yaw_deg"] for k in knots])
        for j, (name, c) in enumerate((("front", "tab:blue"), ("rear", "tab:orange"))):
            ax1.plot(t, py[:, j], "o--", color=c, ms=3, label=f"{name} planned")
            ax1.plot(t, ey[:, j], "x-", color=c, ms=4, label=f"{name} executed")
        ax1.set(ylabel="axle yaw [deg]", title="Plan against execution at each knot")
        ax1.legend(fontsize=7, ncol=2)
        pl = np.array([k["planned_wheel_loads_N"] for k in knots], dtype=float)
        el = np.array([k["executed_wheel_loads_N"] for k in knots], dtype=float)
        for w, c in enumerate(("tab:blue", "tab:green", "tab:orange", "tab:red")):
            ax2.plot(t, pl[:, w], "o--", color=c, ms=3, label=f"{WHEEL_NAMES[w]} planned")
            ax2.plot(t, el[:, w], "x-", color=c, ms=4, label=f"{WHEEL_NAMES[w]} executed")
        ax2.set(xlabel="t [s]", ylabel="wheel normal load [N]")
        ax2.legend(fontsize=7, ncol=4)

    out["plan_vs_executed"] = (
        plan_exec if knots else f"no planned knot reached ({pve.get('error', 'no plan or status')})"
    )
    return out


def _runs_by_value(x: NDArray[np.int64]) -> list[tuple[int, int]]:
    if x.size == 0:
        return []
    cuts = np.flatnonzero(np.diff(x) != 0) + 1
    starts = np.concatenate(([0], cuts))
    ends = np.concatenate((cuts - 1, [x.size - 1]))
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def write_plots(data: RunData, summary: dict[str, Any], out: Path) -> dict[str, str]:
    """Write the PNGs; returns ``{name: file or 'skipped: reason'}``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    result: dict[str, str] = {}
    for name, fn in _plot_funcs(data, summary).items():
        if isinstance(fn, str):
            result[name] = f"skipped: {fn}"
            continue
        fig = plt.figure(figsize=(9, 5), dpi=100)
        try:
            fn(fig)
            fig.tight_layout()
            path = out / f"{name}.png"
            fig.savefig(path)
            result[name] = path.name
        except Exception as err:  # one bad plot must not lose the others
            result[name] = f"skipped: plotting failed ({type(err).__name__}: {err})"
        finally:
            plt.close(fig)
    return result


def summary_text(s: dict[str, Any]) -> str:
    def f(v: Any, fmt: str = ".3f", unit: str = "") -> str:
        if v is None:
            return "n/a"
        return f"{v:{fmt}}{unit}"

    lines = [f"GeoTrussRover run analysis: {s['file']}"]
    if s["read"]["warning"]:
        lines.append(s["read"]["warning"])
    lines += [
        f"verdict: {'PASS' if s['passed'] else 'FAIL'}: {s['reason']}",
        f"time to traverse: {f(s.get('time_to_traverse_s'), '.2f', ' s')}",
        f"peak member force: {f(s.get('peak_member_force_N'), '.1f', ' N')}"
        + (f" ({s.get('peak_force_member')})" if s.get("peak_force_member") else "")
        + f", limit {s['force_limit_N']:g} N from {s['force_limit_source']}",
        f"min stroke reserve: {f(s.get('min_stroke_reserve_m'), '.4f', ' m')}",
    ]
    if "axle_loads_N" in s:
        a = s["axle_loads_N"]
        lines.append(
            f"axle loads: front peak {a['front_peak']:.1f} N, rear peak {a['rear_peak']:.1f} N"
        )
    te = s.get("tracking_error_m")
    lines.append(
        "tracking error: n/a"
        if not te
        else f"tracking error: max {te['max'] * 1e3:.2f} mm, RMS {te['rms'] * 1e3:.2f} mm"
    )
    q = s.get("qp_solve_ms")
    lines.append(
        "QP solve: n/a"
        if not q
        else f"QP solve: median {q['median']:.3f} ms, p99 {q['p99']:.3f} ms, max {q['max']:.3f} ms"
        f" over {q['n']} cycles"
    )
    lines.append(f"E_perp/E: {f(s.get('E_perp_over_E'), '.4f')} ({s['E_perp']['method']})")
    for seg in s.get("contact_phases", []):
        lines.append(f"  phase {seg['name']:<10} {seg['t_start']:8.2f} .. {seg['t_end']:8.2f} s")
    lines.append("topics: " + ", ".join(f"{t}={v['count']}" for t, v in s["topics"].items()))
    for note in s["notes"]:
        lines.append(f"note: {note}")
    for name, v in s.get("plots", {}).items():
        lines.append(f"plot {name}: {v}")
    return "\n".join(lines) + "\n"


def analyze_file(
    path: str | Path,
    out_dir: str | Path,
    *,
    json_path: str | Path | None = None,
    force_limit: float | None = None,
    top_dwell_s: float = 3.0,
    plots: bool = True,
) -> dict[str, Any]:
    """Analyse one recording into ``out_dir``; returns the summary dict."""
    rec = read_recording(path, topics=ANALYZED_TOPICS)
    data = extract(rec)
    summary, _ = summarize(data, force_limit=force_limit, top_dwell_s=top_dwell_s)
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise RecordingError(f"cannot create output directory {out}: {err}") from err
    summary["plots"] = write_plots(data, summary, out) if plots else {}
    text = json.dumps(_clean_nan(summary), indent=2, default=_json_default, allow_nan=False)
    try:
        (out / "summary.json").write_text(text + "\n")
        (out / "summary.txt").write_text(summary_text(summary))
        if json_path is not None:
            Path(json_path).parent.mkdir(parents=True, exist_ok=True)
            Path(json_path).write_text(text + "\n")
    except OSError as err:
        raise RecordingError(f"cannot write the summary: {err}") from err
    return summary


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def _clean_nan(o: Any) -> Any:
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if isinstance(o, dict):
        return {k: _clean_nan(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean_nan(v) for v in o]
    return o


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="geotruss-analyze",
        description="Analyse a recorded GeoTrussRover run (MCAP): verdict, summary and plots.",
    )
    ap.add_argument("mcap", help="the recording (RUN.mcap)")
    ap.add_argument("--out", required=True, help="output directory for summary.* and PNG plots")
    ap.add_argument("--json", help="also write the summary JSON to this file")
    ap.add_argument(
        "--force-limit", type=float, help="member force limit [N] (default: the plan's)"
    )
    ap.add_argument("--top-dwell", type=float, default=3.0, help="required time on top [s]")
    ap.add_argument("--no-plots", action="store_true", help="write the summary only")
    ap.add_argument("--strict", action="store_true", help="exit 1 when the run fails")
    args = ap.parse_args(argv)
    try:
        summary = analyze_file(
            args.mcap,
            args.out,
            json_path=args.json,
            force_limit=args.force_limit,
            top_dwell_s=args.top_dwell,
            plots=not args.no_plots,
        )
    except RecordingError as err:
        print(f"geotruss-analyze: error: {err}", file=sys.stderr)
        return 2
    if summary["read"]["warning"]:
        print(f"geotruss-analyze: {summary['read']['warning']}", file=sys.stderr)
    print(summary_text(summary), end="")
    print(f"geotruss-analyze: wrote {Path(args.out) / 'summary.json'}")
    return 1 if args.strict and not summary["passed"] else 0


if __name__ == "__main__":
    sys.exit(main())
