"""Plan messages carry their knot support surfaces and are validated on the way in; TrussState
as CDR bytes (the 50 Hz fast path) equals the generic message path."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from run_result_fields import STATE_ARRAY_FIELDS

from geotruss_core.step_plan import Configuration, PhasePlan, StepPlan, TrussStateSample
from geotruss_core.truss.geometry import nominal_nodes
from geotruss_core.truss.kinematics import member_lengths
from geotruss_core.truss.outcomes import PHASES
from geotruss_rclpy.msg_conversions import (
    ConversionError,
    plan_from_msg,
    plan_to_msg,
    seconds_to_stamp,
    stamp_to_seconds,
)


def _plan(knots_per_phase: int) -> StepPlan:
    q = nominal_nodes()
    c = Configuration(q, member_lengths(q))
    phases = tuple(
        PhasePlan(
            name=n,
            contact_phase=int(p),
            method="projected",
            reason="",
            endpoint=c,
            knots=(c,) * knots_per_phase,
            knot_progress=np.linspace(0.5, 1.0, knots_per_phase),
            knot_surfaces=((1, 0, 1, 1),) * knots_per_phase,
        )
        for n, p in PHASES
    )
    return StepPlan(0.1, 0.1, 0.0, 54.0, 0.8, c, phases, np.zeros((21, 4)))


def test_knot_surfaces_round_trip_for_any_knot_count() -> None:
    plan = _plan(3)  # not the planner's own knot layout
    back = plan_from_msg(plan_to_msg(plan))
    assert [ph.knot_surfaces for ph in back.phases] == [ph.knot_surfaces for ph in plan.phases]


def test_malformed_knot_surfaces_are_rejected() -> None:
    msg = plan_to_msg(_plan(2))
    msg.phases[1].knot_surfaces = [1, 2, 3]
    with pytest.raises(ConversionError, match="4 values"):
        plan_from_msg(msg)
    msg.phases[1].knot_surfaces = [9] * 8
    with pytest.raises(ConversionError, match="0..3"):
        plan_from_msg(msg)


def test_non_finite_plan_is_rejected() -> None:
    msg = plan_to_msg(_plan(2))
    msg.primitives[5] = float("nan")
    with pytest.raises(ConversionError, match="NaN"):
        plan_from_msg(msg)


@pytest.mark.parametrize("t", [0.0, 1.5, 4.9999999999, 123.000000001])
def test_stamp_round_trip(t: float) -> None:
    st = seconds_to_stamp(t)
    assert 0 <= st.nanosec < 1_000_000_000
    assert stamp_to_seconds(st) == pytest.approx(t, abs=1e-9)


# --- TrussState as CDR bytes ----------------------------------------------------------------------


def _state(rng: np.random.Generator, t: float = 12.34) -> TrussStateSample:
    return TrussStateSample(
        stamp=t,
        nodes=nominal_nodes() + rng.normal(0, 0.01, (9, 3)),
        lengths=rng.uniform(0.47, 0.62, 21),
        rates=rng.normal(0, 0.005, 21),
        forces=rng.normal(0, 20.0, 21),
        wheel_speeds=rng.normal(0, 2.0, 4),
        wheel_contact=rng.integers(0, 2, 4).astype(bool),
        wheel_surface=rng.integers(0, 4, 4).astype(np.uint8),
        wheel_normal_forces=rng.uniform(0, 40, 4),
        axle_loads=rng.uniform(0, 80, 2),
        phase=int(rng.choice([0, 1, 2, 3, 4, 255])),
        source_shape=int(rng.integers(0, 4)),
        source_pose=int(rng.integers(0, 4)),
        source_contacts=int(rng.integers(0, 4)),
        source_loads=int(rng.integers(0, 4)),
        source_tangential=int(rng.integers(0, 4)),
        pose_valid=bool(rng.integers(0, 2)),
        loads_valid=bool(rng.integers(0, 2)),
        wheel_valid=rng.integers(0, 2, 4).astype(bool),
        load_dof=int(rng.integers(0, 13)),
        pose_position=rng.normal(0, 0.3, 3),
        pose_orientation=np.array([0.0, 0.0, 0.0, 1.0]),
        pose_covariance=np.diag(rng.uniform(0, 1e-4, 6)),
        load_chi2=float(rng.uniform(0, 30)),
        wheel_rolling_forces=rng.normal(0, 5.0, 4),
        wheel_lateral_forces=rng.normal(0, 2.0, 4),
    )


def _same_sample(a: TrussStateSample, b: TrussStateSample) -> None:
    assert a.stamp == b.stamp and a.phase == b.phase
    for name in ("source_shape", "source_pose", "source_contacts", "source_loads"):
        assert getattr(a, name) == getattr(b, name), name
    assert (a.source_tangential, a.pose_valid, a.loads_valid) == (
        b.source_tangential,
        b.pose_valid,
        b.loads_valid,
    )
    assert (a.load_dof, a.load_chi2) == (b.load_dof, b.load_chi2)
    for name in STATE_ARRAY_FIELDS:
        x, y = np.asarray(getattr(a, name)), np.asarray(getattr(b, name))
        assert x.shape == y.shape and x.dtype == y.dtype, name
        assert np.array_equal(x, y), name


@pytest.mark.parametrize("frame_id", ["world", "", "map", "a_longer_frame_name"])
def test_truss_state_cdr_matches_the_generic_path(frame_id: str) -> None:
    """state_to_cdr gives serialize_message's bytes; state_from_cdr gives what deserialize +
    state_from_msg give, also with the middleware's padding after the last byte."""
    from rclpy.serialization import deserialize_message, serialize_message

    from geotruss_msgs.msg import TrussState
    from geotruss_rclpy.msg_conversions import (
        _cdr_layout,
        state_from_cdr,
        state_from_msg,
        state_to_cdr,
        state_to_msg,
    )

    rng = np.random.default_rng(7)
    for t in (0.0, 1.5, 4.9999999999, 123.000000001, 3600.25):
        s = _state(rng, t)
        raw = serialize_message(state_to_msg(s, frame_id))
        fast = state_to_cdr(s, frame_id)
        # the same bytes except the alignment padding after frame_id and after the flag bytes
        # (left unset by the generic serializer)
        pad = slice(16 + len(frame_id) + 1, 4 + ((12 + len(frame_id) + 1 + 7) & ~7))
        _, flags, pose, _ = _cdr_layout(len(frame_id) + 1)
        assert len(fast) == len(raw) and fast[: pad.start] == raw[: pad.start]
        assert fast[pad.stop : flags + 13] == raw[pad.stop : flags + 13]
        assert fast[pose:] == raw[pose:]
        ref = state_from_msg(deserialize_message(raw, TrussState))
        _same_sample(state_from_msg(deserialize_message(fast, TrussState)), ref)
        for pad in (b"", b"\x00", b"\x00\x00\x00"):
            _same_sample(state_from_cdr(raw + pad), ref)


def test_truss_state_cdr_rejects_like_the_generic_path() -> None:
    from rclpy.serialization import serialize_message

    from geotruss_rclpy.msg_conversions import state_from_cdr, state_to_msg

    rng = np.random.default_rng(8)
    for field, idx in (("nodes", (3, 1)), ("forces", 5), ("axle_loads", 1)):
        s = _state(rng)
        a = np.array(getattr(s, field), dtype=float)
        a[idx] = np.nan
        msg = state_to_msg(dataclasses.replace(s, **{field: a}))
        with pytest.raises(ConversionError, match=f"{field} contains NaN"):
            state_from_cdr(serialize_message(msg))
    with pytest.raises(ConversionError, match="cannot deserialize"):
        state_from_cdr(b"\x00\x01\x00\x00" + b"\x01" * 20)
