"""Synthetic runs for the recording tests, written without rclpy or geotruss_msgs.

Messages are CDR-encoded with ``mcap_ros2``'s dynamic encoder from the repository's own ``.msg``
files (the repository root is laid out like a ``share/`` directory: ``geotruss_msgs/msg/*.msg``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
from mcap_ros2._dynamic import serialize_dynamic

from geotruss_core.truss.geometry import nominal_nodes
from geotruss_recording.mcap_writer import McapRunWriter, WriterOptions
from geotruss_recording.schema import MessageDefinitions

REPO = Path(__file__).resolve().parents[2]

TYPES = {
    "/truss_state": "geotruss_msgs/msg/TrussState",
    "/actuator_command": "geotruss_msgs/msg/ActuatorCommand",
    "/controller_status": "geotruss_msgs/msg/ControllerStatus",
    "/step_plan": "geotruss_msgs/msg/StepPlan",
}


def definitions() -> MessageDefinitions:
    return MessageDefinitions.with_extra_roots([REPO])


@cache
def encoder(type_name: str) -> Callable[[Any], bytes]:
    text = definitions().schema_text(type_name)
    return serialize_dynamic(type_name, text)[type_name]  # type: ignore[no-any-return]


def _smooth(t: float, a: float, b: float) -> float:
    if t <= a:
        return 0.0
    if t >= b:
        return 1.0
    x = (t - a) / (b - a)
    return x * x * (3 - 2 * x)


def _header(t: float) -> dict[str, Any]:
    sec = int(math.floor(t))
    return {
        "stamp": {"sec": sec, "nanosec": int(round((t - sec) * 1e9)) % 1_000_000_000},
        "frame_id": "world",
    }


def state_dict(t: float, height: float = 0.1, peak_force: float = 30.0) -> dict[str, Any]:
    """A plausible traversal: front wheels climb at 4-6 s, rear at 10-12 s, then 4+ s on top."""
    p = nominal_nodes().copy()
    p[:, 0] += 0.05 * t
    front = height * _smooth(t, 4.0, 6.0)
    rear = height * _smooth(t, 10.0, 12.0)
    p[0:3, 2] += front
    p[6:9, 2] += rear
    p[3:6, 2] += 0.5 * (front + rear)

    def surface(a: float, b: float) -> int:
        return 1 if t < a else (2 if t < b else 3)

    fs, rs = surface(4.0, 5.5), surface(10.0, 11.5)
    phase = 0 if fs == 1 else 1 if fs == 2 else 2 if rs == 1 else 3 if rs == 2 else 4
    lengths = [0.54 + 0.02 * math.sin(0.3 * t + j) for j in range(21)]
    forces = [peak_force * math.sin(0.5 * t + j) for j in range(21)]
    return {
        "header": _header(t),
        "nodes": [{"x": float(x), "y": float(y), "z": float(z)} for x, y, z in p],
        "lengths": lengths,
        "rates": [0.001] * 21,
        "forces": forces,
        "wheel_speeds": [1.0] * 4,
        "wheel_contact": [True] * 4,
        "wheel_surface": [fs, fs, rs, rs],
        "wheel_normal_forces": [30.0] * 4,
        "axle_loads": [60.0 + 5 * math.sin(t), 60.0 - 5 * math.sin(t)],
        "phase": phase,
    }


def command_dict(t: float) -> dict[str, Any]:
    return {
        "header": _header(t),
        "member_rates": [0.004 * math.sin(0.2 * t + j) for j in range(21)],
        "wheel_speeds": [2.0] * 4,
        "stop": False,
    }


def status_dict(t: float) -> dict[str, Any]:
    return {
        "header": _header(t),
        "controller": "pg",
        "contact_phase": 0,
        "plan_phase": min(5, int(t // 4)),
        "progress": (t % 4) / 4,
        "qp_setup_ms": 0.1,
        "qp_solve_ms": 0.05 + 0.01 * math.sin(t),
        "qp_iterations": 5,
        "slack_norm": 0.0,
        "e_perp_ratio": 0.02 + 0.01 * math.sin(t),
        "tracking_error": 0.001 + 0.0005 * math.sin(t),
        "saturated": [False] * 25,
        "fault_code": 0,
        "fault_text": "",
        "note": "settling at knot 3" if int(t) % 7 == 0 else "",
    }


def _config(lengths: list[float]) -> dict[str, Any]:
    p = nominal_nodes()
    return {
        "nodes": [{"x": float(x), "y": float(y), "z": float(z)} for x, y, z in p],
        "lengths": lengths,
    }


def plan_dict(height: float = 0.1, force_limit: float = 54.0) -> dict[str, Any]:
    nominal = [0.54] * 21
    phase = {
        "name": "P1_front_right_seating",
        "contact_phase": 2,
        "method": "projected",
        "reason": "",
        "endpoint": _config(nominal),
        "knots": [_config(nominal)],
        "knot_progress": [1.0],
        "min_load_multiplier": 1.5,
        "min_stroke_reserve": 0.02,
    }
    stats = {
        "computed": True,
        "objective_evaluations": 12,
        "constraint_evaluations": 12,
        "jacobian_evaluations": 10,
        "iterations": 8,
        "synthesis_time_s": 0.05,
    }
    return {
        "header": _header(0.0),
        "source_height": 0.1,
        "target_height": height,
        "step_distance": 0.9,
        "member_force_limit": force_limit,
        "friction": 0.8,
        "nominal": _config(nominal),
        "phases": [phase],
        "primitives": list(np.linspace(-1, 1, 84)),
        "primitive_stats": stats,
        "full_stats": {**stats, "computed": False},
        "cache_key": "synthetic",
    }


def write_synthetic_run(
    path: Path,
    *,
    duration_s: float = 16.0,
    rate_hz: float = 50.0,
    height: float = 0.1,
    peak_force: float = 30.0,
    topics: tuple[str, ...] = tuple(TYPES),
    close: bool = True,
    options: WriterOptions | None = None,
) -> tuple[McapRunWriter, dict[str, int]]:
    """Write a run; with ``close=False`` the writer is returned open (flushed, like a crash)."""
    w = McapRunWriter(path, options=options, definitions=definitions())
    for topic in topics:
        w.add_channel(topic, TYPES[topic])
    t0_ns = 1_700_000_000_000_000_000
    if "/step_plan" in topics:
        w.write("/step_plan", encoder(TYPES["/step_plan"])(plan_dict(height)), t0_ns)
    n = int(duration_s * rate_hz) + 1
    for k in range(n):
        t = k / rate_hz
        ns = t0_ns + int(t * 1e9)
        if "/truss_state" in topics:
            w.write(
                "/truss_state",
                encoder(TYPES["/truss_state"])(state_dict(t, height, peak_force)),
                ns,
            )
        if "/actuator_command" in topics:
            w.write("/actuator_command", encoder(TYPES["/actuator_command"])(command_dict(t)), ns)
        if "/controller_status" in topics:
            w.write("/controller_status", encoder(TYPES["/controller_status"])(status_dict(t)), ns)
    counts = w.message_counts
    if close:
        w.close()
    else:
        w.flush()
    return w, counts
