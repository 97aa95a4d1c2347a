"""Parameters of the ``hw_bridge`` node: the schema and the bridge's typed configuration.

:data:`SCHEMA` is the one description of the parameters (types, defaults, ranges, units); the
launcher checks ``config/hw_bridge.yaml`` with it before any process starts, the node declares
its ROS parameters and refuses a bad ``ros2 param set`` with it, and :class:`BridgeConfig`
checks every field with it.  Importing this module imports no rclpy and no python-can bus.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

from can.interfaces import VALID_INTERFACES

from geotruss_core.param_schema import Param, ParamError, Schema
from geotruss_core.truss.geometry import DEFAULT_PARAMS, TrussParams
from geotruss_hw.errors import ConfigError

__all__ = ["NODE_ONLY_PARAMS", "SCHEMA", "VALID_BITRATES", "BridgeConfig"]

VALID_BITRATES = (10_000, 20_000, 50_000, 100_000, 125_000, 250_000, 500_000, 800_000, 1_000_000)
_P = DEFAULT_PARAMS

#: Parameters of the ``hw_bridge`` node (``config/hw_bridge.yaml``).  The launcher, the node's
#: declaration and its on-set-parameters callback, and :class:`BridgeConfig` all check with it.
SCHEMA = Schema(
    "hw_bridge",
    {
        "interface": Param(
            str,
            "socketcan",
            choices=tuple(sorted(VALID_INTERFACES)),
            description="python-can interface: socketcan on the robot, virtual in tests",
        ),
        "channel": Param(str, "can0", description="python-can channel (SocketCAN interface name)"),
        "bitrate": Param(
            int,
            1_000_000,
            choices=VALID_BITRATES,
            unit="bit/s",
            description="bus bit rate (socketcan: set on the link with `ip link`, not here)",
        ),
        "rate_hz": Param(float, 50.0, min=1.0, max=500.0, unit="Hz", description="cycle rate"),
        "heartbeat_hz": Param(
            float, 10.0, min=0.5, max=100.0, unit="Hz", description="bridge heartbeat rate"
        ),
        "member_rate_max": Param(
            float,
            _P.member_rate_max,
            min=0.0,
            max=_P.member_rate_unloaded,
            min_open=True,
            unit="m/s",
            description="member rate commands are clamped to +-this",
        ),
        "wheel_speed_max": Param(
            float,
            _P.wheel_speed_max,
            min=0.0,
            max=_P.wheel_speed_max,
            min_open=True,
            unit="rad/s",
            description="wheel speed commands are clamped to +-this",
        ),
        "length_margin": Param(
            float,
            0.001,  # below the planner's 2 mm stroke margin, so planned motion is never clamped
            min=0.0,
            max=0.25 * _P.stroke,
            unit="m",
            description="no outward member motion closer than this to a stroke end",
        ),
        "heartbeat_timeout_periods": Param(
            int, 15, min=2, max=500, description="periods without a heartbeat: module silent"
        ),
        "feedback_timeout_periods": Param(
            int, 10, min=2, max=500, description="periods without valid feedback: feedback lost"
        ),
        "command_timeout_periods": Param(
            int, 3, min=1, max=500, description="periods without a command: modules told to hold"
        ),
        "stuck_periods": Param(
            int, 25, min=5, max=5000, description="window of the stuck-member test [periods]"
        ),
        "stuck_min_rate": Param(
            float,
            0.001,
            min=0.0,
            max=_P.member_rate_max,
            min_open=True,
            unit="m/s",
            description="stuck test: commanded |rate| at least this over the whole window",
        ),
        "stuck_fraction": Param(
            float,
            0.25,
            min=0.0,
            max=1.0,
            description="stuck: encoder moved less than this share of the commanded travel",
        ),
        "overcurrent_force": Param(
            float,
            1.2 * _P.member_force_max,
            min=0.0,
            max=10.0 * _P.member_force_max,
            min_open=True,
            unit="N",
            description="member force estimate above this: over-current fault",
        ),
        "overcurrent_torque": Param(
            float,
            1.2 * _P.wheel_torque_max,
            min=0.0,
            max=10.0 * _P.wheel_torque_max,
            min_open=True,
            unit="N m",
            description="wheel torque estimate above this: over-current fault",
        ),
        "garbled_limit": Param(
            int, 5, min=0, max=10_000, description="more garbled frames in 1 s: latched fault"
        ),
        "enable_grace_periods": Param(
            int, 10, min=1, max=500, description="module state checks wait this long after enable"
        ),
        "reopen_backoff_min": Param(
            float, 0.1, min=0.001, max=60.0, unit="s", description="first bus reopen delay"
        ),
        "reopen_backoff_max": Param(
            float, 2.0, min=0.001, max=600.0, unit="s", description="longest bus reopen delay"
        ),
        # Node-only parameters (not in BridgeConfig).
        "autostart": Param(
            bool, True, description="configure and activate at start (no lifecycle manager)"
        ),
        "emulate": Param(
            bool,
            False,
            description="host the 25 emulated modules in-process on the same bus (tests, HIL)",
        ),
        "physics": Param(
            str,
            "",
            description=(
                "with emulate: 'module:factory' of a zero-argument callable returning the "
                "emulator's PhysicsBackend (hardware-in-the-loop); empty: ideal lead screws"
            ),
        ),
        "frame_id": Param(
            str, "odom", description="frame_id of truss_state (the estimator's odom, REP-105)"
        ),
        "sensor_model": Param(
            bool,
            True,
            description="with emulate: the emulated modules report through the sensor model "
            "(noise, bias, quantisation, latency of geotruss_hw.sensor_model); false: exact",
        ),
        "sensor_seed": Param(
            int, 0, min=0, max=2**31 - 1, description="with emulate: the sensor model's seed"
        ),
        "can_log": Param(
            str,
            "",
            description=(
                "write every CAN frame on the bus to this file (.log: candump -L format; .asc, "
                ".blf, .csv), opened at configure; empty: no log"
            ),
        ),
        "diagnostics_rate_hz": Param(
            float, 2.0, min=0.1, max=50.0, unit="Hz", description="periodic /diagnostics rate"
        ),
    },
)

NODE_ONLY_PARAMS = (
    "autostart",
    "emulate",
    "physics",
    "frame_id",
    "diagnostics_rate_hz",
    "can_log",
    "sensor_model",
    "sensor_seed",
)


@dataclass(frozen=True)
class BridgeConfig:
    """Bridge parameters (the node's ROS parameters of the same names, checked by SCHEMA)."""

    interface: str = "socketcan"  # python-can interface: socketcan on the robot, virtual in tests
    channel: str = "can0"
    bitrate: int = 1_000_000  # bit/s (socketcan ignores it: set with `ip link`)
    rate_hz: float = 50.0  # set-point / supervision rate
    heartbeat_hz: float = 10.0  # bridge heartbeat rate
    member_rate_max: float = DEFAULT_PARAMS.member_rate_max  # m/s, command clamp
    wheel_speed_max: float = DEFAULT_PARAMS.wheel_speed_max  # rad/s, command clamp
    length_margin: float = 0.001  # m, no outward motion closer than this to a stroke end
    heartbeat_timeout_periods: int = 15  # > this many periods without a heartbeat: silent
    feedback_timeout_periods: int = 10  # > this many periods without valid feedback: lost
    command_timeout_periods: int = 3  # > this many periods without a command: HOLD
    stuck_periods: int = 25  # window of the stuck-member test
    stuck_min_rate: float = 0.001  # m/s, commanded |rate| the stuck test needs
    stuck_fraction: float = 0.25  # stuck: moved less than this share of the commanded travel
    overcurrent_force: float = 1.2 * DEFAULT_PARAMS.member_force_max  # N
    overcurrent_torque: float = 1.2 * DEFAULT_PARAMS.wheel_torque_max  # N m
    garbled_limit: int = 5  # more garbled frames than this within 1 s: latched fault
    enable_grace_periods: int = 10  # after enable/reset, module state checks wait this long
    reopen_backoff_min: float = 0.1  # s
    reopen_backoff_max: float = 2.0  # s
    params: TrussParams = DEFAULT_PARAMS

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "params":
                continue
            value = getattr(self, f.name)
            if SCHEMA.params[f.name].base == "float" and type(value) is int:
                object.__setattr__(self, f.name, float(value))  # 1 -> 1.0 for Python callers
            try:
                SCHEMA.check_value(f.name, getattr(self, f.name), f"BridgeConfig.{f.name}")
            except ParamError as err:
                raise ConfigError(str(err)) from err
        if self.reopen_backoff_max < self.reopen_backoff_min:
            raise ConfigError(
                f"reopen_backoff_max ({self.reopen_backoff_max} s) must be >= "
                f"reopen_backoff_min ({self.reopen_backoff_min} s)"
            )

    @property
    def period(self) -> float:
        return 1.0 / self.rate_hz

    def with_(self, **changes: Any) -> BridgeConfig:
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        values.update(changes)
        return BridgeConfig(**values)

    @classmethod
    def from_params(
        cls, values: dict[str, Any], params: TrussParams = DEFAULT_PARAMS
    ) -> BridgeConfig:
        """From checked parameter values (node-only parameters are ignored)."""
        names = {f.name for f in fields(cls)} - {"params"}
        return cls(**{k: v for k, v in values.items() if k in names}, params=params)
