"""One emulator test per fault.  Each ends with every module told to hold, the fault reported
and the bridge still cycling (then reset, where the fault can clear)."""

from __future__ import annotations

from collections.abc import Callable

import can
import numpy as np
from hw_rig import Rig, rate_command

from geotruss_core.truss.geometry import DEFAULT_PARAMS
from geotruss_hw.bridge_values import ModuleSetpoints
from geotruss_hw.emulator import EmulatedFault
from geotruss_hw.fault_events import FaultCode, Severity
from geotruss_hw.protocol import (
    FEEDBACK_BASE,
    MEMBER_NODE_IDS,
    EStopCommand,
    MemberFeedback,
    MemberMode,
    MemberSetpoint,
    ModuleState,
    ModuleStatusBits,
    WheelSetpoint,
    member_index,
)

MOVE = rate_command(0.003, 1.0)


def _start_moving(rig: Rig, cycles: int = 20) -> None:
    rig.run(cycles, MOVE)
    assert rig.bridge.motion_allowed
    assert not rig.results[-1].holding
    assert all(rig.emulator.moving(n) for n in MEMBER_NODE_IDS)


def _still_alive(rig: Rig, cmd: ModuleSetpoints | None = MOVE) -> None:
    before = rig.bridge.counters["cycles"]
    rig.run(10, cmd)
    assert rig.bridge.counters["cycles"] == before + 10


def test_nominal_motion_publishes_state(rig: Rig) -> None:
    rig.run(50, MOVE)
    sample = rig.results[-1].sample
    assert sample is not None and sample.fk_success, sample and sample.fk_message
    assert np.allclose(sample.lengths, rig.emulator.lengths(), atol=6e-6)  # encoder LSB
    assert np.allclose(sample.rates, 0.003, atol=2e-6)
    assert np.allclose(sample.wheel_speeds, 1.0, atol=1e-3)
    assert sample.nodes.shape == (9, 3)
    assert not [e for e in rig.events if e.severity > Severity.OK]


def test_silent_module(rig: Rig) -> None:
    _start_moving(rig)
    node = 5
    t_fault = rig.t
    rig.emulator.inject(node, EmulatedFault.SILENT)
    rig.run_until(lambda: rig.has_event(FaultCode.MODULE_SILENT, node, latched=True), 40, MOVE)
    # Flagged after more than heartbeat_timeout_periods without a heartbeat.
    waited = rig.t - t_fault
    assert waited > rig.config.heartbeat_timeout_periods * rig.dt - 0.1  # last HB up to 0.1 s old
    assert waited <= (rig.config.heartbeat_timeout_periods + 6) * rig.dt
    assert rig.has_event(FaultCode.FEEDBACK_LOST, node, latched=True)  # lost feedback first
    assert not rig.bridge.motion_allowed
    assert rig.results[-1].holding
    assert rig.results[-1].sample is None  # no state published with a module missing
    rig.assert_told_to_stop()  # the silent module still hears and obeys HOLD
    ok, why = rig.bridge.reset(rig.t)
    assert not ok and "silent" in why
    _still_alive(rig)
    assert rig.results[-1].holding
    # Module comes back: reset clears the latch and motion resumes.
    rig.emulator.clear(node)
    rig.run(6, MOVE)  # one heartbeat period
    ok, why = rig.bridge.reset(rig.t)
    assert ok, why
    rig.run(5, MOVE)
    assert not rig.results[-1].holding
    assert rig.emulator.moving(node)


def test_stuck_member(rig: Rig) -> None:
    _start_moving(rig)
    node = 3
    rig.emulator.inject(node, EmulatedFault.STUCK)
    cycles = rig.run_until(lambda: rig.has_event(FaultCode.STUCK, node, latched=True), 60, MOVE)
    assert cycles <= rig.config.stuck_periods + 3
    # No other member is flagged.
    stuck = {e.node_id for e in rig.events if e.code == FaultCode.STUCK}
    assert stuck == {node}
    assert rig.results[-1].holding
    rig.assert_told_to_stop()
    _still_alive(rig)
    assert rig.results[-1].holding
    # Holding modules are not re-flagged; a reset with the member still jammed trips again.
    ok, _ = rig.bridge.reset(rig.t)
    assert ok
    rig.events.clear()
    rig.run(rig.config.stuck_periods + 5, MOVE)
    assert rig.has_event(FaultCode.STUCK, node, latched=True)
    rig.assert_told_to_stop()


def fb_counter(rig: Rig, node: int) -> int:
    fb = rig.bridge._tracks[node].feedback
    assert fb is not None
    return fb.status.counter


def test_garbled_frames(rig: Rig) -> None:
    _start_moving(rig)
    # (a) A single undecodable frame: counted, reported, motion goes on.
    bad = can.Message(arbitration_id=FEEDBACK_BASE + 4, is_extended_id=False, data=b"\x01\x02\x03")
    rig.sniffer.send(bad)
    unknown = can.Message(arbitration_id=0x5A5, is_extended_id=False, data=b"\xff" * 8)
    rig.sniffer.send(unknown)
    rig.run(5, MOVE)
    assert rig.bridge.counters["garbled"] == 2
    assert rig.has_event(FaultCode.GARBLED_FRAME, 4, latched=False)
    assert rig.has_event(FaultCode.GARBLED_FRAME, None, latched=False)
    assert not rig.results[-1].holding
    # A corrupted payload that still decodes, out of sequence: counted, its values not used.
    codec = rig.bridge.codec
    fb = rig.bridge.status(rig.t).modules[3]  # node 4
    fake = MemberFeedback(
        4, 0.01, 0.0, 0.0, ModuleStatusBits(ModuleState.ENABLED, counter=(fb_counter(rig, 4) + 5))
    )
    rig.emulator.step(rig.dt)  # the module's own frame first, then the fake one
    rig.sniffer.send(codec.encode(fake))
    res = rig.bridge.cycle(rig.t + rig.dt)
    rig.t += rig.dt
    assert rig.bridge.counters["sequence_errors"] == 1
    assert res.sample is not None
    assert abs(res.sample.lengths[member_index(4)] - DEFAULT_PARAMS.length_min - 0.01) > 0.01
    assert fb.garbled == 1
    # (b) A module that sends only garbage: burst fault, motion stops.
    node = 7
    rig.emulator.inject(node, EmulatedFault.GARBLED)
    rig.run_until(lambda: rig.has_event(FaultCode.GARBLED_BURST, node, latched=True), 30, MOVE)
    assert rig.bridge.counters["garbled"] > rig.config.garbled_limit
    assert rig.results[-1].holding
    rig.assert_told_to_stop()
    _still_alive(rig)
    status = rig.bridge.status(rig.t)
    report = next(m for m in status.modules if m.node_id == node)
    assert report.garbled > rig.config.garbled_limit
    assert any(e.code == FaultCode.GARBLED_BURST for e in status.latched)


def test_bus_off(rig: Rig) -> None:
    _start_moving(rig)
    rig.switch.set_bus_off(True)
    rig.run(1, MOVE)
    assert rig.has_event(FaultCode.BUS_OFF, latched=True)
    assert not rig.bridge.bus_open
    # While bus-off: reopen attempts fail with backoff, the bridge keeps cycling.
    rig.run(40, MOVE)
    assert rig.switch.failed_opens >= 2
    assert rig.switch.failed_opens <= 6  # backoff 0.1, 0.2, 0.4 s ... not every cycle
    assert rig.bridge.counters["cycles"] >= 61
    # The modules stopped by their own set-point watchdog (no frames reach them).
    assert np.allclose(rig.emulator.applied_rates(), 0.0)
    rig.switch.set_bus_off(False)
    rig.run_until(lambda: rig.has_event(FaultCode.BUS_RECOVERED), 100, MOVE)
    assert rig.bridge.bus_open
    rig.run(2, MOVE)
    assert rig.results[-1].holding  # latched until reset
    rig.assert_told_to_stop()
    ok, why = rig.bridge.reset(rig.t)
    assert ok, why
    rig.run(5, MOVE)
    assert not rig.results[-1].holding
    assert all(rig.emulator.moving(n) for n in MEMBER_NODE_IDS)


def test_send_error_is_wrapped_and_recovered(rig: Rig) -> None:
    """A python-can exception on send (no error frame first) is handled the same way."""
    _start_moving(rig)
    rig.switch.bus_off = True  # no bus-off error frame: the next send raises
    rig.run(1, MOVE)
    ev = next(e for e in rig.events if e.code == FaultCode.BUS_ERROR and e.latched)
    assert "CanOperationError" in ev.message
    rig.switch.bus_off = False
    rig.run_until(lambda: rig.bridge.bus_open, 50, MOVE)
    rig.run(2, MOVE)
    rig.assert_told_to_stop()


def test_transmit_queue_overflow(rig: Rig) -> None:
    """ENOBUFS drops frames without closing the bus; only a persistent overflow is a bus error."""
    _start_moving(rig)
    rig.switch.tx_full = True
    rig.run(3, MOVE)
    rig.switch.tx_full = False
    assert rig.has_event(FaultCode.TX_OVERFLOW, latched=False)
    assert rig.bridge.counters["tx_overflows"] >= 3 * 25
    assert rig.bridge.bus_open and not rig.has_event(FaultCode.BUS_ERROR)
    rig.run(3, MOVE)
    assert not rig.results[-1].holding and rig.emulator.moving(1)
    rig.switch.tx_full = True
    rig.run(rig.config.heartbeat_timeout_periods + 2, MOVE)
    assert rig.has_event(FaultCode.BUS_ERROR, latched=True)
    rig.switch.tx_full = False
    rig.run_until(lambda: rig.bridge.bus_open, 50, MOVE)
    rig.run(2, MOVE)
    rig.assert_told_to_stop()


def test_out_of_range_command(rig: Rig) -> None:
    rates = np.full(21, 0.002)
    rates[0] = 0.05  # 7.7x the limit
    rates[1] = -0.02
    wheels = np.array([10.0, 1.0, -9.0, 1.0])
    cmd = ModuleSetpoints(rates, wheels)
    rig.run(30, cmd)
    assert rig.has_event(FaultCode.COMMAND_CLAMPED, latched=False)
    ev = next(e for e in rig.events if e.code == FaultCode.COMMAND_CLAMPED)
    assert "member 0" in ev.message and "wheel 0" in ev.message
    sp = rig.emulator.last_setpoint(MEMBER_NODE_IDS[0])
    assert isinstance(sp, MemberSetpoint) and sp.rate == DEFAULT_PARAMS.member_rate_max
    sp1 = rig.emulator.last_setpoint(MEMBER_NODE_IDS[1])
    assert isinstance(sp1, MemberSetpoint) and sp1.rate == -DEFAULT_PARAMS.member_rate_max
    wsp = rig.emulator.last_setpoint(22)
    assert isinstance(wsp, WheelSetpoint) and wsp.speed == DEFAULT_PARAMS.wheel_speed_max
    assert rig.bridge.counters["commands_clamped"] == 30
    # Non-finite command: rejected, modules held, reported.
    bad = ModuleSetpoints(np.full(21, np.nan), np.zeros(4))
    rig.run(2, bad)
    assert rig.has_event(FaultCode.COMMAND_INVALID)
    assert rig.results[-1].holding
    # Wrong shape: also rejected.
    rig.run(1, ModuleSetpoints(np.zeros(20), np.zeros(4)))
    assert rig.bridge.counters["commands_invalid"] == 3
    rig.assert_told_to_stop()
    # Valid commands again: moves again, then commands stop -> hold after 3 periods.
    rig.run(5, rate_command(0.002))
    assert not rig.results[-1].holding
    rig.run(3)
    assert not rig.results[-1].holding  # 3 periods without a command: still within budget
    rig.run(1)
    assert rig.results[-1].holding and rig.has_event(FaultCode.COMMAND_TIMEOUT)
    rig.assert_told_to_stop()
    _still_alive(rig, None)


def test_stroke_end_clamp(make_rig: Callable[..., Rig]) -> None:
    """Outward motion at a stroke end is clamped to zero and reported (no stuck fault)."""
    p = DEFAULT_PARAMS
    lengths = np.full(21, 0.5 * (p.length_min + p.length_max))
    lengths[2] = p.length_max - 0.001
    rig = make_rig(initial_lengths=lengths)
    rig.run(40, rate_command(0.003))
    node = MEMBER_NODE_IDS[2]
    assert rig.has_event(FaultCode.COMMAND_CLAMPED, node)
    sp = rig.emulator.last_setpoint(node)
    assert isinstance(sp, MemberSetpoint) and sp.mode == MemberMode.RATE and sp.rate == 0.0
    assert not rig.has_event(FaultCode.STUCK)
    assert rig.emulator.lengths()[member_index(node)] <= p.length_max - 0.001 + 1e-9
    assert rig.emulator.moving(MEMBER_NODE_IDS[3])  # the others still move


def test_over_current(rig: Rig) -> None:
    _start_moving(rig)
    node = 12
    rig.emulator.inject(node, EmulatedFault.OVER_CURRENT)
    rig.run_until(lambda: rig.has_event(FaultCode.OVER_CURRENT, node, latched=True), 5, MOVE)
    assert rig.results[-1].holding
    rig.assert_told_to_stop()
    assert rig.emulator.state_of(node) == ModuleState.FAULT
    _still_alive(rig)
    # Cleared at the module: reset clears its fault bits and motion resumes.
    rig.emulator.clear(node)
    ok, why = rig.bridge.reset(rig.t)
    assert ok, why
    rig.run(5, MOVE)
    assert rig.emulator.state_of(node) == ModuleState.ENABLED
    assert not rig.results[-1].holding


def test_emergency_stop(rig: Rig) -> None:
    _start_moving(rig)
    rig.sniff()
    rig.recorded.clear()
    assert rig.bridge.emergency_stop(rig.t, "test")
    rig.run(5, MOVE)
    estops = [m for m in rig.recorded if m.arbitration_id == 0]
    assert len(estops) >= 5  # once at once, then every period while latched
    assert all(m.data[0] & 0x3 == EStopCommand.STOP for m in estops)
    assert all(rig.emulator.state_of(n) == ModuleState.ESTOP for n in MEMBER_NODE_IDS)
    assert rig.has_event(FaultCode.ESTOP, latched=True)
    rig.assert_told_to_stop()
    ok, why = rig.bridge.reset(rig.t)
    assert ok, why
    rig.run(5, MOVE)
    assert all(rig.emulator.state_of(n) == ModuleState.ENABLED for n in MEMBER_NODE_IDS)
    assert not rig.results[-1].holding
    assert not rig.has_event(FaultCode.MODULE_DISABLED)


def test_open_failure_is_wrapped() -> None:
    import pytest

    from geotruss_hw.bridge import HardwareBridge
    from geotruss_hw.bridge_params import BridgeConfig
    from geotruss_hw.errors import BusError, ConfigError, HardwareError

    with pytest.raises(ConfigError, match="interface"):
        BridgeConfig(interface="no_such_interface")
    with pytest.raises(ConfigError, match="bitrate"):
        BridgeConfig(bitrate=999)
    with pytest.raises(ConfigError, match="reopen_backoff_max"):
        BridgeConfig(reopen_backoff_min=1.0, reopen_backoff_max=0.5)

    def no_bus() -> can.BusABC:
        raise can.CanInitializationError("can0: No such device")

    bridge = HardwareBridge(BridgeConfig(), bus_factory=no_bus)
    with pytest.raises(BusError, match="No such device") as info:
        bridge.open(0.0)
    assert isinstance(info.value, HardwareError)
    assert isinstance(info.value.__cause__, can.CanInitializationError)
    assert bridge.cycle(0.02).sample is None  # cycling a closed bridge is harmless
