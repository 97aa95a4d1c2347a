"""The hand-written TrussState CDR path against rclpy.serialization, field by field.

Every field of the installed TrussState is filled with its own distinct values from its type,
serialized by the library, read by ``state_from_cdr``, written again by ``state_to_cdr`` and
read back by the library: each field must come back. A field the hand-written layout does not
know (a .msg change) fails here; on the wire the module then falls back to the library.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pytest

pytest.importorskip("geotruss_msgs")

from rclpy.serialization import deserialize_message, serialize_message
from run_result_fields import STATE_ARRAY_FIELDS

from geotruss_msgs.msg import TrussState
from geotruss_rclpy import msg_conversions as conv

_ARRAY = re.compile(r"^([\w/]+)\[(\d+)\]$")


def _values(type_name: str, seed: int) -> Any:
    """Distinct, non-default values for one field type (fails for a type not handled here)."""
    rng = np.random.default_rng(seed)
    if type_name == "std_msgs/Header":
        return (
            "frame_" + "x" * (seed % 7),
            int(rng.integers(0, 2**31)),
            int(rng.integers(1, 10**9)),
        )
    if type_name == "uint8":
        return int(rng.integers(1, 255))
    if type_name == "boolean":
        return True
    if type_name == "double":
        return float(rng.normal(0.0, 10.0))
    if type_name == "geometry_msgs/PoseWithCovariance":
        return rng.normal(0.0, 1.0, 3), rng.normal(0.0, 1.0, 4), rng.normal(0.0, 1.0, 36)
    m = _ARRAY.match(type_name)
    assert m, f"TrussState field type {type_name!r}: extend the hand-written CDR path and this test"
    base, n = m.group(1), int(m.group(2))
    if base == "double":
        return rng.normal(0.0, 10.0, n)
    if base == "boolean":
        return [bool(b) for b in rng.integers(0, 2, n)]
    if base == "uint8":
        return rng.integers(0, 4, n).astype(np.uint8)
    if type_name == f"geometry_msgs/Point[{n}]":
        return rng.normal(0.0, 1.0, (n, 3))
    raise AssertionError(f"TrussState field type {type_name!r} is not handled by this test")


def _filled_message(seed: int) -> TrussState:
    from geometry_msgs.msg import Point

    msg = TrussState()
    for k, (name, type_name) in enumerate(TrussState.get_fields_and_field_types().items()):
        v = _values(type_name, seed * 100 + k)
        if name == "header":
            msg.header.frame_id, msg.header.stamp.sec, msg.header.stamp.nanosec = v
        elif type_name.startswith("geometry_msgs/Point"):
            setattr(msg, name, [Point(x=p[0], y=p[1], z=p[2]) for p in v])
        elif type_name == "geometry_msgs/PoseWithCovariance":
            pos, quat, cov = v
            p, o = msg.pose.pose.position, msg.pose.pose.orientation
            p.x, p.y, p.z = (float(x) for x in pos)
            o.x, o.y, o.z, o.w = (float(x) for x in quat)
            msg.pose.covariance = cov
        else:
            setattr(msg, name, v)
    return msg


def _field(msg: TrussState, name: str) -> Any:
    v = getattr(msg, name)
    if name == "header":
        return (v.frame_id, v.stamp.sec, v.stamp.nanosec)
    if name == "nodes":
        return [(p.x, p.y, p.z) for p in v]
    if name == "pose":
        p, o = v.pose.position, v.pose.orientation
        return [p.x, p.y, p.z, o.x, o.y, o.z, o.w, *np.asarray(v.covariance).tolist()]
    return np.asarray(v).tolist()


def test_the_hand_written_layout_is_the_installed_message() -> None:
    assert dict(TrussState.get_fields_and_field_types()) == conv.TRUSS_STATE_CDR_LAYOUT
    assert conv._HAND_CDR


@pytest.mark.parametrize("seed", range(6))
def test_every_field_round_trips_through_the_library(seed: int) -> None:
    msg = _filled_message(seed)
    raw = bytes(serialize_message(msg))
    sample = conv.state_from_cdr(raw)
    # the hand-written reader gives what the library's deserializer + state_from_msg give
    ref = conv.state_from_msg(deserialize_message(raw, TrussState))
    for name in STATE_ARRAY_FIELDS:
        assert np.array_equal(getattr(sample, name), getattr(ref, name)), name
    for name in (
        "stamp",
        "phase",
        "source_shape",
        "source_pose",
        "source_contacts",
        "source_loads",
        "source_tangential",
        "pose_valid",
        "loads_valid",
        "load_dof",
        "load_chi2",
    ):
        assert getattr(sample, name) == getattr(ref, name), name
    # the hand-written writer's bytes, read by the library, give every field back
    back = deserialize_message(conv.state_to_cdr(sample, msg.header.frame_id), TrussState)
    for name in TrussState.get_fields_and_field_types():
        if name == "header":
            assert back.header.frame_id == msg.header.frame_id
            t_msg = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            t_back = back.header.stamp.sec + 1e-9 * back.header.stamp.nanosec
            assert t_back == pytest.approx(t_msg, abs=1e-9)  # float seconds in the sample
        else:
            assert _field(back, name) == _field(msg, name), name


def test_a_layout_mismatch_falls_back_to_the_library(monkeypatch) -> None:
    msg = _filled_message(9)
    raw = bytes(serialize_message(msg))
    sample = conv.state_from_cdr(raw)
    monkeypatch.setattr(conv, "_HAND_CDR", False)
    # the library leaves alignment padding uninitialised: compare what the bytes decode to
    fallback = deserialize_message(conv.state_to_cdr(sample, "f"), TrussState)
    library = deserialize_message(
        bytes(serialize_message(conv.state_to_msg(sample, "f"))), TrussState
    )
    for name in TrussState.get_fields_and_field_types():
        assert _field(fallback, name) == _field(library, name), name
    again = conv.state_from_cdr(raw)
    assert np.array_equal(again.forces, sample.forces) and again.phase == sample.phase
