"""What the bridge knows about each module, and the checks that stop motion when a module fails.

The bridge keeps one :class:`ModuleTrack` per module (heartbeat and feedback times, the last
valid feedback, garbled-frame and sequence counts, the stuck-test window).  Each cycle,
:func:`module_findings` and :func:`stuck_findings` compare the tracks with the limits of
:class:`~geotruss_hw.bridge_params.BridgeConfig` and return what they found; the bridge latches
every finding (all motion stops until a reset), so the checks themselves have no side effect on
the fault state.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

from geotruss_hw.bridge_params import BridgeConfig
from geotruss_hw.bridge_values import FloatArray, ModuleReport
from geotruss_hw.fault_events import FaultCode
from geotruss_hw.protocol import (
    MEMBER_NODE_IDS,
    MemberFeedback,
    ModuleFault,
    ModuleState,
    WheelFeedback,
    member_index,
    module_name,
)

__all__ = ["Finding", "ModuleTrack", "module_findings", "module_report", "stuck_findings"]

#: Module states that mean "not driving" while the bridge has enabled it: rebooted or e-stopped
#: locally.
_NOT_DRIVING = (ModuleState.DISABLED, ModuleState.BOOT, ModuleState.ESTOP)


@dataclass
class ModuleTrack:
    """Bridge-side bookkeeping of one module (mutable; owned by the bridge)."""

    node_id: int
    last_heartbeat: float = -math.inf
    last_feedback: float = -math.inf
    heartbeat_seen: bool = False
    feedback: MemberFeedback | WheelFeedback | None = None
    state: ModuleState | None = None
    counter: int | None = None
    garbled: int = 0
    garbled_times: deque[float] = field(default_factory=deque)
    last_garbled_report: float = -math.inf
    sequence_errors: int = 0
    stuck_window: deque[tuple[float, float]] = field(default_factory=deque)  # (cmd rate, pos)


@dataclass(frozen=True)
class Finding:
    """A fault a check found in one module: latched by the bridge."""

    code: FaultCode
    node_id: int
    message: str


def module_findings(
    tracks: Iterable[ModuleTrack], config: BridgeConfig, now: float, check_states: bool
) -> Iterator[Finding]:
    """Timeouts, over-current, module faults and (with ``check_states``: enabled, no e-stop,
    past the enable grace period) modules that report they are not driving, in module order."""
    for t in tracks:
        yield from _timeouts(t, config, now)
        fb = t.feedback
        if fb is None:
            continue
        yield from _load_and_faults(t.node_id, fb, config)
        if check_states and fb.status.state in _NOT_DRIVING:
            yield Finding(
                FaultCode.MODULE_DISABLED,
                t.node_id,
                f"module reports {fb.status.state.name} while enabled (rebooted or "
                "e-stopped locally)",
            )


def _timeouts(t: ModuleTrack, c: BridgeConfig, now: float) -> Iterator[Finding]:
    if now - t.last_heartbeat > c.heartbeat_timeout_periods * c.period + 1e-9:
        yield Finding(
            FaultCode.MODULE_SILENT,
            t.node_id,
            f"no heartbeat for {now - t.last_heartbeat:.3f} s "
            f"(> {c.heartbeat_timeout_periods} periods): all motion stopped",
        )
    if now - t.last_feedback > c.feedback_timeout_periods * c.period + 1e-9:
        yield Finding(
            FaultCode.FEEDBACK_LOST,
            t.node_id,
            f"no valid feedback for {now - t.last_feedback:.3f} s "
            f"(> {c.feedback_timeout_periods} periods): all motion stopped",
        )


def _load_and_faults(
    n: int, fb: MemberFeedback | WheelFeedback, c: BridgeConfig
) -> Iterator[Finding]:
    faults = fb.status.faults
    member = isinstance(fb, MemberFeedback)
    load = fb.force if isinstance(fb, MemberFeedback) else fb.torque
    limit = c.overcurrent_force if member else c.overcurrent_torque
    if faults & ModuleFault.OVER_CURRENT or abs(load) > limit:
        unit = "N" if member else "N m"
        yield Finding(
            FaultCode.OVER_CURRENT,
            n,
            f"load estimate {load:+.2f} {unit} (limit {limit:.2f}), module fault bits "
            f"{faults!r}: all motion stopped",
        )
    other = faults & ~ModuleFault.OVER_CURRENT
    if other or fb.status.state == ModuleState.FAULT:
        yield Finding(
            FaultCode.MODULE_FAULT,
            n,
            f"module state {fb.status.state.name}, fault bits {faults!r}",
        )


def stuck_findings(
    tracks: dict[int, ModuleTrack], rates_sent: FloatArray, config: BridgeConfig
) -> Iterator[Finding]:
    """Members that were commanded one way for the whole window and did not move.

    Each member's window holds (rate sent last period, encoder now) pairs, so a rate is compared
    with the motion it caused; this appends this cycle's pair to every window.
    """
    c = config
    for n in MEMBER_NODE_IDS:
        t = tracks[n]
        fb = t.feedback
        if not isinstance(fb, MemberFeedback):
            t.stuck_window.clear()
            continue
        t.stuck_window.append((float(rates_sent[member_index(n)]), fb.position))
        while len(t.stuck_window) > c.stuck_periods:
            t.stuck_window.popleft()
        if len(t.stuck_window) < c.stuck_periods:
            continue
        cmds = [r for r, _ in t.stuck_window]
        one_way = all(r >= c.stuck_min_rate for r in cmds) or all(
            r <= -c.stuck_min_rate for r in cmds
        )
        if not one_way:
            continue
        expected = sum(abs(r) for r in cmds[1:]) * c.period
        moved = abs(t.stuck_window[-1][1] - t.stuck_window[0][1])
        if moved < c.stuck_fraction * expected:
            yield Finding(
                FaultCode.STUCK,
                n,
                f"commanded {expected * 1e3:.2f} mm over {c.stuck_periods} periods, encoder "
                f"moved {moved * 1e3:.3f} mm: all motion stopped",
            )


def module_report(t: ModuleTrack, now: float) -> ModuleReport:
    """What the bridge knows about the module of ``t`` at ``now`` (ages inf, values nan: never)."""
    fb = t.feedback
    if fb is None:
        position = velocity = math.nan
    elif isinstance(fb, MemberFeedback):
        position, velocity = fb.position, fb.velocity
    else:
        position, velocity = fb.angle, fb.speed
    return ModuleReport(
        node_id=t.node_id,
        name=module_name(t.node_id),
        state=t.state,
        faults=fb.status.faults if fb is not None else ModuleFault.NONE,
        heartbeat_age=now - t.last_heartbeat if t.heartbeat_seen else math.inf,
        feedback_age=now - t.last_feedback if fb is not None else math.inf,
        garbled=t.garbled,
        sequence_errors=t.sequence_errors,
        position=position,
        velocity=velocity,
    )
