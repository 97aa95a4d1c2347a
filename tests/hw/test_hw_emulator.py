"""The module emulator on its own: firmware behaviour, physics hook, threaded mode."""

from __future__ import annotations

import time
import uuid
from collections.abc import Iterator
from typing import Any

import can
import numpy as np
import pytest

from geotruss_core.truss.geometry import DEFAULT_PARAMS
from geotruss_hw.emulator import (
    EmulatedFault,
    EmulatorConfig,
    ModuleEmulator,
    PhysicsSample,
    nominal_lengths,
)
from geotruss_hw.errors import ProtocolError
from geotruss_hw.protocol import (
    MEMBER_NODE_IDS,
    MODULE_NODE_IDS,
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
)

P = DEFAULT_PARAMS
DT = 0.02


class Host:
    """The bridge's side, by hand: sends frames, collects what the modules send."""

    def __init__(self, emulator_kwargs: dict[str, Any] | None = None) -> None:
        ch = f"emu-{uuid.uuid4().hex}"
        self.bus = can.Bus(interface="virtual", channel=ch)
        self.emu = ModuleEmulator(
            can.Bus(interface="virtual", channel=ch), **(emulator_kwargs or {})
        )
        self.codec = Codec()
        self.rx: list[can.Message] = []

    def send(self, *frames: Frame) -> None:
        for f in frames:
            self.bus.send(self.codec.encode(f))

    def rates(self, rate: float, mode: MemberMode = MemberMode.RATE, target: float = 0.0) -> None:
        self.send(*(MemberSetpoint(n, mode, rate, target) for n in MEMBER_NODE_IDS))

    def wheels(self, speed: float) -> None:
        self.send(*(WheelSetpoint(n, WheelMode.SPEED, speed) for n in WHEEL_NODE_IDS))

    def step(self, n: int = 1) -> list[can.Message]:
        got = []
        for _ in range(n):
            self.emu.step(DT)
            while (m := self.bus.recv(timeout=0.0)) is not None:
                got.append(m)
        self.rx.extend(got)
        return got

    def close(self) -> None:
        self.emu.shutdown()
        self.bus.shutdown()


@pytest.fixture
def host() -> Iterator[Host]:
    h = Host()
    yield h
    h.close()


def _feedback(msgs: list[can.Message], codec: Codec) -> dict[int, MemberFeedback]:
    """Latest member feedback per node."""
    out = {}
    for m in msgs:
        f = codec.decode(m)
        if isinstance(f, MemberFeedback):
            out[f.node_id] = f
    return out


def _wheel_feedback(msgs: list[can.Message], codec: Codec) -> dict[int, WheelFeedback]:
    out = {}
    for m in msgs:
        f = codec.decode(m)
        if isinstance(f, WheelFeedback):
            out[f.node_id] = f
    return out


def test_rate_limit_and_enable(host: Host) -> None:
    start = host.emu.lengths().copy()
    host.rates(0.05)
    host.step(10)
    assert np.allclose(host.emu.lengths(), start), "disabled modules do not move"
    host.send(Enable(0, True))
    for _ in range(50):  # 1 s at 50 Hz, commanded 50 mm/s
        host.rates(0.05)
        host.step()
    moved = host.emu.lengths() - start
    assert np.allclose(moved, P.member_rate_max * 50 * DT, atol=1e-9)  # 6.5 mm/s
    fb = _feedback(host.step(), host.codec)
    assert all(fb[n].velocity == pytest.approx(P.member_rate_max) for n in MEMBER_NODE_IDS)


def test_watchdog_hold(host: Host) -> None:
    host.send(Enable(0, True))
    host.rates(0.003)
    host.step()
    assert host.emu.moving(1)
    host.step(5)  # 100 ms: watchdog
    assert host.emu.moving(1)
    host.step(1)
    assert not host.emu.moving(1)
    fb = _feedback(host.step(), host.codec)
    assert fb[1].status.watchdog_hold


def test_end_stops_and_quantization() -> None:
    host = Host({"initial_lengths": np.full(21, P.length_min + 0.003)})
    try:
        host.send(Enable(0, True))
        for _ in range(40):  # 3 mm at 0.13 mm per step, then pushing on the end-stop
            host.rates(-0.0065)
            host.step()
        assert np.allclose(host.emu.lengths(), P.length_min)
        fb = _feedback(host.step(), host.codec)
        assert all(fb[n].status.at_limit_low and fb[n].position == 0.0 for n in MEMBER_NODE_IDS)
        host.rates(0.0013)  # 26 um per step: not a multiple of the 5 um encoder count
        fb = _feedback(host.step(), host.codec)
        true_ext = host.emu.extensions()[0]
        assert fb[1].position != true_ext
        assert abs(fb[1].position - true_ext) <= 2.5e-6 + 1e-12
        assert fb[1].position / 5e-6 == pytest.approx(round(fb[1].position / 5e-6), abs=1e-6)
    finally:
        host.close()


def test_position_mode() -> None:
    mid = 0.5 * (P.length_min + P.length_max)
    host = Host({"initial_lengths": np.full(21, mid)})
    try:
        host.send(Enable(0, True))
        target = mid - P.length_min + 0.01
        for _ in range(150):  # 10 mm at 6.5 mm/s, then the P-loop settles
            host.rates(0.0, MemberMode.POSITION, target)
            host.step()
        assert np.allclose(host.emu.extensions(), target, atol=1e-5)
    finally:
        host.close()


def test_heartbeats_and_wheels(host: Host) -> None:
    host.send(Enable(0, True))
    got: list[can.Message] = []
    for _ in range(50):
        host.wheels(3.0)
        got += host.step()
    beats = [f for f in map(host.codec.decode, got) if isinstance(f, Heartbeat)]
    assert len(beats) == 25 * 10  # 10 Hz for 1 s
    assert {b.node_id for b in beats} == set(MODULE_NODE_IDS)
    assert np.allclose(host.emu.wheel_speeds(), 3.0)
    host.wheels(99.0)
    for _ in range(20):
        host.wheels(99.0)
        host.step()
    assert np.allclose(host.emu.wheel_speeds(), P.wheel_speed_max)


def test_estop_latches(host: Host) -> None:
    host.send(Enable(0, True))
    host.send(EStop(EStopCommand.STOP))
    host.rates(0.003)
    host.step()
    assert all(host.emu.state_of(n) == ModuleState.ESTOP for n in MODULE_NODE_IDS)
    host.send(Enable(0, True))  # ignored in ESTOP
    host.rates(0.003)
    host.step()
    assert not host.emu.moving(1)
    host.send(EStop(EStopCommand.RELEASE), Enable(0, True))
    host.rates(0.003)
    host.step()
    assert host.emu.moving(1)


def test_faults_on_demand(host: Host) -> None:
    host.send(Enable(0, True))
    for f, n in [
        (EmulatedFault.SILENT, 2),
        (EmulatedFault.STUCK, 3),
        (EmulatedFault.OVER_CURRENT, 4),
        (EmulatedFault.GARBLED, 5),
    ]:
        host.emu.inject(n, f)
    start = host.emu.lengths().copy()
    got = []
    for _ in range(10):
        host.rates(0.003)
        got += host.step()
    ids = {m.arbitration_id & 0x7F for m in got}
    assert 2 not in ids  # silent
    assert host.emu.lengths()[2] == start[2]  # stuck (member node 3 -> index 2)
    assert host.emu.lengths()[0] > start[0]
    assert host.emu.state_of(4) == ModuleState.FAULT  # over-current trip
    garbled = [m for m in got if m.arbitration_id & 0x7F == 5]
    bad = 0
    for m in garbled:
        try:
            host.codec.decode(m)
        except ProtocolError:
            bad += 1
    assert garbled and bad >= len(garbled) // 2


def test_external_physics_hook() -> None:
    """The HIL hook: the physics callback gets the applied rates and drives the sensors."""
    calls: list[tuple[np.ndarray, np.ndarray, float]] = []
    lengths = nominal_lengths().copy()

    def physics(rates: np.ndarray, speeds: np.ndarray, dt: float) -> PhysicsSample:
        calls.append((rates.copy(), speeds.copy(), dt))
        lengths[:] += 0.5 * rates * dt  # a "loaded" member that tracks half the rate
        return PhysicsSample(lengths.copy(), 0.5 * rates, np.full(21, -12.5), 0.9 * speeds)

    h = Host({"physics": physics})
    try:
        h.send(Enable(0, True))
        h.rates(0.02)  # clamped to 6.5 mm/s by the firmware before the physics sees it
        h.wheels(2.0)
        got = h.step()
        fb, wfb = _feedback(got, h.codec), _wheel_feedback(got, h.codec)
        rates, speeds, dt = calls[-1]
        assert np.allclose(rates, P.member_rate_max) and dt == DT
        assert np.all(speeds > 0)
        assert fb[1].force == pytest.approx(-12.5)
        assert fb[1].velocity == pytest.approx(0.5 * P.member_rate_max, abs=1e-6)
        assert wfb[22].speed == pytest.approx(0.9 * speeds[0], abs=1e-3)
        assert np.allclose(h.emu.lengths(), lengths)
    finally:
        h.close()


def test_threaded_mode() -> None:
    h = Host({"config": EmulatorConfig(rate_hz=100.0)})
    try:
        h.emu.start()
        time.sleep(0.3)
        h.emu.stop()
        steps = h.emu.steps
        assert 20 <= steps <= 35
        time.sleep(0.05)
        assert h.emu.steps == steps  # stopped
    finally:
        h.close()
