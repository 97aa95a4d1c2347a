"""Test rig for the CAN bridge tests: a virtual bus with the emulated modules and a sniffer.

Everything is stepped in lock-step (emulator tick, then bridge cycle) with a simulated clock, so
the tests are deterministic and fast; nothing here touches ROS.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import can
import numpy as np
from numpy.typing import NDArray

from geotruss_hw.bridge import HardwareBridge
from geotruss_hw.bridge_params import BridgeConfig
from geotruss_hw.bridge_values import CycleResult, ModuleSetpoints
from geotruss_hw.emulator import EmulatorConfig, ModuleEmulator, PhysicsBackend
from geotruss_hw.fault_events import FaultCode, FaultEvent
from geotruss_hw.fault_injection_bus import BusFaultSwitch
from geotruss_hw.protocol import (
    MEMBER_NODE_IDS,
    MODULE_NODE_IDS,
    MemberMode,
    MemberSetpoint,
    WheelMode,
    WheelSetpoint,
)

CommandSource = ModuleSetpoints | Callable[[float], ModuleSetpoints | None] | None


def rate_command(rate: float = 0.003, wheel: float = 1.0, stop: bool = False) -> ModuleSetpoints:
    return ModuleSetpoints(np.full(21, rate), np.full(4, wheel), stop)


@dataclass
class Rig:
    """Bridge + emulated modules + sniffer on one virtual CAN channel."""

    overrides: dict[str, Any] = field(default_factory=dict)
    physics: PhysicsBackend | None = None
    emulator_config: EmulatorConfig | None = None
    initial_lengths: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        self.channel = f"hwtest-{uuid.uuid4().hex}"
        self.switch = BusFaultSwitch()
        self.emulator = ModuleEmulator(
            can.Bus(interface="virtual", channel=self.channel),
            config=self.emulator_config,
            physics=self.physics,
            initial_lengths=self.initial_lengths,
        )
        self.sniffer = can.Bus(interface="virtual", channel=self.channel)
        self.config = BridgeConfig(interface="virtual", channel=self.channel, **self.overrides)
        self.bridge = HardwareBridge(self.config, bus_factory=self.switch.factory(self.channel))
        self.dt = self.config.period
        self.t = 0.0
        self.events: list[FaultEvent] = []
        self.results: list[CycleResult] = []
        self.recorded: list[can.Message] = []
        self.bridge.open(self.t)
        self.bridge.enable(self.t)
        self.events.extend(self.bridge.drain_events())

    def run(self, cycles: int, command: CommandSource = None) -> list[CycleResult]:
        """``cycles`` periods: optional command, emulator tick, bridge cycle."""
        out = []
        for _ in range(cycles):
            self.t += self.dt
            cmd = command(self.t) if callable(command) else command
            if cmd is not None:
                self.bridge.set_command(cmd, self.t)
            self.emulator.step(self.dt)
            res = self.bridge.cycle(self.t)
            self.events.extend(res.events)
            out.append(res)
        self.results.extend(out)
        self.sniff()
        return out

    def run_until(
        self, predicate: Callable[[], bool], max_cycles: int, command: CommandSource = None
    ) -> int:
        for k in range(max_cycles):
            self.run(1, command)
            if predicate():
                return k + 1
        raise AssertionError(f"condition not reached within {max_cycles} cycles")

    def sniff(self) -> list[can.Message]:
        got = []
        while (msg := self.sniffer.recv(timeout=0.0)) is not None:
            got.append(msg)
        self.recorded.extend(got)
        return got

    def has_event(
        self, code: FaultCode, node: int | None = None, latched: bool | None = None
    ) -> bool:
        return any(
            e.code == code
            and (node is None or e.node_id == node)
            and (latched is None or e.latched == latched)
            for e in self.events
        )

    def assert_told_to_stop(self) -> None:
        """Every module's last received set-point is HOLD, and no member moves.

        One more period first, so the emulator has received what the bridge sent last.
        """
        self.run(1)
        for n in MODULE_NODE_IDS:
            sp = self.emulator.last_setpoint(n)
            assert sp is not None, f"node {n} never received a set-point"
            if isinstance(sp, MemberSetpoint):
                assert sp.mode == MemberMode.HOLD, f"member node {n}: {sp}"
            else:
                assert isinstance(sp, WheelSetpoint)
                assert sp.mode == WheelMode.HOLD, f"wheel node {n}: {sp}"
        self.run(3)
        for n in MEMBER_NODE_IDS:
            assert not self.emulator.moving(n), f"member node {n} still moving"
        assert np.allclose(self.emulator.applied_rates(), 0.0)

    def close(self) -> None:
        self.bridge.close(self.t)
        self.emulator.shutdown()
        self.sniffer.shutdown()


def loaded_physics() -> PhysicsBackend:
    """A physics backend factory for the ``physics`` node parameter (HIL hook tests): members
    that track the applied rate exactly under a constant 12.5 N compression."""
    from geotruss_hw.emulator import PhysicsSample, nominal_lengths

    lengths = nominal_lengths().copy()

    def physics(
        rates: NDArray[np.float64], speeds: NDArray[np.float64], dt: float
    ) -> PhysicsSample:
        lengths[:] += rates * dt
        return PhysicsSample(lengths.copy(), rates.copy(), np.full(21, -12.5), speeds.copy())

    return physics
