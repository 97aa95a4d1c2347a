"""Fields the tests expect in a run's result JSON and in a TrussStateSample, shared by the test
packages (``pythonpath = ["tests"]``)."""

from __future__ import annotations

#: keys of every ``geotruss-sim-run`` / ``geotruss-hil-run`` result JSON
RUN_RESULT_FIELDS: tuple[str, ...] = (
    "height",
    "scenario",
    "controller",
    "passed",
    "reason",
    "time_to_traverse_s",
    "real_time_factor",
    "peak_member_force_N",
    "min_stroke_reserve_m",
    "E_perp_over_E",
    "qp_solve_ms",
    "mcap",
)

#: the array fields of geotruss_core.step_plan.TrussStateSample
STATE_ARRAY_FIELDS: tuple[str, ...] = (
    "nodes",
    "lengths",
    "rates",
    "forces",
    "wheel_speeds",
    "wheel_contact",
    "wheel_surface",
    "wheel_normal_forces",
    "axle_loads",
    "wheel_valid",
    "pose_position",
    "pose_orientation",
    "pose_covariance",
    "wheel_rolling_forces",
    "wheel_lateral_forces",
)
