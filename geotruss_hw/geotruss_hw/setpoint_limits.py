"""The limits a command must meet before the bridge sends it: shapes, finiteness, rate clamps.

A command with the wrong shapes or non-finite values is rejected as a whole (every module holds:
sending part of it would drive a shape nobody planned).  A command within shape is clamped per
channel to the configured member-rate and wheel-speed limits, and length targets to the stroke
less ``length_margin``; the clamped channels are reported so that the node can warn once per
change.  Stroke ends reached by the measured lengths are handled per cycle by the bridge, which
has the feedback.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from geotruss_core.truss.geometry import N_MEMBERS, N_WHEELS
from geotruss_hw.bridge_params import BridgeConfig
from geotruss_hw.bridge_values import FloatArray, ModuleSetpoints

__all__ = ["SetpointCheck", "limit_setpoints"]

BoolArray = NDArray[np.bool_]


@dataclass(frozen=True, eq=False)
class SetpointCheck:
    """A command as the bridge will apply it.

    applied: the clamped command, or HOLD for every module when ``problems`` is not empty;
    problems: why the command was rejected (empty: accepted); clamped: (25,) bool, the member
    (0-20) and wheel (21-24) channels the limits changed; rates (21,), speeds (4,): the command
    as requested (for the warning text).
    """

    applied: ModuleSetpoints
    problems: tuple[str, ...]
    clamped: BoolArray
    rates: FloatArray
    speeds: FloatArray


def _shape_problems(rates: FloatArray, speeds: FloatArray, targets: FloatArray | None) -> list[str]:
    problems = []
    if rates.shape != (N_MEMBERS,):
        problems.append(f"member_rates shape {rates.shape} != (21,)")
    if speeds.shape != (N_WHEELS,):
        problems.append(f"wheel_speeds shape {speeds.shape} != (4,)")
    if targets is not None and targets.shape != (N_MEMBERS,):
        problems.append(f"length_targets shape {targets.shape} != (21,)")
    if not problems:
        arrays = [rates, speeds] + ([] if targets is None else [targets])
        if not all(np.all(np.isfinite(a)) for a in arrays):
            problems.append("non-finite values")
    return problems


def limit_setpoints(cmd: ModuleSetpoints, config: BridgeConfig) -> SetpointCheck:
    """Validate ``cmd`` and clamp it to the limits of ``config``."""
    c, p = config, config.params
    rates = np.asarray(cmd.member_rates, dtype=float)
    speeds = np.asarray(cmd.wheel_speeds, dtype=float)
    targets = None if cmd.length_targets is None else np.asarray(cmd.length_targets, float)
    problems = _shape_problems(rates, speeds, targets)
    if problems:
        held = ModuleSetpoints(np.zeros(N_MEMBERS), np.zeros(N_WHEELS), stop=True)
        no_clamp = np.zeros(N_MEMBERS + N_WHEELS, dtype=bool)
        return SetpointCheck(held, tuple(problems), no_clamp, rates, speeds)
    clamped_rates = np.clip(rates, -c.member_rate_max, c.member_rate_max)
    clamped_speeds = np.clip(speeds, -c.wheel_speed_max, c.wheel_speed_max)
    mask = np.concatenate([clamped_rates != rates, clamped_speeds != speeds])
    if targets is not None:
        lo, hi = p.length_min + c.length_margin, p.length_max - c.length_margin
        clamped_targets = np.clip(targets, lo, hi)
        mask[:N_MEMBERS] |= clamped_targets != targets
        targets = clamped_targets
    applied = ModuleSetpoints(clamped_rates, clamped_speeds, bool(cmd.stop), targets)
    return SetpointCheck(applied, (), mask, rates, speeds)
