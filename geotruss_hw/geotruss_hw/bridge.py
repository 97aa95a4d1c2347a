"""Hardware bridge core (no ROS): module set-points to CAN frames, CAN feedback to truss state.

:class:`HardwareBridge` is driven by its owner (the lifecycle node, or a test) through
:meth:`~HardwareBridge.set_command` and one :meth:`~HardwareBridge.cycle` per 50 Hz period, with
the time passed in, so it is deterministic under test.  Per cycle it

1. drains the received frames and decodes them: a frame with an unknown id, a wrong length, an
   undefined enum value or an implausible value is *garbled* (counted, reported, never raised);
   a feedback frame whose alive counter is out of sequence is counted and its values not used
   (together these reject ~98 % of random 8-byte member-feedback payloads; CAN's own CRC-15
   already rejects corruption on the wire);
2. supervises the modules: heartbeat and feedback timeouts, stuck members (commanded motion, no
   encoder change), over-current, module faults, bursts of garbled frames;
3. sends one set-point per module (HOLD for every module when motion is not allowed or no command
   arrived for ``command_timeout_periods``), the bridge heartbeat, and the e-stop frame while an
   e-stop is latched;
4. builds a :class:`StateSample` when every module has fresh feedback: pin-to-pin lengths from the
   encoders (0.342 m + extension + 2 hub offsets) and node positions through forward kinematics;
5. runs the state estimator on it (:mod:`geotruss_hw.bridge_estimation`, started per climb by
   :meth:`~HardwareBridge.start_estimation`): the truss state in odom with each field's source
   and validity.  An estimator error is a reported fault (``estimator_failed``, not latched: the
   state goes out flagged invalid, and the controller holds on it).

Safety policy.  Faults that stop motion are *latched*: every module holds until :meth:`reset`
succeeds (it refuses while the cause persists).  Latched: e-stop, silent module, lost feedback,
stuck member, over-current, module fault, module not enabled, garbled-frame burst, bus error /
bus-off.  Not latched (reported, motion continues or resumes by itself): clamped command, single
garbled frame, command timeout (HOLD until commands return), FK failure.

Bus errors (python-can exceptions, error frames flagged bus-off) are wrapped into
:class:`BusError`, reported, the bus is closed and reopened with exponential backoff.

The module checks are :mod:`geotruss_hw.module_supervision`, the command limits
:mod:`geotruss_hw.setpoint_limits`; this class owns the bus, the fault state and the cycle.
"""

from __future__ import annotations

import errno
import math
from collections.abc import Callable
from typing import Any

import can
import numpy as np

from geotruss_core.truss.geometry import N_MEMBERS, N_WHEELS, nominal_nodes
from geotruss_hw.bridge_estimation import BridgeEstimation, EstimationOutcome
from geotruss_hw.bridge_params import BridgeConfig
from geotruss_hw.bridge_values import (
    BridgeStatus,
    CycleResult,
    FloatArray,
    ModuleSetpoints,
    StateSample,
)
from geotruss_hw.errors import BusError, ProtocolError
from geotruss_hw.fault_events import FaultCode, FaultEvent, Severity
from geotruss_hw.forward_kinematics import FKFunction, load_forward_kinematics
from geotruss_hw.module_supervision import (
    ModuleTrack,
    module_findings,
    module_report,
    stuck_findings,
)
from geotruss_hw.protocol import (
    FEEDBACK_BASE,
    HEARTBEAT_BASE,
    MEMBER_NODE_IDS,
    MODULE_NODE_IDS,
    NODE_ID_MASK,
    WHEEL_NODE_IDS,
    Codec,
    Enable,
    EStop,
    EStopCommand,
    Frame,
    Heartbeat,
    MemberFeedback,
    MemberMode,
    MemberSetpoint,
    ModuleState,
    WheelFeedback,
    WheelMode,
    WheelSetpoint,
    is_member,
    member_index,
    module_name,
    wheel_index,
)
from geotruss_hw.setpoint_limits import BoolArray, limit_setpoints
from geotruss_hw.state_estimation import EstimatorConfig

__all__ = ["BusFactory", "HardwareBridge"]


BusFactory = Callable[[], can.BusABC]


def _is_tx_overflow(err: BaseException) -> bool:
    """A full transmit queue (ENOBUFS, or python-can's 'Transmit buffer full'), as opposed to
    a bus that is down."""
    code = getattr(err, "error_code", None) or getattr(err, "errno", None)
    return code == errno.ENOBUFS or "buffer full" in str(err).lower()


_ERROR_FRAME_BUSOFF = 0x40  # linux/can/error.h CAN_ERR_BUSOFF
_MAX_FRAMES_PER_CYCLE = 2000


class HardwareBridge:
    """ROS-free core of the hardware bridge.  Not thread-safe: call from one thread."""

    def __init__(
        self,
        config: BridgeConfig,
        bus_factory: BusFactory | None = None,
        fk: FKFunction | None = None,
    ) -> None:
        self.config = config
        self._factory = bus_factory if bus_factory is not None else self._default_factory
        self._fk: FKFunction = fk if fk is not None else load_forward_kinematics()
        self.codec = Codec()
        p = config.params
        self._ext_max = p.length_max - p.length_min
        self.bus: can.BusABC | None = None
        self._tracks = {n: ModuleTrack(n) for n in MODULE_NODE_IDS}
        self._latched: dict[tuple[FaultCode, int | None], FaultEvent] = {}
        self._warnings: dict[tuple[FaultCode, int | None], FaultEvent] = {}
        self._events: list[FaultEvent] = []
        self._estop = False
        self._enabled = False
        self._grace_until = -math.inf
        self._command: ModuleSetpoints | None = None
        self._command_time = -math.inf
        self._clamped_channels: frozenset[int] = frozenset()
        self._nodes = nominal_nodes(p)
        self._cycle_count = 0
        self._sp_counter = 0
        self._hb_counter = 0
        self._estop_seq = 0
        self._backoff = config.reopen_backoff_min
        self._next_reopen = math.inf
        self._bus_ok_since = -math.inf
        self._now = 0.0
        self._last_error_report = -math.inf
        self._last_overflow_report = -math.inf
        self._overflow_in_cycle = False
        self._overflow_streak = 0
        self.last_sent_rates = np.zeros(N_MEMBERS)
        self.last_sent_speeds = np.zeros(N_WHEELS)
        self.estimation = BridgeEstimation()
        self._expected_surfaces: tuple[int, int, int, int] | None = None
        self.counters: dict[str, int] = {
            k: 0
            for k in (
                "cycles",
                "frames_tx",
                "frames_rx",
                "garbled",
                "sequence_errors",
                "error_frames",
                "bus_errors",
                "tx_overflows",
                "reopen_attempts",
                "reopens",
                "commands",
                "commands_clamped",
                "commands_invalid",
                "command_timeouts",
                "estops",
                "fk_failures",
                "samples",
                "estimates",
                "estimator_errors",
            )
        }

    # -- bus ------------------------------------------------------------------------------

    def _default_factory(self) -> can.BusABC:
        c = self.config
        kwargs: dict[str, Any] = {"interface": c.interface, "channel": c.channel}
        if c.interface != "socketcan":  # socketcan's bit rate is set on the link (ip link)
            kwargs["bitrate"] = c.bitrate
        return can.Bus(**kwargs)

    @property
    def bus_open(self) -> bool:
        return self.bus is not None

    def open(self, now: float) -> None:
        """Open the bus (raises :class:`BusError` if it cannot be opened)."""
        self._now = now
        if self.bus is not None:
            return
        try:
            self.bus = self._factory()
        except (can.CanError, OSError, ValueError, ImportError) as err:
            raise BusError(
                f"cannot open CAN bus {self.config.interface}:{self.config.channel}: {err}"
            ) from err
        self._bus_ok_since = now
        self._next_reopen = math.inf
        self._restart_supervision(now)

    def close(self, now: float) -> None:
        """Tell every module to hold and disable (best effort), then close the bus."""
        self._now = now
        if self.bus is not None:
            self._send_hold_all()
            self._send(Enable(0, enable=False))
        self._enabled = False
        self._shutdown_bus()
        self._next_reopen = math.inf

    def _shutdown_bus(self) -> None:
        bus, self.bus = self.bus, None
        if bus is not None:
            try:
                bus.shutdown()
            except (can.CanError, OSError):
                pass

    def _bus_failure(self, code: FaultCode, err: BaseException | str) -> None:
        """Report a bus failure, close the bus and schedule a reopen with backoff."""
        if isinstance(err, BaseException):
            wrapped = BusError(f"{type(err).__name__}: {err}")
            wrapped.__cause__ = err
            text = str(wrapped)
        else:
            text = err
        self.counters["bus_errors"] += 1
        self._latch(code, None, f"{text}; motion stopped, reopening in {self._backoff:.2f} s")
        self._shutdown_bus()
        self._next_reopen = self._now + self._backoff
        self._backoff = min(2.0 * self._backoff, self.config.reopen_backoff_max)

    def _try_reopen(self, now: float) -> None:
        if now < self._next_reopen:
            return
        self.counters["reopen_attempts"] += 1
        try:
            self.bus = self._factory()
        except (can.CanError, OSError, ValueError, ImportError) as err:
            self._next_reopen = now + self._backoff
            self._emit(
                FaultCode.BUS_ERROR,
                Severity.ERROR,
                f"reopen failed ({type(err).__name__}: {err}); next try in {self._backoff:.2f} s",
            )
            self._backoff = min(2.0 * self._backoff, self.config.reopen_backoff_max)
            return
        self.counters["reopens"] += 1
        self._next_reopen = math.inf
        self._bus_ok_since = now
        self._restart_supervision(now)
        self._emit(
            FaultCode.BUS_RECOVERED,
            Severity.WARN,
            "bus reopened; modules held until reset",
        )

    def _restart_supervision(self, now: float) -> None:
        """Give every module a fresh timeout budget (after open / reopen / reset)."""
        for t in self._tracks.values():
            t.last_heartbeat = now
            t.last_feedback = now
            t.garbled_times.clear()
            t.stuck_window.clear()
            t.counter = None
        self._grace_until = now + self.config.enable_grace_periods * self.config.period

    def _send(self, frame: Frame) -> bool:
        if self.bus is None:
            return False
        try:
            msg = self.codec.encode(frame)
        except ProtocolError as err:  # a bug, not a bus fault: report, keep going
            self._emit(FaultCode.COMMAND_INVALID, Severity.ERROR, f"cannot encode: {err}")
            return False
        try:
            self.bus.send(msg, timeout=0.0)
        except (can.CanError, OSError) as err:
            if _is_tx_overflow(err):
                self._tx_overflow(err)
            else:
                self._bus_failure(FaultCode.BUS_ERROR, err)
            return False
        self.counters["frames_tx"] += 1
        return True

    def _tx_overflow(self, err: BaseException) -> None:
        """Transmit queue full: the frame is dropped (the next period resends every set-point,
        and the modules hold after 100 ms without one).  Persisting overflow is a bus error."""
        self.counters["tx_overflows"] += 1
        self._overflow_in_cycle = True
        if self._now - self._last_overflow_report >= 1.0:
            self._last_overflow_report = self._now
            self._emit(
                FaultCode.TX_OVERFLOW,
                Severity.WARN,
                f"transmit queue full ({err}); frame dropped ({self.counters['tx_overflows']} so "
                "far). On SocketCAN raise the queue: ip link set can0 txqueuelen 1000",
            )

    # -- events -----------------------------------------------------------------------------

    def _emit(
        self, code: FaultCode, severity: Severity, message: str, node: int | None = None
    ) -> FaultEvent:
        ev = FaultEvent(self._now, code, severity, message, node, latched=False)
        self._events.append(ev)
        return ev

    def _latch(self, code: FaultCode, node: int | None, message: str) -> None:
        key = (code, node)
        if key in self._latched:
            return
        ev = FaultEvent(self._now, code, Severity.ERROR, message, node, latched=True)
        self._latched[key] = ev
        self._events.append(ev)

    def _warn(self, code: FaultCode, node: int | None, message: str) -> None:
        key = (code, node)
        if key in self._warnings:
            return
        ev = FaultEvent(self._now, code, Severity.WARN, message, node)
        self._warnings[key] = ev
        self._events.append(ev)

    def _unwarn(self, code: FaultCode, node: int | None, message: str) -> None:
        if self._warnings.pop((code, node), None) is not None:
            self._events.append(FaultEvent(self._now, code, Severity.OK, message, node))

    def drain_events(self) -> tuple[FaultEvent, ...]:
        events, self._events = tuple(self._events), []
        return events

    # -- commands -----------------------------------------------------------------------------

    @property
    def motion_allowed(self) -> bool:
        return self.bus is not None and self._enabled and not self._estop and not self._latched

    def set_command(self, cmd: ModuleSetpoints, now: float) -> ModuleSetpoints:
        """Validate and clamp a command (:func:`limit_setpoints`); returns it as it will be
        applied (HOLD for every module when it was rejected)."""
        self._now = now
        self.counters["commands"] += 1
        check = limit_setpoints(cmd, self.config)
        if check.problems:
            self.counters["commands_invalid"] += 1
            self._emit(
                FaultCode.COMMAND_INVALID,
                Severity.WARN,
                "command rejected (" + "; ".join(check.problems) + "): modules held",
            )
        else:
            self._note_clamp(check.clamped, check.rates, check.speeds)
        self._command, self._command_time = check.applied, now
        return check.applied

    def _note_clamp(self, mask: BoolArray, rates: FloatArray, speeds: FloatArray) -> None:
        channels = frozenset(int(i) for i in np.flatnonzero(mask))
        if channels:
            self.counters["commands_clamped"] += 1
        new = channels - self._clamped_channels
        if new:
            parts = []
            for i in sorted(new)[:6]:
                if i < N_MEMBERS:
                    parts.append(f"member {i} rate {rates[i]:+.4f} m/s")
                else:
                    parts.append(f"wheel {i - N_MEMBERS} speed {speeds[i - N_MEMBERS]:+.3f} rad/s")
            more = f" (+{len(new) - 6} more)" if len(new) > 6 else ""
            self._warnings.pop((FaultCode.COMMAND_CLAMPED, None), None)
            self._warn(
                FaultCode.COMMAND_CLAMPED,
                None,
                f"command outside its limits, clamped to |rate| <= "
                f"{self.config.member_rate_max} m/s, |speed| <= {self.config.wheel_speed_max} "
                "rad/s: " + ", ".join(parts) + more,
            )
        elif not channels and self._clamped_channels:
            self._unwarn(FaultCode.COMMAND_CLAMPED, None, "commands within limits again")
        self._clamped_channels = channels

    def emergency_stop(self, now: float, reason: str = "emergency stop requested") -> bool:
        """Latch the e-stop and broadcast it now.  Returns whether the frame went out."""
        self._now = now
        self.counters["estops"] += 1
        self._estop = True
        self._latch(FaultCode.ESTOP, None, reason)
        sent = self._send_estop()
        self._send_hold_all()
        return sent

    def _send_estop(self) -> bool:
        self._estop_seq = (self._estop_seq + 1) & 0xFF
        return self._send(EStop(EStopCommand.STOP, self._estop_seq))

    def enable(self, now: float) -> None:
        """Enable every module (on activation)."""
        self._now = now
        self._enabled = True
        self._grace_until = now + self.config.enable_grace_periods * self.config.period
        self._send(Enable(0, enable=True))

    def disable(self, now: float) -> None:
        """Hold and disable every module (on deactivation)."""
        self._now = now
        self._enabled = False
        self._send_hold_all()
        self._send(Enable(0, enable=False))

    def reset(self, now: float) -> tuple[bool, str]:
        """Clear latched faults and release the e-stop, if no fault cause persists."""
        self._now = now
        if self.bus is None:
            return False, "bus is not open"
        silent = [
            module_name(n)
            for n, t in self._tracks.items()
            if now - t.last_heartbeat > self.config.heartbeat_timeout_periods * self.config.period
        ]
        if silent:
            return False, "modules still silent: " + ", ".join(silent)
        cleared = sorted(ev.describe() for ev in self._latched.values())
        self._latched.clear()
        self._estop = False
        self._send(EStop(EStopCommand.RELEASE, self._estop_seq))
        self._send(Enable(0, enable=self._enabled, clear_faults=True))
        self._restart_supervision(now)
        self._backoff = self.config.reopen_backoff_min
        msg = "reset: cleared " + ("; ".join(cleared) if cleared else "nothing")
        self._emit(FaultCode.RESET, Severity.OK, msg)
        return True, msg

    # -- receive ------------------------------------------------------------------------------

    def _receive(self) -> None:
        for _ in range(_MAX_FRAMES_PER_CYCLE):
            if self.bus is None:
                return
            try:
                msg = self.bus.recv(timeout=0.0)
            except (can.CanError, OSError) as err:
                self._bus_failure(FaultCode.BUS_ERROR, err)
                return
            if msg is None:
                return
            self.counters["frames_rx"] += 1
            if msg.is_error_frame:
                self._error_frame(msg)
                continue
            try:
                frame = self.codec.decode(msg)
                self._check_plausible(frame)
            except ProtocolError as err:
                self._garbled(msg, err)
                continue
            self._accept(frame)

    def _error_frame(self, msg: can.Message) -> None:
        self.counters["error_frames"] += 1
        if msg.arbitration_id & _ERROR_FRAME_BUSOFF:
            self._bus_failure(FaultCode.BUS_OFF, "controller reported bus-off")
        elif self._now - self._last_error_report >= 1.0:
            self._last_error_report = self._now
            self._emit(
                FaultCode.BUS_ERROR,
                Severity.WARN,
                f"error frame class 0x{msg.arbitration_id:03X} data {bytes(msg.data).hex()} "
                f"({self.counters['error_frames']} so far)",
            )

    def _check_plausible(self, frame: Frame) -> None:
        tol = 0.002
        if isinstance(frame, MemberFeedback) and not -tol <= frame.position <= self._ext_max + tol:
            raise ProtocolError(f"implausible member position {frame.position:.6f} m")
        if isinstance(frame, WheelFeedback):
            if abs(frame.speed) > 2.0 * self.config.params.wheel_speed_max:
                raise ProtocolError(f"implausible wheel speed {frame.speed:.3f} rad/s")

    def _garbled(self, msg: can.Message, err: ProtocolError) -> None:
        self.counters["garbled"] += 1
        node = msg.arbitration_id & NODE_ID_MASK
        base = msg.arbitration_id & ~NODE_ID_MASK
        track = (
            self._tracks.get(node)
            if base in (FEEDBACK_BASE, HEARTBEAT_BASE) and not msg.is_extended_id
            else None
        )
        if track is None:
            self._emit(FaultCode.GARBLED_FRAME, Severity.WARN, f"frame ignored: {err}")
            return
        track.garbled += 1
        track.garbled_times.append(self._now)
        while track.garbled_times and track.garbled_times[0] < self._now - 1.0:
            track.garbled_times.popleft()
        if self._now - track.last_garbled_report >= 1.0:
            track.last_garbled_report = self._now
            self._emit(
                FaultCode.GARBLED_FRAME,
                Severity.WARN,
                f"frame ignored: {err} ({track.garbled} so far)",
                track.node_id,
            )
        if len(track.garbled_times) > self.config.garbled_limit:
            self._latch(
                FaultCode.GARBLED_BURST,
                track.node_id,
                f"{len(track.garbled_times)} garbled frames within 1 s: motion stopped",
            )

    def _accept(self, frame: Frame) -> None:
        match frame:
            case Heartbeat(node_id=n) if n in self._tracks:
                t = self._tracks[n]
                t.last_heartbeat = self._now
                t.heartbeat_seen = True
                t.state = frame.state
            case MemberFeedback(node_id=n) | WheelFeedback(node_id=n) if n in self._tracks:
                t = self._tracks[n]
                in_sequence = t.counter is None or frame.status.counter == (t.counter + 1) & 0xF
                t.counter = frame.status.counter  # resynchronise on the next frame
                if not in_sequence:
                    # A lost frame or a corrupted payload that decoded: do not use its values
                    # (the next frame, 20 ms later, is in sequence again).
                    t.sequence_errors += 1
                    self.counters["sequence_errors"] += 1
                    return
                t.feedback = frame
                t.state = frame.status.state
                t.last_feedback = self._now
            case _:
                pass  # our own frames echoed by another bridge, e-stop from elsewhere

    # -- supervision -----------------------------------------------------------------------------

    def _supervise(self, now: float) -> None:
        check_states = now >= self._grace_until and self._enabled and not self._estop
        for f in module_findings(self._tracks.values(), self.config, now, check_states):
            self._latch(f.code, f.node_id, f.message)

    def _check_stuck(self, rates_sent: FloatArray) -> None:
        """Last period's command against this period's encoders (see :func:`stuck_findings`)."""
        for f in stuck_findings(self._tracks, rates_sent, self.config):
            self._latch(f.code, f.node_id, f.message)

    # -- set-points -------------------------------------------------------------------------------

    def _send_hold_all(self) -> int:
        sent = 0
        self._sp_counter = (self._sp_counter + 1) & 0xF
        for n in MODULE_NODE_IDS:
            frame: Frame = (
                MemberSetpoint(n, MemberMode.HOLD, 0.0, 0.0, self._sp_counter)
                if is_member(n)
                else WheelSetpoint(n, WheelMode.HOLD, 0.0, self._sp_counter)
            )
            sent += int(self._send(frame))
        self.last_sent_rates = np.zeros(N_MEMBERS)
        self.last_sent_speeds = np.zeros(N_WHEELS)
        return sent

    def _send_command(self, cmd: ModuleSetpoints) -> int:
        c, p = self.config, self.config.params
        rates = np.array(cmd.member_rates, dtype=float)
        # No outward motion within length_margin of a stroke end (measured length).
        for n in MEMBER_NODE_IDS:
            fb, i = self._tracks[n].feedback, member_index(n)
            if not isinstance(fb, MemberFeedback):
                continue
            near_high = fb.position >= self._ext_max - c.length_margin
            near_low = fb.position <= c.length_margin
            if (near_high and rates[i] > 0.0) or (near_low and rates[i] < 0.0):
                self._warn(
                    FaultCode.COMMAND_CLAMPED,
                    n,
                    f"rate {rates[i]:+.4f} m/s into the stroke end (extension "
                    f"{fb.position * 1e3:.2f} mm of {self._ext_max * 1e3:.1f}): clamped to 0",
                )
                rates[i] = 0.0
            else:
                self._unwarn(FaultCode.COMMAND_CLAMPED, n, "away from the stroke end")
        self._sp_counter = (self._sp_counter + 1) & 0xF
        sent = 0
        for n in MEMBER_NODE_IDS:
            i = member_index(n)
            if cmd.length_targets is not None:
                target = float(cmd.length_targets[i]) - p.length_min
                frame: Frame = MemberSetpoint(n, MemberMode.POSITION, 0.0, target, self._sp_counter)
            else:
                frame = MemberSetpoint(n, MemberMode.RATE, float(rates[i]), 0.0, self._sp_counter)
            sent += int(self._send(frame))
        for n in WHEEL_NODE_IDS:
            k = wheel_index(n)
            frame = WheelSetpoint(n, WheelMode.SPEED, float(cmd.wheel_speeds[k]), self._sp_counter)
            sent += int(self._send(frame))
        self.last_sent_rates = rates if cmd.length_targets is None else np.zeros(N_MEMBERS)
        self.last_sent_speeds = np.array(cmd.wheel_speeds, dtype=float)
        return sent

    # -- state estimation -----------------------------------------------------------------------

    def start_estimation(self, config: EstimatorConfig) -> None:
        """(Re)start the state estimator at a climb's start stance (odom = the step's frame)."""
        self.estimation.start(config)
        self._expected_surfaces = None

    def set_expected_surfaces(self, surfaces: tuple[int, int, int, int] | None) -> None:
        """The active plan knot's surface per wheel (Surface values, 0 = lifted), or None."""
        self._expected_surfaces = None if surfaces is None else tuple(int(v) for v in surfaces)  # type: ignore[assignment]

    def _estimate(self, sample: StateSample) -> EstimationOutcome:
        out = self.estimation.step(sample, sample.stamp, self._expected_surfaces)
        if out.error:
            self.counters["estimator_errors"] += 1
            key = (FaultCode.ESTIMATOR_FAILED, None)
            if key not in self._warnings:
                ev = FaultEvent(
                    self._now,
                    FaultCode.ESTIMATOR_FAILED,
                    Severity.ERROR,
                    f"{out.error}; truss state published invalid",
                )
                self._warnings[key] = ev
                self._events.append(ev)
            return out
        if out.estimate is None:
            return out
        self.counters["estimates"] += 1
        # an estimate the estimator flags invalid is not a fault: the flags travel in the state
        self._unwarn(FaultCode.ESTIMATOR_FAILED, None, "state estimator running again")
        return out

    # -- cycle ---------------------------------------------------------------------------------

    def cycle(self, now: float) -> CycleResult:
        """One 50 Hz period.  Never raises for bus or protocol faults (they become events)."""
        self._now = now
        self._cycle_count += 1
        self.counters["cycles"] += 1
        tx0 = self.counters["frames_tx"]
        if self.bus is None:
            self._try_reopen(now)
        if self.bus is None:
            return CycleResult(None, self.drain_events(), 0, True)
        if now - self._bus_ok_since > 5.0:
            self._backoff = self.config.reopen_backoff_min
        self._receive()
        if self.bus is not None:
            self._supervise(now)
            self._check_stuck(self.last_sent_rates)  # last period's command vs. this feedback
        fresh = self._watch_command_timeout(now)
        hold = not self.motion_allowed or self._command is None or not fresh or self._command.stop
        if self.bus is not None:
            self._send_outputs(hold)
        self._watch_tx_overflow()
        sample = self._sample(now) if self.bus is not None else None
        estimation = self._estimate(sample) if sample is not None else None
        return CycleResult(
            sample, self.drain_events(), self.counters["frames_tx"] - tx0, hold, estimation
        )

    def _command_fresh(self, now: float) -> bool:
        c = self.config
        return now - self._command_time <= c.command_timeout_periods * c.period + 1e-9

    def _watch_command_timeout(self, now: float) -> bool:
        """Warn once when commands stop (modules hold), clear it when they resume; returns
        whether the last command is fresh."""
        fresh = self._command_fresh(now)
        if self._command is not None and not fresh:
            if (FaultCode.COMMAND_TIMEOUT, None) not in self._warnings:
                self.counters["command_timeouts"] += 1
            self._warn(
                FaultCode.COMMAND_TIMEOUT,
                None,
                f"no command for > {self.config.command_timeout_periods} periods: "
                "modules told to hold",
            )
        elif fresh:
            self._unwarn(FaultCode.COMMAND_TIMEOUT, None, "commands resumed")
        return fresh

    def _send_outputs(self, hold: bool) -> None:
        """The e-stop frame while latched, one set-point per module, the heartbeat when due."""
        if self._estop:
            self._send_estop()
        if hold:
            self._send_hold_all()
        else:
            assert self._command is not None
            self._send_command(self._command)
        every = max(1, round(self.config.rate_hz / self.config.heartbeat_hz))
        if self._cycle_count % every == 0:
            self._hb_counter = (self._hb_counter + 1) & 0xFF
            self._send(Heartbeat(0, self._heartbeat_state(), self._hb_counter))

    def _heartbeat_state(self) -> ModuleState:
        """What the bridge's heartbeat tells the modules about it."""
        if self.motion_allowed:
            return ModuleState.ENABLED
        if self._estop:
            return ModuleState.ESTOP
        return ModuleState.FAULT if self._latched else ModuleState.DISABLED

    def _watch_tx_overflow(self) -> None:
        """A transmit queue full for longer than a module waits for a heartbeat is a bus error
        (frames are not acknowledged), not a passing overflow."""
        limit = self.config.heartbeat_timeout_periods
        self._overflow_streak = self._overflow_streak + 1 if self._overflow_in_cycle else 0
        self._overflow_in_cycle = False
        if self.bus is not None and self._overflow_streak > limit:
            self._overflow_streak = 0
            self._bus_failure(
                FaultCode.BUS_ERROR,
                f"transmit queue full for more than {limit} periods "
                "(no acknowledgement on the bus?)",
            )

    def _sample(self, now: float) -> StateSample | None:
        """The truss state of this cycle, or None while any module's feedback is missing or
        stale."""
        arrays = self._feedback_arrays(now)
        if arrays is None:
            return None
        lengths, rates, forces, force_ok, speeds, torques, angles = arrays
        nodes, ok, residual, message = self._forward_kinematics(lengths)
        self.counters["samples"] += 1
        return StateSample(
            now,
            lengths,
            rates,
            forces,
            speeds,
            torques,
            nodes.copy(),
            ok,
            residual,
            message,
            self.motion_allowed,
            angles,
            force_ok,
        )

    def _feedback_arrays(
        self, now: float
    ) -> (
        tuple[FloatArray, FloatArray, FloatArray, BoolArray, FloatArray, FloatArray, FloatArray]
        | None
    ):
        """(lengths, rates, forces, force_ok) (21,) and (wheel speeds, torques, angles) (4,) from
        the last valid feedback of every module; None when one is missing or older than the
        feedback timeout.  force_ok is False for a member module in FAULT or with fault bits."""
        c, p = self.config, self.config.params
        fb_limit = c.feedback_timeout_periods * c.period + 1e-9
        lengths = np.empty(N_MEMBERS)
        rates = np.empty(N_MEMBERS)
        forces = np.empty(N_MEMBERS)
        force_ok = np.ones(N_MEMBERS, dtype=bool)
        speeds = np.empty(N_WHEELS)
        torques = np.empty(N_WHEELS)
        angles = np.empty(N_WHEELS)
        for n, t in self._tracks.items():
            fb = t.feedback
            if fb is None or now - t.last_feedback > fb_limit:
                return None
            if isinstance(fb, MemberFeedback):
                i = member_index(n)
                lengths[i] = p.length_min + fb.position  # 0.342 + extension + 2 hub offsets
                rates[i] = fb.velocity
                forces[i] = fb.force
                force_ok[i] = fb.status.state != ModuleState.FAULT and not fb.status.faults
            else:
                k = wheel_index(n)
                speeds[k] = fb.speed
                torques[k] = fb.torque
                angles[k] = fb.angle
        return lengths, rates, forces, force_ok, speeds, torques, angles

    def _forward_kinematics(self, lengths: FloatArray) -> tuple[FloatArray, bool, float, str]:
        """(nodes (9, 3), success, residual, message); on failure the previous nodes, a warning
        until it converges again."""
        try:
            res = self._fk(lengths, self._nodes)
            nodes = np.asarray(res.nodes, dtype=float).reshape(-1, 3)
            ok, residual, message = bool(res.success), float(res.residual), str(res.message)
            if nodes.shape != self._nodes.shape or not np.all(np.isfinite(nodes)):
                ok, message = False, f"FK returned unusable nodes {nodes.shape}"
        except Exception as err:  # noqa: BLE001 - FK is foreign code; a failure must not stop us
            ok, residual, message, nodes = False, math.nan, f"FK raised {err!r}", self._nodes
        if ok:
            self._nodes = nodes
            self._unwarn(FaultCode.FK_FAILED, None, "forward kinematics converges again")
        else:
            self.counters["fk_failures"] += 1
            self._warn(FaultCode.FK_FAILED, None, f"{message}; previous nodes kept")
            nodes = self._nodes
        return nodes, ok, residual, message

    # -- status --------------------------------------------------------------------------------

    def status(self, now: float) -> BridgeStatus:
        modules = tuple(module_report(t, now) for t in self._tracks.values())
        fresh = self._command_fresh(now)
        return BridgeStatus(
            stamp=now,
            bus_open=self.bus is not None,
            motion_allowed=self.motion_allowed,
            estop=self._estop,
            command_fresh=fresh,
            latched=tuple(self._latched.values()),
            warnings=tuple(self._warnings.values()),
            modules=modules,
            counters=dict(self.counters),
        )
