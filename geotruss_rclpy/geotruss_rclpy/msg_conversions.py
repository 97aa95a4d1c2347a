"""Conversions between geotruss_msgs messages and the core value objects (the only place).

Nodes convert messages with these functions and call core code with the value objects.  Every
``*_from_msg`` validates shapes and finiteness and raises :class:`ConversionError` naming the
field, so a malformed message is rejected with a reason instead of reaching a solver.
"""

from __future__ import annotations

import struct
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point

from geotruss_core.step_plan import (
    ActuatorCommandSample,
    Configuration,
    PhasePlan,
    PlanStats,
    StepPlan,
    TrussStateSample,
    wheel_surfaces,
)
from geotruss_core.truss.frames import base_pose_quaternion
from geotruss_core.truss.geometry import N_MEMBERS, N_NODES, N_WHEELS, TrussModelError
from geotruss_msgs.msg import (
    ActuatorCommand,
    TrussConfiguration,
    TrussState,
)
from geotruss_msgs.msg import PhasePlan as PhasePlanMsg
from geotruss_msgs.msg import PlanStats as PlanStatsMsg
from geotruss_msgs.msg import StepPlan as StepPlanMsg


class ConversionError(TrussModelError):
    """A message does not convert to a valid core value (wrong shape, NaN, unknown name)."""


def stamp_to_seconds(stamp: Time) -> float:
    """builtin_interfaces/Time to seconds."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def seconds_to_stamp(t: float) -> Time:
    """Seconds to builtin_interfaces/Time (t >= 0)."""
    ns = int(round(t * 1e9))
    if ns < 0:
        raise ConversionError(f"stamp must be >= 0 s, got {t}")
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _array(name: str, values: Any, n: int) -> np.ndarray:
    a = np.asarray(values, dtype=float).reshape(-1)
    if a.shape != (n,):
        raise ConversionError(f"{name} must have {n} values, got {a.size}")
    if not np.all(np.isfinite(a)):
        raise ConversionError(f"{name} contains NaN or infinite values")
    return a


def _points_to_array(name: str, pts: list[Point]) -> np.ndarray:
    if len(pts) != N_NODES:
        raise ConversionError(f"{name} must have {N_NODES} points, got {len(pts)}")
    a = np.array([[p.x, p.y, p.z] for p in pts], dtype=float)
    if not np.all(np.isfinite(a)):
        raise ConversionError(f"{name} contains NaN or infinite values")
    return a


def _array_to_points(a: np.ndarray) -> list[Point]:
    return [
        Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in np.asarray(a).reshape(-1, 3)
    ]


def _bools(name: str, values: Any, n: int) -> np.ndarray:
    a = np.array(list(values), dtype=bool)
    if a.shape != (n,):
        raise ConversionError(f"{name} must have {n} values, got {a.size}")
    return a


def _pose_of(s: TrussStateSample) -> tuple[np.ndarray, np.ndarray]:
    """(position (3,), quaternion x y z w) of a sample: its own, or base_link of its nodes."""
    if s.pose_position is not None and s.pose_orientation is not None:
        return (
            np.asarray(s.pose_position, dtype=float).reshape(3),
            np.asarray(s.pose_orientation, dtype=float).reshape(4),
        )
    return base_pose_quaternion(np.asarray(s.nodes, dtype=float))


def state_from_msg(msg: TrussState) -> TrussStateSample:
    """TrussState -> TrussStateSample (validated)."""
    pose = msg.pose.pose
    return TrussStateSample(
        stamp=stamp_to_seconds(msg.header.stamp),
        nodes=_points_to_array("nodes", list(msg.nodes)),
        lengths=_array("lengths", msg.lengths, N_MEMBERS),
        rates=_array("rates", msg.rates, N_MEMBERS),
        forces=_array("forces", msg.forces, N_MEMBERS),
        wheel_speeds=_array("wheel_speeds", msg.wheel_speeds, N_WHEELS),
        wheel_contact=np.array(list(msg.wheel_contact), dtype=bool),
        wheel_surface=np.asarray(msg.wheel_surface, dtype=np.uint8).copy(),
        wheel_normal_forces=_array("wheel_normal_forces", msg.wheel_normal_forces, N_WHEELS),
        axle_loads=_array("axle_loads", msg.axle_loads, 2),
        phase=int(msg.phase),
        source_shape=int(msg.source_shape),
        source_pose=int(msg.source_pose),
        source_contacts=int(msg.source_contacts),
        source_loads=int(msg.source_loads),
        source_tangential=int(msg.source_tangential),
        pose_valid=bool(msg.pose_valid),
        loads_valid=bool(msg.loads_valid),
        wheel_valid=_bools("wheel_valid", msg.wheel_valid, N_WHEELS),
        load_dof=int(msg.load_dof),
        pose_position=_array(
            "pose.position", [pose.position.x, pose.position.y, pose.position.z], 3
        ),
        pose_orientation=_array(
            "pose.orientation",
            [pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w],
            4,
        ),
        pose_covariance=_array("pose.covariance", msg.pose.covariance, 36).reshape(6, 6),
        load_chi2=float(_array("load_chi2", [msg.load_chi2], 1)[0]),
        wheel_rolling_forces=_array("wheel_rolling_forces", msg.wheel_rolling_forces, N_WHEELS),
        wheel_lateral_forces=_array("wheel_lateral_forces", msg.wheel_lateral_forces, N_WHEELS),
    )


def state_to_msg(s: TrussStateSample, frame_id: str = "world") -> TrussState:
    """TrussStateSample -> TrussState."""
    msg = TrussState()
    msg.header.stamp = seconds_to_stamp(s.stamp)
    msg.header.frame_id = frame_id
    msg.nodes = _array_to_points(s.nodes)
    msg.lengths = np.asarray(s.lengths, dtype=float)
    msg.rates = np.asarray(s.rates, dtype=float)
    msg.forces = np.asarray(s.forces, dtype=float)
    msg.wheel_speeds = np.asarray(s.wheel_speeds, dtype=float)
    msg.wheel_contact = [bool(c) for c in s.wheel_contact]
    msg.wheel_surface = np.asarray(s.wheel_surface, dtype=np.uint8)
    msg.wheel_normal_forces = np.asarray(s.wheel_normal_forces, dtype=float)
    msg.axle_loads = np.asarray(s.axle_loads, dtype=float)
    msg.phase = int(s.phase)
    msg.source_shape = int(s.source_shape)
    msg.source_pose = int(s.source_pose)
    msg.source_contacts = int(s.source_contacts)
    msg.source_loads = int(s.source_loads)
    msg.source_tangential = int(s.source_tangential)
    msg.pose_valid = bool(s.pose_valid)
    msg.loads_valid = bool(s.loads_valid)
    msg.wheel_valid = [bool(v) for v in s.wheel_valid]
    msg.load_dof = int(s.load_dof)
    pos, quat = _pose_of(s)
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    p.x, p.y, p.z = (float(v) for v in pos)
    o.x, o.y, o.z, o.w = (float(v) for v in quat)
    msg.pose.covariance = np.asarray(s.pose_covariance, dtype=float).reshape(36)
    msg.load_chi2 = float(s.load_chi2)
    msg.wheel_rolling_forces = np.asarray(s.wheel_rolling_forces, dtype=float)
    msg.wheel_lateral_forces = np.asarray(s.wheel_lateral_forces, dtype=float)
    return msg


# --- TrussState as CDR bytes (the 50 Hz path) --------------------------------------------------
#
# TrussState has fixed-size fields only, so its CDR (XCDR1 little endian, what rmw_fastrtps
# sends; a 4-byte encapsulation header, alignment counted from the end of it) is: int32 sec,
# uint32 nanosec, string frame_id (uint32 length with the NUL, the bytes), padding to 8, 94
# float64 (nodes 27, lengths 21, rates 21, forces 21, wheel_speeds 4), bool[4] wheel_contact,
# uint8[4] wheel_surface, 6 float64 (wheel_normal_forces 4, axle_loads 2), 13 bytes (phase, the
# 5 sources, pose_valid, loads_valid, wheel_valid[4], load_dof), padding to 8, 52 float64 (pose:
# position 3, orientation 4, covariance 36; load_chi2 1; wheel_rolling_forces 4,
# wheel_lateral_forces 4), and up to 3 bytes of padding from the middleware.  state_from_cdr /
# state_to_cdr read and write this with numpy: the same sample and the same bytes as
# deserialize_message + state_from_msg and serialize_message(state_to_msg(...))
# (tests/planner/test_conversions.py) without building a Python message (a header, a Time,
# nine Point objects and a pose each way).  Any other encoding goes the generic way.
#
# The layout is checked against the installed message when this module is imported: if
# TrussState's fields or types are not TRUSS_STATE_CDR_LAYOUT, both functions use
# rclpy.serialization instead, so a .msg change costs speed, never wrong bytes on the wire
# (tests/rclpy/test_truss_state_cdr.py fails on it, so the layout gets updated).
# scripts/bench_truss_state_cdr.py prints what the hand-written path saves, side by side.

#: the TrussState fields and types (``get_fields_and_field_types()``) the byte layout assumes
TRUSS_STATE_CDR_LAYOUT: dict[str, str] = {
    "header": "std_msgs/Header",
    "nodes": "geometry_msgs/Point[9]",
    "lengths": "double[21]",
    "rates": "double[21]",
    "forces": "double[21]",
    "wheel_speeds": "double[4]",
    "wheel_contact": "boolean[4]",
    "wheel_surface": "uint8[4]",
    "wheel_normal_forces": "double[4]",
    "axle_loads": "double[2]",
    "phase": "uint8",
    "source_shape": "uint8",
    "source_pose": "uint8",
    "source_contacts": "uint8",
    "source_loads": "uint8",
    "source_tangential": "uint8",
    "pose_valid": "boolean",
    "loads_valid": "boolean",
    "wheel_valid": "boolean[4]",
    "load_dof": "uint8",
    "pose": "geometry_msgs/PoseWithCovariance",
    "load_chi2": "double",
    "wheel_rolling_forces": "double[4]",
    "wheel_lateral_forces": "double[4]",
}
_HAND_CDR = dict(TrussState.get_fields_and_field_types()) == TRUSS_STATE_CDR_LAYOUT

_CDR_LE = b"\x00\x01"
_HEAD_F8 = 3 * N_NODES + 3 * N_MEMBERS + N_WHEELS  # 94 float64 before the contacts
_TAIL_F8 = N_WHEELS + 2  # 6 float64 after them
_FLAG_BYTES = 13  # phase, 5 sources, pose_valid, loads_valid, wheel_valid[4], load_dof
_POSE_F8 = 3 + 4 + 36 + 1 + 2 * N_WHEELS  # 52 float64 at the end


def _cdr_layout(frame_len: int) -> tuple[int, int, int, int]:
    """Byte offsets for a frame_id of ``frame_len`` bytes (with the NUL): (first float64 of the
    head, the 13 flag bytes, the last 52 float64, exact message size)."""
    start = 4 + ((12 + frame_len + 7) & ~7)
    flags = start + 8 * _HEAD_F8 + 8 + 8 * _TAIL_F8
    pose = 4 + ((flags - 4 + _FLAG_BYTES + 7) & ~7)
    return start, flags, pose, pose + 8 * _POSE_F8


def _check_finite(name: str, a: np.ndarray) -> None:
    if not np.all(np.isfinite(a)):
        raise ConversionError(f"{name} contains NaN or infinite values")


def state_from_cdr(data: bytes) -> TrussStateSample:
    """Serialized TrussState (a raw subscription's bytes) -> TrussStateSample (validated as
    :func:`state_from_msg`)."""
    n = len(data)
    if _HAND_CDR and n >= 16 and data[:2] == _CDR_LE:
        sec, nsec, frame_len = struct.unpack_from("<iII", data, 4)
        start, fo, po, size = _cdr_layout(frame_len)
        if size <= n <= size + 3:
            head = np.frombuffer(data, "<f8", _HEAD_F8, start).astype(float)
            k = start + 8 * _HEAD_F8
            flags = np.frombuffer(data, np.uint8, 8, k)
            tail = np.frombuffer(data, "<f8", _TAIL_F8, k + 8).astype(float)
            more = np.frombuffer(data, np.uint8, _FLAG_BYTES, fo)
            last = np.frombuffer(data, "<f8", _POSE_F8, po).astype(float)
            nodes = head[: 3 * N_NODES].reshape(N_NODES, 3)
            i = 3 * N_NODES
            lengths, rates, forces = (
                head[i + j * N_MEMBERS : i + (j + 1) * N_MEMBERS] for j in range(3)
            )
            wheel_speeds = head[i + 3 * N_MEMBERS :]
            rolling = last[44 : 44 + N_WHEELS]
            lateral = last[44 + N_WHEELS :]
            if not (
                np.isfinite(head).all() and np.isfinite(tail).all() and np.isfinite(last).all()
            ):
                for name, a in (
                    ("nodes", nodes),
                    ("lengths", lengths),
                    ("rates", rates),
                    ("forces", forces),
                    ("wheel_speeds", wheel_speeds),
                    ("wheel_normal_forces", tail[:N_WHEELS]),
                    ("axle_loads", tail[N_WHEELS:]),
                    ("pose.position", last[:3]),
                    ("pose.orientation", last[3:7]),
                    ("pose.covariance", last[7:43]),
                    ("load_chi2", last[43:44]),
                    ("wheel_rolling_forces", rolling),
                    ("wheel_lateral_forces", lateral),
                ):
                    _check_finite(name, a)
            return TrussStateSample(
                stamp=float(sec) + 1e-9 * float(nsec),
                nodes=nodes,
                lengths=lengths,
                rates=rates,
                forces=forces,
                wheel_speeds=wheel_speeds,
                wheel_contact=flags[:N_WHEELS] != 0,
                wheel_surface=flags[N_WHEELS:].copy(),
                wheel_normal_forces=tail[:N_WHEELS],
                axle_loads=tail[N_WHEELS:],
                phase=int(more[0]),
                source_shape=int(more[1]),
                source_pose=int(more[2]),
                source_contacts=int(more[3]),
                source_loads=int(more[4]),
                source_tangential=int(more[5]),
                pose_valid=bool(more[6]),
                loads_valid=bool(more[7]),
                wheel_valid=more[8:12] != 0,
                load_dof=int(more[12]),
                pose_position=last[:3],
                pose_orientation=last[3:7],
                pose_covariance=last[7:43].reshape(6, 6),
                load_chi2=float(last[43]),
                wheel_rolling_forces=rolling,
                wheel_lateral_forces=lateral,
            )
    from rclpy.serialization import deserialize_message

    try:
        msg = deserialize_message(bytes(data), TrussState)
    except Exception as err:  # noqa: BLE001 - the middleware's error types vary
        raise ConversionError(f"cannot deserialize a TrussState ({n} bytes): {err}") from err
    return state_from_msg(msg)


def state_to_cdr(s: TrussStateSample, frame_id: str = "world") -> bytes:
    """TrussStateSample -> serialized TrussState (what ``serialize_message(state_to_msg(s))``
    gives), to publish as bytes."""
    if not _HAND_CDR:
        from rclpy.serialization import serialize_message

        return bytes(serialize_message(state_to_msg(s, frame_id)))
    ns = int(round(s.stamp * 1e9))
    if ns < 0:
        raise ConversionError(f"stamp must be >= 0 s, got {s.stamp}")
    frame = frame_id.encode() + b"\x00"
    start, fo, po, size = _cdr_layout(len(frame))
    out = bytearray(size)
    out[:4] = b"\x00\x01\x00\x00"
    struct.pack_into("<iII", out, 4, ns // 1_000_000_000, ns % 1_000_000_000, len(frame))
    out[16 : 16 + len(frame)] = frame
    head = np.frombuffer(out, "<f8", _HEAD_F8, start)
    head[: 3 * N_NODES] = np.asarray(s.nodes, dtype=float).reshape(-1)
    i = 3 * N_NODES
    for j, a in enumerate((s.lengths, s.rates, s.forces)):
        head[i + j * N_MEMBERS : i + (j + 1) * N_MEMBERS] = np.asarray(a, dtype=float)
    head[i + 3 * N_MEMBERS :] = np.asarray(s.wheel_speeds, dtype=float)
    k = start + 8 * _HEAD_F8
    flags = np.frombuffer(out, np.uint8, 8, k)
    flags[:N_WHEELS] = [bool(c) for c in s.wheel_contact]
    flags[N_WHEELS:] = np.asarray(s.wheel_surface, dtype=np.uint8)
    tail = np.frombuffer(out, "<f8", _TAIL_F8, k + 8)
    tail[:N_WHEELS] = np.asarray(s.wheel_normal_forces, dtype=float)
    tail[N_WHEELS:] = np.asarray(s.axle_loads, dtype=float)
    more = np.frombuffer(out, np.uint8, _FLAG_BYTES, fo)
    more[:8] = [
        int(s.phase) & 0xFF,
        int(s.source_shape) & 0xFF,
        int(s.source_pose) & 0xFF,
        int(s.source_contacts) & 0xFF,
        int(s.source_loads) & 0xFF,
        int(s.source_tangential) & 0xFF,
        bool(s.pose_valid),
        bool(s.loads_valid),
    ]
    more[8:12] = [bool(v) for v in s.wheel_valid]
    more[12] = int(s.load_dof) & 0xFF
    last = np.frombuffer(out, "<f8", _POSE_F8, po)
    pos, quat = _pose_of(s)
    last[:3] = pos
    last[3:7] = quat
    last[7:43] = np.asarray(s.pose_covariance, dtype=float).reshape(36)
    last[43] = float(s.load_chi2)
    last[44 : 44 + N_WHEELS] = np.asarray(s.wheel_rolling_forces, dtype=float)
    last[44 + N_WHEELS :] = np.asarray(s.wheel_lateral_forces, dtype=float)
    return bytes(out)


def command_from_msg(msg: ActuatorCommand) -> ActuatorCommandSample:
    """ActuatorCommand -> ActuatorCommandSample (validated; limits are the receiver's job)."""
    return ActuatorCommandSample(
        stamp=stamp_to_seconds(msg.header.stamp),
        member_rates=_array("member_rates", msg.member_rates, N_MEMBERS),
        wheel_speeds=_array("wheel_speeds", msg.wheel_speeds, N_WHEELS),
        stop=bool(msg.stop),
    )


def command_to_msg(c: ActuatorCommandSample) -> ActuatorCommand:
    """ActuatorCommandSample -> ActuatorCommand."""
    msg = ActuatorCommand()
    msg.header.stamp = seconds_to_stamp(c.stamp)
    msg.member_rates = np.asarray(c.member_rates, dtype=float)
    msg.wheel_speeds = np.asarray(c.wheel_speeds, dtype=float)
    msg.stop = bool(c.stop)
    return msg


def _config_to_msg(c: Configuration) -> TrussConfiguration:
    return TrussConfiguration(nodes=_array_to_points(c.nodes), lengths=np.asarray(c.lengths, float))


def _config_from_msg(name: str, m: TrussConfiguration) -> Configuration:
    return Configuration(
        _points_to_array(f"{name}.nodes", list(m.nodes)),
        _array(f"{name}.lengths", m.lengths, N_MEMBERS),
    )


def _stats_to_msg(s: PlanStats) -> PlanStatsMsg:
    return PlanStatsMsg(
        computed=s.computed,
        objective_evaluations=int(s.objective_evaluations),
        constraint_evaluations=int(s.constraint_evaluations),
        jacobian_evaluations=int(s.jacobian_evaluations),
        iterations=int(s.iterations),
        synthesis_time_s=float(s.synthesis_time_s),
    )


def _stats_from_msg(m: PlanStatsMsg) -> PlanStats:
    return PlanStats(
        bool(m.computed),
        int(m.objective_evaluations),
        int(m.constraint_evaluations),
        int(m.jacobian_evaluations),
        int(m.iterations),
        float(m.synthesis_time_s),
    )


def plan_to_msg(p: StepPlan) -> StepPlanMsg:
    """StepPlan -> geotruss_msgs/StepPlan (per-knot support surfaces in ``knot_surfaces``)."""
    msg = StepPlanMsg()
    msg.source_height = float(p.source_height)
    msg.target_height = float(p.target_height)
    msg.step_distance = float(p.step_distance)
    msg.member_force_limit = float(p.member_force_limit)
    msg.friction = float(p.friction)
    msg.nominal = _config_to_msg(p.nominal)
    for ph in p.phases:
        m = PhasePlanMsg()
        m.name = ph.name
        m.contact_phase = int(ph.contact_phase)
        m.method = ph.method
        m.reason = ph.reason
        m.endpoint = _config_to_msg(ph.endpoint)
        m.knots = [_config_to_msg(k) for k in ph.knots]
        m.knot_progress = [float(s) for s in ph.knot_progress]
        m.knot_surfaces = [int(v) for sf in ph.knot_surfaces for v in sf]
        m.min_load_multiplier = float(ph.min_load_multiplier)
        m.min_stroke_reserve = float(ph.min_stroke_reserve)
        msg.phases.append(m)
    msg.primitives = np.asarray(p.primitives, dtype=float).reshape(-1)
    msg.primitive_stats = _stats_to_msg(p.primitive_stats)
    msg.full_stats = _stats_to_msg(p.full_stats)
    msg.cache_key = p.cache_key
    return msg


def plan_from_msg(msg: StepPlanMsg) -> StepPlan:
    """geotruss_msgs/StepPlan -> StepPlan, validated: five phases in order, finite values,
    matching knot counts.  Knot support surfaces come from ``knot_surfaces``; a message without
    them gets the planner's standard sequence (and must then match its knot counts)."""
    from geotruss_core.truss.outcomes import PHASES, knot_surfaces_of_phase

    names = [ph.name for ph in msg.phases]
    expected = [n for n, _ in PHASES]
    if names != expected:
        raise ConversionError(f"plan phases must be {expected}, got {names}")
    phases = []
    for k, m in enumerate(msg.phases):
        knots = tuple(_config_from_msg(f"{m.name}.knots[{i}]", c) for i, c in enumerate(m.knots))
        prog = np.asarray(m.knot_progress, dtype=float)
        if len(knots) == 0 or prog.shape != (len(knots),) or not np.all(np.isfinite(prog)):
            raise ConversionError(
                f"phase {m.name}: {len(knots)} knots but {prog.size} knot_progress values"
            )
        flat = [int(v) for v in m.knot_surfaces]
        if flat:
            if len(flat) != 4 * len(knots) or any(v > 3 for v in flat):
                raise ConversionError(
                    f"phase {m.name}: knot_surfaces must hold 4 values in 0..3 per knot "
                    f"({4 * len(knots)}), got {len(flat)}"
                )
            surfaces = tuple(wheel_surfaces(flat[4 * i : 4 * i + 4]) for i in range(len(knots)))
        else:
            surfaces = knot_surfaces_of_phase(k)
        if len(surfaces) != len(knots):
            raise ConversionError(
                f"phase {m.name}: expected {len(surfaces)} knots, got {len(knots)}"
            )
        phases.append(
            PhasePlan(
                name=m.name,
                contact_phase=int(m.contact_phase),
                method=m.method,
                reason=m.reason,
                endpoint=_config_from_msg(f"{m.name}.endpoint", m.endpoint),
                knots=knots,
                knot_progress=prog,
                knot_surfaces=surfaces,
                min_load_multiplier=float(m.min_load_multiplier),
                min_stroke_reserve=float(m.min_stroke_reserve),
            )
        )
    try:
        return StepPlan(
            source_height=float(msg.source_height),
            target_height=float(msg.target_height),
            step_distance=float(msg.step_distance),
            member_force_limit=float(msg.member_force_limit),
            friction=float(msg.friction),
            nominal=_config_from_msg("nominal", msg.nominal),
            phases=tuple(phases),
            primitives=_array("primitives", msg.primitives, 4 * N_MEMBERS).reshape(N_MEMBERS, 4),
            primitive_stats=_stats_from_msg(msg.primitive_stats),
            full_stats=_stats_from_msg(msg.full_stats),
            cache_key=msg.cache_key,
        )
    except TrussModelError as err:
        raise ConversionError(str(err)) from err
