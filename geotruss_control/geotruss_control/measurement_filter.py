"""Command-predicted filter of the measured member lengths, low-pass of the member forces.

The primitive term is a one-step (deadbeat) correction: its member-rate demand is
(l_ref - l)/dt, so length noise of sd sigma becomes a rate demand of sd sigma/dt (0.2 mm at
50 Hz: 10 mm/s, above the 6.5 mm/s rate limit).  Fed the raw measurement, every member then
saturates and flips sign from cycle to cycle, and the bang-bang rates shake the statically
indeterminate four-wheel support (measured in the perturbed 0.075 m run: member-force swings of
+-10 N around a 43 N quasi-static load, the peak 54.2 N).  The controller therefore works on an
estimate l_hat predicted with the command it sent and corrected with the measurement::

    l_pred = l_hat + dt ldot_prev,   l_hat <- l_pred + alpha (l_meas - l_pred),
    alpha = 1 - exp(-dt / tau)

(a steady-state Kalman filter for a rate-commanded actuator): the commanded motion passes
without lag, measurement noise is reduced to sqrt(alpha / (2 - alpha)) of its sd, and a
mismatch between command and motion (servo lag, stall, compliance) is absorbed within tau.
Member forces, which have no such model, are low-passed with the same alpha.  The same filter
serves all three formulations; tau = 0 hands the raw measurement through.

tau = 1 s: what is left of the noise still reaches the deadbeat term at 1/dt, as a rate demand
of sd sigma sqrt(alpha / (2 - alpha)) / dt (0.2 mm: 2.2 mm/s at tau = 0.2 s, 1.0 mm/s at 1 s).
The members follow that jitter through their servos while the wheels hold the floor, and in the
perturbed 0.075 m scenario it made the wheels creep sideways (largest slip of a wheel in P1-P2
of ``perturbed_no_yaw``, ROS-free loop: 3.5 mm at tau = 0.2 s, 2.4 mm at 1 s).  The price is a
slower correction of a command mismatch (a stalled member's estimate runs ahead by about
tau * rate).

"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from geotruss_core.step_plan import TrussStateSample
from geotruss_core.truss.geometry import N_MEMBERS, FloatArray

from .config import ControllerConfig

__all__ = ["MeasurementFilter"]


class MeasurementFilter:
    """Command-predicted filter of the member lengths and low-pass of the member forces
    (see the module docstring).

    :meth:`update` is called once per control cycle with the latest state and the member rates
    commanded in the previous cycle; it returns the state with ``lengths`` and ``forces``
    replaced by their estimates (nodes, contacts and the rest unchanged).  The first sample,
    a sample whose stamp goes back or jumps by more than ``max_gap_s``, and every cycle after
    :meth:`reset` start from the raw measurement.  A cycle without a new sample (same stamp)
    only predicts.
    """

    def __init__(self, config: ControllerConfig, max_gap_s: float | None = None) -> None:
        self.config = config
        self.max_gap_s = max_gap_s
        self.reset()

    def reset(self) -> None:
        self._lengths: FloatArray | None = None
        self._forces: FloatArray | None = None
        self._stamp: float | None = None

    def set_config(self, config: ControllerConfig) -> None:
        self.config = config

    @property
    def alpha(self) -> float:
        """Measurement gain per cycle (1 = raw measurement)."""
        tau = self.config.state_filter_time_constant
        return 1.0 if tau <= 0.0 else -math.expm1(-self.config.dt / tau)

    def update(self, state: TrussStateSample, member_rates: FloatArray) -> TrussStateSample:
        a = self.alpha
        if a >= 1.0:
            self.reset()
            return state
        lm = np.asarray(state.lengths, dtype=float)
        fm = np.asarray(state.forces, dtype=float)
        if fm.shape != (N_MEMBERS,) or not np.all(np.isfinite(fm)):
            fm = np.zeros(N_MEMBERS) if self._forces is None else self._forces
        stamp = float(state.stamp)
        gap = self.max_gap_s if self.max_gap_s is not None else 5.0 * self.config.dt
        l_hat, f_hat, last = self._lengths, self._forces, self._stamp
        if l_hat is None or f_hat is None or last is None or not 0.0 <= stamp - last <= gap:
            l_hat, f_hat = lm.copy(), fm.copy()
        else:
            pred = l_hat + self.config.dt * np.asarray(member_rates, dtype=float)
            if stamp == last:  # no new measurement this cycle: predict only
                l_hat = pred
            else:
                l_hat = pred + a * (lm - pred)
                f_hat = f_hat + a * (fm - f_hat)
        self._lengths, self._forces, self._stamp = l_hat, f_hat, stamp
        return _with_estimates(state, l_hat.copy(), f_hat.copy())


_STATE_FIELDS = tuple(f.name for f in dataclasses.fields(TrussStateSample) if f.init)


def _with_estimates(
    state: TrussStateSample, lengths: FloatArray, forces: FloatArray
) -> TrussStateSample:
    """``dataclasses.replace(state, lengths=lengths, forces=forces)`` without its per-call scan
    of the fields (a subclass of TrussStateSample goes through dataclasses.replace)."""
    if type(state) is not TrussStateSample:
        return dataclasses.replace(state, lengths=lengths, forces=forces)
    kw = {name: getattr(state, name) for name in _STATE_FIELDS}
    kw["lengths"], kw["forces"] = lengths, forces
    return TrussStateSample(**kw)
