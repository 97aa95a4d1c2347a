"""Controller parameters: one schema for the YAML file, the ROS node and the ROS-free core.

:data:`SCHEMA` (a :class:`geotruss_core.param_schema.Schema`) lists every parameter of the
``controller`` node with its type, range, unit and meaning; ``config/controller.yaml`` sets them.
:class:`ControllerConfig` is the frozen, validated value the core uses; build it with
:meth:`ControllerConfig.from_values` (a mapping name -> value, checked against the schema) or
:func:`load_config` (a ROS 2 parameter file, read without rclpy).

Weights of eq. (qp), in the normalised form used here (all cost terms in (m/s)^2):

- ``task_weights`` Q = diag(12) on ||G_sigma u - ydot*||^2, task rows in TASK_NAMES order
  (m/s rows for positions and spans, rad/s rows for the body angular velocity);
- ``primitive_weight`` w_P: P = w_P / dt^2 * I, i.e. the term is
  w_P ||(l - l_ref)/dt + ldot||^2 (a one-step, deadbeat length-tracking error in m/s);
- ``smoothing_weight_members`` / ``smoothing_weight_wheels``: S = diag(w_Sl I21, w_Sw r^2 I4), so
  the wheel term is on the rim speed r*omega [m/s];
- ``slack_weight`` rho on ||xi||^2 (xi in m/s, the support-row violation).

Shared by the three formulations (same state, same limits; see :mod:`geotruss_control.qp`):

- ``state_filter_time_constant``: the member lengths and forces the controller uses are
  filtered (:class:`geotruss_control.measurement_filter.MeasurementFilter`), so that length noise
  does not reach the one-step (deadbeat) primitive correction at 1/dt;
- ``force_guard_start`` / ``force_guard_full`` (fractions of F_max, the plan's
  ``member_force_limit`` or else ``member_force_limit``): load guard of the input box, the rate
  of a member in the direction that raises its |force| ramps from the rate limit to zero
  between the two (:func:`geotruss_control.qp_problem.input_box`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from geotruss_core.param_schema import Param, ParamError, Schema
from geotruss_core.truss.geometry import DEFAULT_PARAMS
from geotruss_core.truss.tasks import N_TASK, TASK_NAMES

from .errors import ConfigError

CONTROLLERS: tuple[str, ...] = ("pg", "ps", "rf")

#: Default Q (TASK_NAMES order).  Rows only the wheels can move (CoM x, axle x: locomotion) 1.0;
#: rows the shape and the contacts already fix (CoM z, axle z 0.2, spans 0.1, roll/pitch 0.05),
#: where the primitive term carries the reference and the task term only corrects, so that a
#: plan/contact mismatch bends the shape by little; lateral CoM 0 and yaw 0.01: the step is a
#: straight wall, and with no lateral slip the robot can move sideways or turn only by reshaping
#: against the primitive reference (on the 0.10 m planner plan, weight 1 there held PG-QP at a
#: knot with a 4 mm length error while the lateral drift grew to 35 mm).
_DEFAULT_TASK_WEIGHT_OF = {
    "com_x": 1.0,
    "com_y": 0.0,
    "com_z": 0.2,
    "omega_x": 0.05,
    "omega_y": 0.05,
    "omega_z": 0.01,
    "front_axle_x": 1.0,
    "front_axle_z": 0.2,
    "rear_axle_x": 1.0,
    "rear_axle_z": 0.2,
    "front_span": 0.1,
    "rear_span": 0.1,
}
DEFAULT_TASK_WEIGHTS: tuple[float, ...] = tuple(_DEFAULT_TASK_WEIGHT_OF[n] for n in TASK_NAMES)

_P = DEFAULT_PARAMS

SCHEMA = Schema(
    "controller",
    {
        "controller": Param(
            str,
            "pg",
            choices=CONTROLLERS,
            description="QP formulation: pg (primitive-guided full space), "
            "ps (hard primitive subspace), rf (reference-free full space)",
        ),
        "rate_hz": Param(
            float,
            50.0,
            min=5.0,
            max=500.0,
            unit="Hz",
            read_only=True,
            description="control loop rate (also the QP step dt = 1/rate_hz)",
        ),
        "sched_priority": Param(
            int,
            0,
            min=0,
            max=99,
            read_only=True,
            description="SCHED_FIFO priority of the control thread "
            "(0 = normal scheduling); keeps the 50 Hz period under CPU "
            "contention",
        ),
        "watchdog_periods": Param(
            float,
            3.0,
            min=1.0,
            max=100.0,
            description="truss state older than this many periods stops "
            "every actuator (FAULT_STALE_STATE)",
        ),
        # --- node only (not in ControllerConfig) ---
        "autostart": Param(
            bool,
            True,
            read_only=True,
            description="configure and activate at start (no lifecycle manager); an active "
            "controller still moves the robot only for an ExecuteStep goal",
        ),
        "diagnostics_rate_hz": Param(
            float,
            1.0,
            min=0.1,
            max=50.0,
            unit="Hz",
            read_only=True,
            description="periodic diagnostics (also published when the hold reason or the "
            "fault changes)",
        ),
        # --- eq. (qp) weights ---
        "task_weights": Param(
            "float[]",
            list(DEFAULT_TASK_WEIGHTS),
            length=N_TASK,
            min=0.0,
            description="Q: diagonal task-velocity weights, TASK_NAMES order",
        ),
        "primitive_weight": Param(
            float,
            1.0,
            min=0.0,
            max=1e6,
            description="w_P: primitive-tracking weight, P = w_P/dt^2 I (ignored by rf)",
        ),
        "smoothing_weight_members": Param(
            float, 0.05, min=0.0, max=1e6, description="S on member rates"
        ),
        "smoothing_weight_wheels": Param(
            float, 0.05, min=0.0, max=1e6, description="S on wheel rim speeds r*omega"
        ),
        "slack_weight": Param(
            float, 1e6, min=1.0, max=1e12, description="rho: weight of the support slack ||xi||^2"
        ),
        "regularization": Param(
            float,
            1e-6,
            min=0.0,
            max=1.0,
            description="tiny Tikhonov term on u (keeps H positive definite when S = 0)",
        ),
        # --- task reference ydot* ---
        "task_gain": Param(
            float,
            1.0,
            min=0.0,
            max=50.0,
            unit="1/s",
            description="proportional gain of ydot* toward the reference outputs",
        ),
        "task_correction_max": Param(
            float,
            0.01,
            min=0.0,
            max=1.0,
            unit="m/s",
            description="saturation of the proportional correction (position and span rows)",
        ),
        "angular_correction_max": Param(
            float,
            0.05,
            min=0.0,
            max=5.0,
            unit="rad/s",
            description="saturation of the proportional correction (body angular-velocity rows)",
        ),
        # --- support inequalities A_sigma u <= b_sigma + xi ---
        "support_tolerance": Param(
            float,
            1e-5,
            min=0.0,
            max=0.01,
            unit="m/s",
            description="allowed |contact-velocity residual| per support "
            "wheel and direction (normal, rolling, lateral); a lateral residual is a commanded "
            "sideways slide, so it is kept far below the 5 mm-per-phase slip bound "
            "(2e-4 m/s let the QP spend 0.1-0.2 mm/s of slide per wheel under length noise)",
        ),
        "approach_speed": Param(
            float,
            0.002,
            min=0.0,
            max=1.0,
            unit="m/s",
            description="required approach speed of a wheel whose planned contact is missing",
        ),
        # --- limits ---
        "member_rate_limit": Param(
            float,
            _P.member_rate_max,
            min=0.0,
            max=_P.member_rate_max,
            min_open=True,
            unit="m/s",
            description="|member rate| bound (at most the rated speed)",
        ),
        "wheel_speed_limit": Param(
            float,
            _P.wheel_speed_max,
            min=0.0,
            max=_P.wheel_speed_max,
            min_open=True,
            unit="rad/s",
            description="|wheel speed| bound",
        ),
        "stroke_margin": Param(
            float,
            0.0005,
            min=0.0,
            max=0.01,
            unit="m",
            description="keep-out distance from each stroke end",
        ),
        # --- load-aware member-rate limit (shared by pg, ps, rf; see qp_problem.input_box) ---
        "member_force_limit": Param(
            float,
            54.0,
            min=1.0,
            max=1000.0,
            unit="N",
            description="F_max of the load guard when the plan carries no "
            "member_force_limit (0); the plan's value wins",
        ),
        "force_guard_start": Param(
            float,
            0.85,
            min=0.1,
            max=1.0,
            description="fraction of F_max where the load guard starts to "
            "reduce a member's rate in the direction that raises |force|",
        ),
        "force_guard_full": Param(
            float,
            0.95,
            min=0.1,
            max=1.0,
            description="fraction of F_max from which that rate is zero "
            "(must exceed force_guard_start)",
        ),
        # --- measurement filter (shared; see measurement_filter) ---
        "state_filter_time_constant": Param(
            float,
            1.0,
            min=0.0,
            max=5.0,
            unit="s",
            description="time constant of the command-predicted member-length "
            "and member-force filter (0 = use the raw measurement)",
        ),
        # --- sequencer ---
        "reference_rate_fraction": Param(
            float,
            0.8,
            min=0.05,
            max=1.0,
            description="reference moves members at this fraction of member_rate_limit",
        ),
        "reference_task_speed": Param(
            float,
            0.015,
            min=1e-4,
            max=0.5,
            unit="m/s",
            description="max speed of the reference task outputs (wheel-driven translation)",
        ),
        "reference_angular_speed": Param(
            float,
            0.05,
            min=1e-4,
            max=2.0,
            unit="rad/s",
            description="max rotation rate of the reference body",
        ),
        "knot_length_tolerance": Param(
            float,
            0.001,
            min=1e-5,
            max=0.05,
            unit="m",
            description="advance when ||l - l_knot||_inf is below",
        ),
        "knot_task_tolerance": Param(
            float,
            0.01,
            min=1e-4,
            max=0.5,
            unit="m",
            description="advance when the task position error (CoM x/z, axles, spans) is below",
        ),
        "knot_angle_tolerance": Param(
            float,
            0.03,
            min=1e-4,
            max=1.0,
            unit="rad",
            description="advance when the body roll/pitch error is below",
        ),
        "knot_yaw_tolerance": Param(
            float,
            0.1,
            min=1e-4,
            max=1.0,
            unit="rad",
            description="advance when the body yaw error is below",
        ),
        "squaring_yaw_threshold": Param(
            float,
            0.0087,
            min=0.0,
            max=3.15,
            unit="rad",
            description="a robot whose wheels start turned by more than this against the "
            "plan's start pose is first turned square by rolling (geotruss_control.squaring); "
            "3.15 = never",
        ),
        "knot_lateral_tolerance": Param(
            float,
            0.5,
            min=1e-4,
            max=1.0,
            unit="m",
            description="advance when the lateral CoM error is below",
        ),
        "lag_length_max": Param(
            float,
            0.004,
            min=1e-4,
            max=0.1,
            unit="m",
            description="the reference waits while ||l - l_ref||_inf exceeds this",
        ),
        "lag_task_max": Param(
            float,
            0.03,
            min=1e-3,
            max=1.0,
            unit="m",
            description="the reference waits while the task position error exceeds this",
        ),
        "contact_debounce_cycles": Param(
            int,
            2,
            min=1,
            max=100,
            description="a measured contact change counts after this many consecutive cycles",
        ),
        "invalid_state_periods": Param(
            int,
            5,
            min=0,
            max=500,
            description="a truss state whose pose or active-knot contacts are flagged "
            "invalid for more than this many consecutive periods stops every actuator "
            "(hold, FAULT_BAD_STATE) until they are valid again",
        ),
        "contact_gap_threshold": Param(
            float,
            0.003,
            min=1e-5,
            max=0.05,
            unit="m",
            description="rim gap below which a plan knot's wheel "
            "counts as touching (plans without knot_surfaces)",
        ),
        # --- solver and metrics ---
        "solver_eps_abs": Param(
            float,
            1e-7,
            min=1e-12,
            max=1e-2,
            description="proxsuite eps_abs (on the scaled problem)",
        ),
        "solver_max_iter": Param(int, 200, min=5, max=100000, description="proxsuite max_iter"),
        "solver_max_iter_in": Param(
            int,
            100,
            min=5,
            max=100000,
            description="proxsuite max_iter_in (inner iterations per "
            "outer one; bounds the worst-case solve time)",
        ),
        "saturation_tolerance": Param(
            float,
            1e-3,
            min=0.0,
            max=0.5,
            description="input counts as saturated within this fraction of its limit from a bound",
        ),
    },
)


@dataclass(frozen=True)
class ControllerConfig:
    """Validated controller parameters (units in :data:`SCHEMA`)."""

    controller: str = "pg"
    rate_hz: float = 50.0
    sched_priority: int = 0
    watchdog_periods: float = 3.0
    task_weights: tuple[float, ...] = DEFAULT_TASK_WEIGHTS
    primitive_weight: float = 1.0
    smoothing_weight_members: float = 0.05
    smoothing_weight_wheels: float = 0.05
    slack_weight: float = 1e6
    regularization: float = 1e-6
    task_gain: float = 1.0
    task_correction_max: float = 0.01
    angular_correction_max: float = 0.05
    support_tolerance: float = 1e-5
    approach_speed: float = 0.002
    member_rate_limit: float = _P.member_rate_max
    wheel_speed_limit: float = _P.wheel_speed_max
    stroke_margin: float = 0.0005
    member_force_limit: float = 54.0
    force_guard_start: float = 0.85
    force_guard_full: float = 0.95
    state_filter_time_constant: float = 1.0
    reference_rate_fraction: float = 0.8
    reference_task_speed: float = 0.015
    reference_angular_speed: float = 0.05
    knot_length_tolerance: float = 0.001
    knot_task_tolerance: float = 0.01
    knot_angle_tolerance: float = 0.03
    knot_yaw_tolerance: float = 0.1
    squaring_yaw_threshold: float = 0.0087
    knot_lateral_tolerance: float = 0.5
    lag_length_max: float = 0.004
    lag_task_max: float = 0.03
    contact_debounce_cycles: int = 2
    invalid_state_periods: int = 5
    contact_gap_threshold: float = 0.003
    solver_eps_abs: float = 1e-7
    solver_max_iter: int = 200
    solver_max_iter_in: int = 100
    saturation_tolerance: float = 1e-3

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, tuple):
                v = list(v)
            try:
                SCHEMA.check_value(f.name, v)
            except ParamError as err:
                raise ConfigError(str(err)) from err
        if not self.force_guard_start < self.force_guard_full:
            raise ConfigError(
                f"force_guard_start ({self.force_guard_start!r}) must be below "
                f"force_guard_full ({self.force_guard_full!r}) (fractions of F_max)"
            )
        object.__setattr__(self, "task_weights", tuple(float(w) for w in self.task_weights))

    @property
    def dt(self) -> float:
        """Control period [s]."""
        return 1.0 / self.rate_hz

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> ControllerConfig:
        """Defaults overlaid with ``values`` (schema names); raises :class:`ConfigError`."""
        known = {f.name for f in fields(cls)}
        kwargs: dict[str, Any] = {}
        for name, v in values.items():
            if name not in known:
                try:
                    SCHEMA.check_value(name, v)  # standard names (use_sim_time ...) pass
                except ParamError as err:
                    raise ConfigError(str(err)) from err
                continue
            kwargs[name] = tuple(v) if isinstance(v, list) else v
        return cls(**kwargs)

    def replace(self, **changes: Any) -> ControllerConfig:
        """Copy with some parameters changed (validated)."""
        d = asdict(self)
        d.update(changes)
        return ControllerConfig.from_values(d)

    def as_values(self) -> dict[str, Any]:
        """name -> value (lists for arrays), the ROS parameter form."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}


def load_config(path: str | Path, node_name: str = "controller") -> ControllerConfig:
    """Read a ROS 2 parameter file (e.g. ``config/controller.yaml``) without rclpy."""
    try:
        values = SCHEMA.load(path, node_name)
    except ParamError as err:
        raise ConfigError(str(err)) from err
    return ControllerConfig.from_values(values)


def default_config_path() -> Path:
    """``geotruss_control/config/controller.yaml`` of this source tree (or the installed share)."""
    here = Path(__file__).resolve().parent.parent / "config" / "controller.yaml"
    if here.is_file():
        return here
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory("geotruss_control")) / "config" / "controller.yaml"
    except Exception:  # noqa: BLE001 - no ament index: fall back to the source path
        return here
