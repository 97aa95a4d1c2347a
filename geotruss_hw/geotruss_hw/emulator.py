"""Emulator of the 25 GeoTrussRover modules (21 members, 4 wheels) on a python-can bus.

:class:`ModuleEmulator` behaves like the module firmware seen from the bus: it obeys enable,
e-stop and set-point frames, closes its own rate loop with the 6.5 mm/s limit, stops at the stroke
end-stops, quantizes its encoder, holds when set-points stop for 100 ms, sends feedback at 50 Hz
and heartbeats at 10 Hz, and produces faults on demand (:class:`EmulatedFault`).

Motion is integrated internally (ideal rate-limited lead screws, no load), or by an external
physics callback (:data:`PhysicsBackend`, e.g. the MuJoCo simulation for hardware-in-the-loop
runs) that receives the rates the modules apply and returns what their sensors measure.

With ``EmulatorConfig.sensors`` set, what the modules report is what real sensors would give:
the true lengths, member forces, wheel angles and speeds go through
:class:`geotruss_hw.sensor_model.SensorModel` (noise, bias, gain, drag residual, quantisation,
homing offset, latency of ``latency_periods`` feedback periods; the constant errors drawn once
from ``sensor_seed``: one robot) before the feedback frames are encoded.  Member rates and
wheel torques are reported as the physics gives them.  None: the exact values (quantised to the
encoder resolution).

It runs in its own thread at a fixed rate (:meth:`ModuleEmulator.start`), or is stepped
deterministically with :meth:`ModuleEmulator.step` (tests).  python-can's ``virtual`` interface
only connects buses of one process, so the emulator lives in the bridge's process.

Bus faults on the bridge's side (bus-off, full transmit queue) are
:mod:`geotruss_hw.fault_injection_bus`.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, Protocol

import can
import numpy as np
from numpy.typing import NDArray

from geotruss_core.step_plan import ActuatorCommandSample
from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    MEMBERS,
    N_MEMBERS,
    N_WHEELS,
    TrussParams,
    nominal_nodes,
)
from geotruss_hw.errors import HardwareError, ProtocolError
from geotruss_hw.protocol import (
    MEMBER_NODE_IDS,
    MODULE_NODE_IDS,
    POSITION_LSB,
    WHEEL_ANGLE_LSB,
    WHEEL_NODE_IDS,
    Codec,
    Enable,
    EStop,
    EStopCommand,
    Heartbeat,
    MemberFeedback,
    MemberMode,
    MemberSetpoint,
    ModuleFault,
    ModuleState,
    ModuleStatusBits,
    WheelFeedback,
    WheelMode,
    WheelSetpoint,
    is_member,
    member_index,
    wheel_index,
)
from geotruss_hw.sensor_model import SensorFigures, SensorModel, TruthSample

FloatArray = NDArray[np.float64]


class EmulatedFault(StrEnum):
    SILENT = "silent"  # transmits nothing (still obeys the frames it receives)
    STUCK = "stuck"  # motor jammed: the encoder stops changing, no fault bit
    OVER_CURRENT = "over_current"  # current above the trip level: fault bit, module stops
    GARBLED = "garbled"  # every frame it sends is corrupted (wrong length or random payload)


@dataclass(frozen=True)
class PhysicsSample:
    """What the module sensors measure after one physics step."""

    lengths: FloatArray  # (21,) member pin-to-pin lengths [m]
    rates: FloatArray  # (21,) member length rates [m/s]
    forces: FloatArray  # (21,) member axial forces [N], + tension
    wheel_speeds: FloatArray  # (4,) wheel speeds [rad/s], FL FR RL RR
    wheel_torques: FloatArray | None = None  # (4,) [N m]; None: not measured (reported 0)


#: ``physics(member_rates (21,) m/s, wheel_speeds (4,) rad/s, dt s) -> PhysicsSample``.
#: The rates are those the modules apply: rate-limited, zero when holding, zero at an end-stop.
PhysicsBackend = Callable[[FloatArray, FloatArray, float], PhysicsSample]


class SimLike(Protocol):
    """What :func:`physics_from_sim` needs of a simulator (geotruss_sim.sim.TrussSim has it)."""

    @property
    def time(self) -> float: ...

    def step(self, cmd: ActuatorCommandSample, duration: float) -> None: ...

    def state(self) -> Any: ...  # .lengths .rates .forces .wheel_speeds, as TrussStateSample


def physics_from_sim(sim: SimLike) -> PhysicsBackend:
    """A :data:`PhysicsBackend` that steps ``sim`` with the rates the modules apply and reads
    the module sensors from its state (hardware-in-the-loop: the sim stands in for the robot
    behind the CAN bus).  Wheel torques are not measured (reported 0)."""

    def physics(rates: FloatArray, speeds: FloatArray, dt: float) -> PhysicsSample:
        sim.step(ActuatorCommandSample(sim.time, rates.copy(), speeds.copy(), False), dt)
        st = sim.state()
        return PhysicsSample(
            np.asarray(st.lengths, dtype=float),
            np.asarray(st.rates, dtype=float),
            np.asarray(st.forces, dtype=float),
            np.asarray(st.wheel_speeds, dtype=float),
        )

    return physics


def nominal_lengths(params: TrussParams = DEFAULT_PARAMS) -> FloatArray:
    """Pin-to-pin member lengths of the nominal morphology [m], shape (21,)."""
    nodes = nominal_nodes(params)
    return np.asarray(np.linalg.norm(nodes[MEMBERS[:, 0]] - nodes[MEMBERS[:, 1]], axis=1))


@dataclass(frozen=True)
class EmulatorConfig:
    rate_hz: float = 50.0  # feedback rate and thread step rate [Hz]
    heartbeat_hz: float = 10.0  # [Hz]
    setpoint_timeout: float = 0.1  # s without a set-point before the module holds
    encoder_resolution: float = POSITION_LSB  # m per count
    position_gain: float = 4.0  # 1/s, POSITION mode
    wheel_accel_max: float = 40.0  # rad/s^2
    trip_force: float = 1.3 * DEFAULT_PARAMS.member_force_max  # N, member over-current trip
    trip_torque: float = 1.3 * DEFAULT_PARAMS.wheel_torque_max  # N m, wheel over-current trip
    overcurrent_factor: float = 1.5  # injected over-current, times the rated force / torque
    seed: int = 0  # garbling randomness
    params: TrussParams = DEFAULT_PARAMS
    sensors: SensorFigures | None = None  # None: exact feedback (module docstring)
    sensor_seed: int = 0  # the sensor model's random errors

    def __post_init__(self) -> None:
        for name in ("rate_hz", "heartbeat_hz", "setpoint_timeout", "encoder_resolution"):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0.0:
                raise HardwareError(f"EmulatorConfig.{name} must be finite and > 0, got {value}")


@dataclass
class _Module:
    """Mutable firmware state of one module (internal)."""

    node_id: int
    state: ModuleState = ModuleState.DISABLED
    mode: int = 0
    rate_cmd: float = 0.0  # m/s (member) or rad/s (wheel)
    target: float = 0.0  # m extension (member, POSITION mode)
    last_setpoint: float = -math.inf
    position: float = 0.0  # extension [m] (member) or angle [rad] (wheel)
    velocity: float = 0.0
    force: float = 0.0  # N (member) or N m (wheel)
    applied: float = 0.0  # rate / speed the module applies this step
    faults: ModuleFault = ModuleFault.NONE
    watchdog_hold: bool = False
    fb_counter: int = 0
    hb_counter: int = 0
    injected: set[EmulatedFault] = field(default_factory=set)
    setpoints_received: int = 0
    last_setpoint_frame: MemberSetpoint | WheelSetpoint | None = None


class ModuleEmulator:
    """The 25 modules on one ``can.BusABC``.  See the module docstring."""

    def __init__(
        self,
        bus: can.BusABC,
        config: EmulatorConfig | None = None,
        physics: PhysicsBackend | None = None,
        initial_lengths: FloatArray | None = None,
    ) -> None:
        self.bus = bus
        self.config = config if config is not None else EmulatorConfig()
        self.physics = physics
        self.codec = Codec()
        p = self.config.params
        self._stroke = p.length_max - p.length_min
        lengths = nominal_lengths(p) if initial_lengths is None else np.asarray(initial_lengths)
        if lengths.shape != (N_MEMBERS,):
            raise HardwareError(f"initial_lengths must have shape (21,), got {lengths.shape}")
        self._modules = {n: _Module(n) for n in MODULE_NODE_IDS}
        for n in MEMBER_NODE_IDS:
            ext = float(lengths[member_index(n)]) - p.length_min
            self._modules[n].position = min(max(ext, 0.0), self._stroke)
        self._rng = np.random.default_rng(self.config.seed)
        self._lock = threading.RLock()
        self._thread: threading.Thread | None = None
        self._stop_event = threading.Event()
        self.time = 0.0
        self.steps = 0
        self.rx_frames = 0
        self.rx_errors = 0
        self.tx_frames = 0
        self.tx_errors = 0
        self.estop_frames = 0
        self._hb_every = max(1, round(self.config.rate_hz / self.config.heartbeat_hz))
        s = self.config.sensors
        self.sensors = None if s is None else SensorModel(s, seed=self.config.sensor_seed)

    # -- faults ---------------------------------------------------------------------------

    def inject(self, node_id: int, fault: EmulatedFault) -> None:
        """Make module ``node_id`` show ``fault`` from the next step on."""
        with self._lock:
            self._modules[node_id].injected.add(EmulatedFault(fault))

    def clear(self, node_id: int, fault: EmulatedFault | None = None) -> None:
        """Remove one injected fault (or all of them) from module ``node_id``."""
        with self._lock:
            inj = self._modules[node_id].injected
            if fault is None:
                inj.clear()
            else:
                inj.discard(EmulatedFault(fault))

    # -- observation (tests, HIL) -----------------------------------------------------------

    def extensions(self) -> FloatArray:
        """True actuator extensions [m], (21,)."""
        with self._lock:
            return np.array([self._modules[n].position for n in MEMBER_NODE_IDS])

    def lengths(self) -> FloatArray:
        """True pin-to-pin member lengths [m], (21,)."""
        return self.extensions() + self.config.params.length_min

    def wheel_speeds(self) -> FloatArray:
        with self._lock:
            return np.array([self._modules[n].velocity for n in WHEEL_NODE_IDS])

    def applied_rates(self) -> FloatArray:
        """Member rates the modules applied in the last step [m/s], (21,)."""
        with self._lock:
            return np.array([self._modules[n].applied for n in MEMBER_NODE_IDS])

    def state_of(self, node_id: int) -> ModuleState:
        with self._lock:
            return self._modules[node_id].state

    def faults_of(self, node_id: int) -> ModuleFault:
        with self._lock:
            return self._modules[node_id].faults

    def last_setpoint(self, node_id: int) -> MemberSetpoint | WheelSetpoint | None:
        with self._lock:
            return self._modules[node_id].last_setpoint_frame

    def setpoints_received(self, node_id: int) -> int:
        with self._lock:
            return self._modules[node_id].setpoints_received

    def moving(self, node_id: int) -> bool:
        """Whether module ``node_id`` applied a non-zero rate / has non-zero speed."""
        with self._lock:
            m = self._modules[node_id]
            return abs(m.applied) > 0.0 or (not is_member(node_id) and abs(m.velocity) > 0.0)

    # -- stepping ---------------------------------------------------------------------------

    def step(self, dt: float | None = None) -> None:
        """One firmware tick of every module: receive, control, move, transmit."""
        dt = 1.0 / self.config.rate_hz if dt is None else float(dt)
        with self._lock:
            self.time += dt
            self.steps += 1
            self._receive()
            self._control_and_move(dt)
            self._transmit()

    def start(self) -> None:
        """Run :meth:`step` in a daemon thread at ``rate_hz`` (absolute deadlines)."""
        if self._thread is not None:
            return
        self._stop_event.clear()
        self._thread = threading.Thread(target=self._run, name="module-emulator", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the thread (if running)."""
        self._stop_event.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None

    def shutdown(self) -> None:
        """Stop the thread and close the emulator's bus."""
        self.stop()
        self.bus.shutdown()

    def _run(self) -> None:
        period = 1.0 / self.config.rate_hz
        deadline = time.monotonic()
        while not self._stop_event.is_set():
            deadline += period
            try:
                self.step(period)
            except (can.CanError, OSError):
                self.tx_errors += 1
            delay = deadline - time.monotonic()
            if delay > 0.0:
                self._stop_event.wait(delay)
            else:
                deadline = time.monotonic()  # overrun: do not try to catch up

    # -- firmware ---------------------------------------------------------------------------

    def _receive(self) -> None:
        while True:
            try:
                msg = self.bus.recv(timeout=0.0)
            except (can.CanError, OSError):
                self.rx_errors += 1
                return
            if msg is None:
                return
            self.rx_frames += 1
            try:
                frame = self.codec.decode(msg)
            except ProtocolError:
                self.rx_errors += 1
                continue
            self._handle(frame)

    def _handle(self, frame: object) -> None:
        match frame:
            case EStop(command=EStopCommand.STOP):
                self.estop_frames += 1
                for m in self._modules.values():
                    m.state = ModuleState.ESTOP
                    m.rate_cmd = 0.0
            case EStop(command=EStopCommand.RELEASE):
                for m in self._modules.values():
                    if m.state == ModuleState.ESTOP:
                        m.state = ModuleState.DISABLED
            case Enable():
                targets = (
                    self._modules.values()
                    if frame.node_id == 0
                    else [self._modules[frame.node_id]]
                    if frame.node_id in self._modules
                    else []
                )
                for m in targets:
                    if frame.clear_faults and EmulatedFault.OVER_CURRENT not in m.injected:
                        m.faults = ModuleFault.NONE
                        if m.state == ModuleState.FAULT:
                            m.state = ModuleState.DISABLED
                    if m.state in (ModuleState.ESTOP, ModuleState.FAULT):
                        continue
                    m.state = ModuleState.ENABLED if frame.enable else ModuleState.DISABLED
            case MemberSetpoint() | WheelSetpoint() if frame.node_id in self._modules:
                m = self._modules[frame.node_id]
                m.mode = int(frame.mode)
                m.rate_cmd = frame.rate if isinstance(frame, MemberSetpoint) else frame.speed
                m.target = frame.target if isinstance(frame, MemberSetpoint) else 0.0
                m.last_setpoint = self.time
                m.setpoints_received += 1
                m.last_setpoint_frame = frame
            case _:
                pass  # other modules' feedback and heartbeats, the bridge heartbeat

    def _control_and_move(self, dt: float) -> None:
        p = self.config.params
        cfg = self.config
        for m in self._modules.values():
            timed_out = self.time - m.last_setpoint > cfg.setpoint_timeout + 1e-9
            m.watchdog_hold = m.state == ModuleState.ENABLED and timed_out
            active = m.state == ModuleState.ENABLED and not timed_out
            if is_member(m.node_id):
                u = 0.0
                if active and m.mode == MemberMode.RATE:
                    u = m.rate_cmd
                elif active and m.mode == MemberMode.POSITION:
                    u = cfg.position_gain * (m.target - m.position)
                u = min(max(u, -p.member_rate_max), p.member_rate_max)
                if (m.position >= self._stroke and u > 0.0) or (m.position <= 0.0 and u < 0.0):
                    u = 0.0  # end-stop switch
                if EmulatedFault.STUCK in m.injected:
                    u = 0.0
                m.applied = u
            else:
                target = m.rate_cmd if active and m.mode == WheelMode.SPEED else 0.0
                target = min(max(target, -p.wheel_speed_max), p.wheel_speed_max)
                dv = cfg.wheel_accel_max * dt
                m.applied = m.velocity + min(max(target - m.velocity, -dv), dv)
        if self.physics is None:
            self._move_internal(dt)
        else:
            self._move_external(dt)
        for m in self._modules.values():
            rated = p.member_force_max if is_member(m.node_id) else p.wheel_torque_max
            if EmulatedFault.OVER_CURRENT in m.injected:
                m.force = cfg.overcurrent_factor * rated * (1.0 if m.force >= 0.0 else -1.0)
            trip = cfg.trip_force if is_member(m.node_id) else cfg.trip_torque
            if abs(m.force) > trip:
                m.faults |= ModuleFault.OVER_CURRENT
                if m.state != ModuleState.ESTOP:
                    m.state = ModuleState.FAULT

    def _move_internal(self, dt: float) -> None:
        for m in self._modules.values():
            if is_member(m.node_id):
                new = min(max(m.position + m.applied * dt, 0.0), self._stroke)
                m.velocity = (new - m.position) / dt
                m.position = new
                m.force = 0.0
            else:
                m.velocity = m.applied
                m.position = (m.position + m.velocity * dt) % (2.0 * math.pi)
                m.force = 0.0

    def _move_external(self, dt: float) -> None:
        assert self.physics is not None
        p = self.config.params
        rates = np.array([self._modules[n].applied for n in MEMBER_NODE_IDS])
        speeds = np.array([self._modules[n].applied for n in WHEEL_NODE_IDS])
        sample = self.physics(rates, speeds, dt)
        torques = (
            np.zeros(N_WHEELS) if sample.wheel_torques is None else np.asarray(sample.wheel_torques)
        )
        for n in MEMBER_NODE_IDS:
            m, i = self._modules[n], member_index(n)
            if EmulatedFault.STUCK not in m.injected:
                m.position = float(sample.lengths[i]) - p.length_min
            m.velocity = float(sample.rates[i]) if EmulatedFault.STUCK not in m.injected else 0.0
            m.force = float(sample.forces[i])
        for n in WHEEL_NODE_IDS:
            m, k = self._modules[n], wheel_index(n)
            m.velocity = float(sample.wheel_speeds[k])
            m.position = (m.position + m.velocity * dt) % (2.0 * math.pi)
            m.force = float(torques[k])

    def _status(self, m: _Module) -> ModuleStatusBits:
        member = is_member(m.node_id)
        return ModuleStatusBits(
            state=m.state,
            at_limit_low=member and m.position <= 0.0,
            at_limit_high=member and m.position >= self._stroke,
            watchdog_hold=m.watchdog_hold,
            faults=m.faults,
            counter=m.fb_counter,
        )

    def _measured(self) -> dict[int, tuple[float, float]] | None:
        """Per module, the (position, force) / (angle, speed) its sensors report this step, from
        the sensor model (None without one)."""
        if self.sensors is None:
            return None
        p = self.config.params
        members = [self._modules[n] for n in MEMBER_NODE_IDS]
        wheels = [self._modules[n] for n in WHEEL_NODE_IDS]
        truth = TruthSample(
            self.time,
            np.array([m.position for m in members]) + p.length_min,
            np.array([m.force for m in members]),
            np.array([m.velocity for m in members]),
            np.array([m.position for m in wheels]),
            np.array([m.velocity for m in wheels]),
        )
        meas = self.sensors.measure(truth)
        out: dict[int, tuple[float, float]] = {}
        for n in MEMBER_NODE_IDS:
            i = member_index(n)
            out[n] = (float(meas.lengths[i]) - p.length_min, float(meas.forces[i]))
        for n in WHEEL_NODE_IDS:
            k = wheel_index(n)
            out[n] = (float(meas.wheel_angles[k]), float(meas.wheel_speeds[k]))
        return out

    def _feedback(self, m: _Module, measured: dict[int, tuple[float, float]] | None) -> can.Message:
        status = self._status(m)
        m.fb_counter = (m.fb_counter + 1) & 0xF
        if is_member(m.node_id):
            if measured is not None:
                position, force = measured[m.node_id]
            else:
                res = self.config.encoder_resolution
                position, force = round(m.position / res) * res, m.force
            return self.codec.encode(MemberFeedback(m.node_id, position, m.velocity, force, status))
        if measured is not None:
            angle, speed = measured[m.node_id]
        else:
            angle, speed = round(m.position / WHEEL_ANGLE_LSB) * WHEEL_ANGLE_LSB, m.velocity
        return self.codec.encode(WheelFeedback(m.node_id, angle, speed, m.force, status))

    def _garble(self, msg: can.Message) -> can.Message:
        data = bytes(msg.data)
        kind = int(self._rng.integers(0, 3))
        if kind == 0:  # truncated
            data = data[: int(self._rng.integers(0, len(data)))]
        elif kind == 1 and len(data) < 8:  # over-long
            extra = int(self._rng.integers(1, 9 - len(data)))
            data = data + bytes(self._rng.integers(0, 256, extra, dtype=np.uint8).tolist())
        else:  # random payload of the right length
            data = bytes(self._rng.integers(0, 256, len(data), dtype=np.uint8).tolist())
        return can.Message(arbitration_id=msg.arbitration_id, is_extended_id=False, data=data)

    def _send(self, m: _Module, msg: can.Message) -> None:
        if EmulatedFault.GARBLED in m.injected:
            msg = self._garble(msg)
        try:
            self.bus.send(msg)
            self.tx_frames += 1
        except (can.CanError, OSError):
            self.tx_errors += 1

    def _transmit(self) -> None:
        heartbeat = self.steps % self._hb_every == 0
        measured = self._measured()
        for m in self._modules.values():
            if EmulatedFault.SILENT in m.injected:
                continue
            self._send(m, self._feedback(m, measured))
            if heartbeat:
                m.hb_counter = (m.hb_counter + 1) & 0xFF
                self._send(m, self.codec.encode(Heartbeat(m.node_id, m.state, m.hb_counter)))


__all__ = [
    "EmulatedFault",
    "EmulatorConfig",
    "ModuleEmulator",
    "PhysicsBackend",
    "PhysicsSample",
    "SimLike",
    "nominal_lengths",
    "physics_from_sim",
]
