"""The DBC protocol: shipped file, ids, round trips, an independent decoder, bus load."""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import can
import numpy as np
import pytest
from hw_rig import Rig, rate_command

from geotruss_hw import protocol, protocol_cli
from geotruss_hw.bridge_values import ModuleSetpoints
from geotruss_hw.bus_load import bus_load, frame_bits, measured_load
from geotruss_hw.emulator import EmulatedFault
from geotruss_hw.errors import ProtocolError
from geotruss_hw.protocol import (
    MEMBER_NODE_IDS,
    MODULE_NODE_IDS,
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
)

REPO = Path(__file__).resolve().parents[2]

# ------------------------------------------------------------------------------------------
# An independent decoder, written from the DBC text (BO_ / SG_ lines) without cantools.
# ------------------------------------------------------------------------------------------

_BO = re.compile(r"^BO_ (\d+) (\w+): (\d+) (\w+)\s*$")
_SG = re.compile(
    r"^\s+SG_ (\w+) : (\d+)\|(\d+)@([01])([+-]) \(([-+0-9.eE]+),([-+0-9.eE]+)\) "
    r"\[([-+0-9.eE]+)\|([-+0-9.eE]+)\] \"([^\"]*)\""
)


@dataclass(frozen=True)
class Sig:
    name: str
    start: int
    size: int
    little_endian: bool
    signed: bool
    scale: float
    offset: float


@dataclass(frozen=True)
class Msg:
    frame_id: int
    name: str
    dlc: int
    signals: tuple[Sig, ...]


def parse_dbc(text: str) -> dict[int, Msg]:
    messages: dict[int, Msg] = {}
    current: tuple[int, str, int] | None = None
    sigs: list[Sig] = []

    def flush() -> None:
        if current is not None:
            fid, name, dlc = current
            messages[fid] = Msg(fid, name, dlc, tuple(sigs))

    for line in text.splitlines():
        if m := _BO.match(line):
            flush()
            current, sigs = (int(m[1]), m[2], int(m[3])), []
        elif m := _SG.match(line):
            assert current is not None
            sigs.append(
                Sig(m[1], int(m[2]), int(m[3]), m[4] == "1", m[5] == "-", float(m[6]), float(m[7]))
            )
        elif not line.strip():
            flush()
            current = None
    flush()
    return messages


def decode_independent(db: dict[int, Msg], frame_id: int, data: bytes) -> dict[str, float]:
    msg = db[frame_id]
    if len(data) != msg.dlc:
        raise ValueError(f"{msg.name}: length {len(data)} != {msg.dlc}")
    word = int.from_bytes(data, "little")
    out = {}
    for s in msg.signals:
        assert s.little_endian, "the protocol is little endian only"
        raw = (word >> s.start) & ((1 << s.size) - 1)
        if s.signed and raw & (1 << (s.size - 1)):
            raw -= 1 << s.size
        out[s.name] = raw * s.scale + s.offset
    return out


# ------------------------------------------------------------------------------------------


def test_shipped_dbc_is_the_rendered_protocol() -> None:
    shipped = protocol.dbc_text()
    assert shipped == protocol.render_dbc(), "regenerate: geotruss-hw-protocol dbc"
    on_disk = (REPO / "geotruss_hw" / "geotruss_hw" / "geotruss.dbc").read_text()
    assert on_disk == shipped


def test_frame_ids() -> None:
    db = protocol.load_database()
    ids = [m.frame_id for m in db.messages]
    assert len(ids) == len(set(ids))
    assert all(0 <= i < 0x800 for i in ids), "11-bit ids"
    assert all(not m.is_extended_frame for m in db.messages)
    assert min(ids) == protocol.ESTOP_ID == 0  # e-stop wins every arbitration
    # base + node id, node ids 1..21 members in MEMBERS order, 22..25 wheels FL FR RL RR
    assert MEMBER_NODE_IDS == tuple(range(1, 22))
    assert WHEEL_NODE_IDS == (22, 23, 24, 25)
    for n in MODULE_NODE_IDS:
        for base in (0x080, 0x100, 0x180, 0x700):
            db.get_message_by_frame_id(base + n)
    assert protocol.module_name(1) == "member_01 (FL-FR)"
    assert protocol.module_name(25) == "wheel_RR"
    # Set-points always win arbitration against feedback, feedback against heartbeats.
    assert max(protocol.SETPOINT_BASE + n for n in MODULE_NODE_IDS) < protocol.FEEDBACK_BASE
    assert max(protocol.FEEDBACK_BASE + n for n in MODULE_NODE_IDS) < protocol.HEARTBEAT_BASE


FRAMES = [
    EStop(EStopCommand.STOP, 7),
    EStop(EStopCommand.RELEASE, 255),
    Enable(0, True, True),
    Enable(13, False, False),
    MemberSetpoint(1, MemberMode.RATE, 0.0065, 0.0, 3),
    MemberSetpoint(21, MemberMode.POSITION, -0.001, 0.15731, 15),
    WheelSetpoint(22, WheelMode.SPEED, -4.034, 1),
    WheelSetpoint(25, WheelMode.HOLD, 0.0, 0),
    MemberFeedback(
        9,
        0.123455,
        -0.006499,
        -53.99,
        ModuleStatusBits(ModuleState.ENABLED, False, True, True, ModuleFault.STALL, 9),
    ),
    WheelFeedback(
        24,
        6.2831,
        3.999,
        -1.5,
        ModuleStatusBits(ModuleState.FAULT, faults=ModuleFault.OVER_CURRENT | ModuleFault.ENCODER),
    ),
    Heartbeat(17, ModuleState.ESTOP, 200),
]


@pytest.mark.parametrize("frame", FRAMES, ids=lambda f: type(f).__name__)
def test_round_trip(frame: protocol.Frame) -> None:
    codec = Codec()
    back = codec.decode(codec.encode(frame))
    assert type(back) is type(frame)
    for name, value in vars(frame).items():
        got = getattr(back, name)
        if isinstance(value, float):
            assert got == pytest.approx(value, abs=1e-4), name
        else:
            assert got == value, name


def test_strict_decoding() -> None:
    codec = Codec()
    good = codec.encode(Heartbeat(3, ModuleState.ENABLED, 1))
    cases = {
        "DLC": can.Message(arbitration_id=good.arbitration_id, is_extended_id=False, data=b"\x02"),
        "unknown": can.Message(arbitration_id=0x7F0, is_extended_id=False, data=b"\x00\x00"),
        "extended": can.Message(arbitration_id=0x703, is_extended_id=True, data=b"\x02\x00"),
        "enum": can.Message(arbitration_id=0x703, is_extended_id=False, data=b"\x07\x00"),
        "error": can.Message(arbitration_id=0x40, is_error_frame=True, is_extended_id=False),
    }
    for name, msg in cases.items():
        with pytest.raises(ProtocolError):
            codec.decode(msg)
        assert name


def test_recorded_frames_decode_identically(make_rig: Callable[..., Rig]) -> None:
    """Every frame of a run (commands, feedback, heartbeats, e-stop, enable, faults) decodes
    to the same values with cantools and with the independent decoder above."""
    rig = make_rig()
    ramp = np.linspace(-0.006, 0.006, 21)
    rig.run(60, lambda t: rate_command(0.0, 2.0 * math.sin(t)) if t < 0.5 else None)
    rig.run(60, ModuleSetpoints(ramp, np.array([1.0, -1.0, 2.0, -2.0])))
    rig.emulator.inject(12, EmulatedFault.OVER_CURRENT)
    rig.run(5)
    rig.bridge.emergency_stop(rig.t)
    rig.run(5)
    rig.bridge.reset(rig.t)
    rig.run(10)
    rig.sniff()
    recorded = rig.recorded
    assert len(recorded) > 5000
    independent = parse_dbc(protocol.dbc_text())
    db = protocol.load_database()
    assert set(independent) == {m.frame_id for m in db.messages}
    seen = set()
    for msg in recorded:
        data = bytes(msg.data)
        ref = db.decode_message(msg.arbitration_id, data, decode_choices=False)
        mine = decode_independent(independent, msg.arbitration_id, data)
        assert isinstance(ref, dict)
        assert set(ref) == set(mine)
        for k, v in ref.items():
            assert isinstance(v, int | float), (msg, k)
            assert float(v) == pytest.approx(mine[k], rel=1e-12, abs=1e-12), (msg, k)
        seen.add(db.get_message_by_frame_id(msg.arbitration_id).name.split("_")[0])
    assert seen == {
        "EStop",
        "Enable",
        "MemberSetpoint",
        "WheelSetpoint",
        "MemberFeedback",
        "WheelFeedback",
        "Heartbeat",
    }


def test_frame_bits() -> None:
    # Classic CAN 2.0A: 47 + 8n bits, worst-case stuffing floor((34 + 8n - 1) / 4).
    assert [frame_bits(n, False) for n in (0, 8)] == [47, 111]
    assert [frame_bits(n) for n in (0, 1, 2, 4, 6, 8)] == [55, 65, 75, 95, 115, 135]


def test_bus_load_budget_below_half() -> None:
    load = bus_load(50.0, 10.0, 1_000_000)
    assert load.load < 0.5
    assert load.bits_per_s == pytest.approx(331_750)
    assert "**33.2 %**" in load.table()
    assert protocol_cli.main(["busload"]) == 0


def test_measured_bus_load_at_50hz(make_rig: Callable[..., Rig]) -> None:
    """All frames on the wire during 2 s of motion, at their worst-case stuffed length."""
    rig = make_rig()
    rig.run(20, rate_command(0.003, 1.0))
    rig.sniff()
    rig.recorded.clear()
    rig.run(100, rate_command(0.003, 1.0))
    rig.sniff()
    measured = measured_load(rig.recorded, 100 * rig.dt)
    budget = bus_load(estop_repeat=False).load
    assert measured < 0.5
    assert measured == pytest.approx(budget, rel=0.01)


def test_readme_bus_load_table() -> None:
    readme = REPO / "README.md"
    if not readme.exists() or "## CAN bus load" not in readme.read_text():
        pytest.skip("README has no CAN bus load section yet")
    assert bus_load().table() in readme.read_text()
