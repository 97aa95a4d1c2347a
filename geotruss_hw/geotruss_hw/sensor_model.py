"""What the real sensors would give: member force estimates from motor current, encoders, wheel
angle and speed, and the latency to the bridge.  ROS-free, deterministic for a given seed.

Figures assumed (1-sigma unless stated; why each one):

member force from motor current (rated thrust 54 N, trip 1.3 x 54 = 70 N)
    white noise 0.6 N per 50 Hz sample: current-sense noise about 1 % of the full-scale current
        after the driver's own filter, at 54 N full scale;
    bias 0.8 N per member, constant over a run: what is left of the lead screw's drag (3-5 N
        uncalibrated) after the calibration of docs/ROBOT.md, about 20 % of it;
    gain error 3 % per member: torque-constant spread and winding temperature;
    friction residual 0.5 N opposing the motion while the member moves (Coulomb drag not
        captured by the calibration; sign of the length rate);
    quantisation 0.05 N: a 12-bit current ADC over +-70 N is 0.034 N, rounded up (the DBC's
        0.01 N LSB is finer and is applied after it).
member encoder
    quantisation 5 um (the DBC position LSB, one lead-screw encoder count) and a homing offset
    of 0.05 mm per member (repeatability of homing on the end stop).
wheel
    angle quantisation 2 pi / 4096 rad (12-bit magnetic encoder), then the DBC's 1e-4 rad LSB,
    reported mod 2 pi; speed noise 0.005 rad/s and the DBC's 0.001 rad/s LSB.
latency
    1 control period (20 ms at 50 Hz): the module samples, its frame crosses the bus and the
    bridge reads it at its next tick.  ``latency_periods`` sets it.

Each figure is a field of :class:`SensorFigures`; :meth:`SensorFigures.ideal` is the model with
every error off (for tests of the estimator's own error).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, fields, replace

import numpy as np
from numpy.typing import NDArray

from geotruss_core.truss.geometry import N_MEMBERS, N_WHEELS, FloatArray

from .state_estimation.types import BusMeasurement, StateEstimationError, checked_array

FORCE_RANGE = 327.67  # N, DBC Force signal range
FORCE_LSB = 0.01  # N, DBC
POSITION_LSB = 5e-6  # m, DBC
WHEEL_ANGLE_LSB = 1e-4  # rad, DBC
WHEEL_SPEED_LSB = 0.001  # rad/s, DBC


@dataclass(frozen=True)
class SensorFigures:
    """Error figures of the bus measurements (see the module docstring for the reasons)."""

    force_noise: float = 0.6  # N, white, per sample
    force_bias: float = 0.8  # N, per member, constant
    force_gain: float = 0.03  # -, per member, constant
    force_friction: float = 0.5  # N, opposing the motion while moving
    force_quantum: float = 0.05  # N, current ADC
    moving_rate: float = 1e-5  # m/s, |length rate| above which the friction residual acts
    encoder_quantum: float = 5e-6  # m
    homing_offset: float = 5e-5  # m, per member, constant
    wheel_counts: int = 4096  # counts per revolution
    wheel_speed_noise: float = 0.005  # rad/s
    latency_periods: int = 1  # control periods

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not np.isfinite(v) or v < 0:
                raise StateEstimationError(
                    f"SensorFigures.{f.name} must be finite and >= 0, got {v}"
                )
        if self.wheel_counts < 1:
            raise StateEstimationError(f"wheel_counts must be >= 1, got {self.wheel_counts}")

    @staticmethod
    def ideal() -> SensorFigures:
        """No noise, bias, gain error, friction or homing offset; bus quantisation only."""
        return SensorFigures(0.0, 0.0, 0.0, 0.0, 0.0, 1e-5, 0.0, 0.0, 1 << 30, 0.0, 0)

    def with_(self, **changes: object) -> SensorFigures:
        return replace(self, **changes)  # type: ignore[arg-type]


@dataclass(frozen=True)
class TruthSample:
    """The true state the sensors see: stamp [s]; lengths (21,) m; tensions (21,) N (+ tension);
    rates (21,) m/s; wheel_angles (4,) rad, unwrapped; wheel_speeds (4,) rad/s."""

    stamp: float
    lengths: FloatArray
    tensions: FloatArray
    rates: FloatArray
    wheel_angles: FloatArray
    wheel_speeds: FloatArray

    def __post_init__(self) -> None:
        sizes = (
            ("lengths", N_MEMBERS),
            ("tensions", N_MEMBERS),
            ("rates", N_MEMBERS),
            ("wheel_angles", N_WHEELS),
            ("wheel_speeds", N_WHEELS),
        )
        for name, n in sizes:
            object.__setattr__(self, name, checked_array(name, getattr(self, name), (n,)))


def _quantise(x: NDArray[np.float64], q: float) -> NDArray[np.float64]:
    return np.round(x / q) * q if q > 0 else x


class SensorModel:
    """Truth -> BusMeasurement, with the figures' errors, drawn from ``seed``.

    The constant errors (bias, gain, homing offset) are drawn once at construction: one robot.
    :meth:`measure` returns the measurement that reaches the bridge at this period, i.e. the one
    taken ``latency_periods`` samples ago (the first samples repeat the oldest one).
    """

    def __init__(self, figures: SensorFigures | None = None, seed: int = 0) -> None:
        self.figures = SensorFigures() if figures is None else figures
        self._rng = np.random.default_rng(seed)
        f = self.figures
        self.force_bias = self._rng.normal(0.0, f.force_bias, N_MEMBERS)
        self.force_gain = self._rng.normal(0.0, f.force_gain, N_MEMBERS)
        self.homing_offset = self._rng.normal(0.0, f.homing_offset, N_MEMBERS)
        self._queue: deque[BusMeasurement] = deque(maxlen=f.latency_periods + 1)

    def sample(self, truth: TruthSample) -> BusMeasurement:
        """The measurement taken at ``truth.stamp`` (no latency), stamped with it."""
        f = self.figures
        rng = self._rng
        moving = np.abs(truth.rates) > f.moving_rate
        force = (1.0 + self.force_gain) * truth.tensions + self.force_bias
        force -= f.force_friction * np.sign(truth.rates) * moving
        force += rng.normal(0.0, f.force_noise, N_MEMBERS) if f.force_noise else 0.0
        force = _quantise(_quantise(force, f.force_quantum), FORCE_LSB)
        force = np.clip(force, -FORCE_RANGE, FORCE_RANGE)
        lengths = _quantise(truth.lengths + self.homing_offset, max(f.encoder_quantum, 0.0))
        lengths = _quantise(lengths, POSITION_LSB)
        angle_q = 2.0 * np.pi / f.wheel_counts
        angles = _quantise(
            np.mod(_quantise(truth.wheel_angles, angle_q), 2 * np.pi), WHEEL_ANGLE_LSB
        )
        speeds = truth.wheel_speeds + (
            rng.normal(0.0, f.wheel_speed_noise, N_WHEELS) if f.wheel_speed_noise else 0.0
        )
        speeds = _quantise(speeds, WHEEL_SPEED_LSB)
        return BusMeasurement(truth.stamp, lengths, force, angles, speeds)

    def measure(self, truth: TruthSample) -> BusMeasurement:
        """The measurement the bridge holds at ``truth.stamp``: taken latency_periods ago."""
        self._queue.append(self.sample(truth))
        old = self._queue[0]
        return BusMeasurement(
            truth.stamp, old.lengths, old.forces, old.wheel_angles, old.wheel_speeds, old.force_ok
        )
