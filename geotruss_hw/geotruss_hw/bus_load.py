"""The CAN bus-load budget: bits per frame, frames per second, share of the bit rate.

The bridge and the 25 modules must leave the bus at most half loaded at 50 Hz with worst-case bit
stuffing (``geotruss-hw-protocol busload`` prints the budget; README, "CAN protocol").
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import can

from geotruss_hw.protocol import MEMBER_NODE_IDS, WHEEL_NODE_IDS, load_database

__all__ = ["BusLoad", "LoadRow", "bus_load", "frame_bits", "measured_load"]


def frame_bits(dlc: int, worst_case_stuffing: bool = True) -> int:
    """Bits on the wire of one classic CAN 2.0A data frame with ``dlc`` data bytes.

    47 fixed bits (SOF, 11-bit id, RTR, IDE, r0, DLC, CRC 15, CRC delimiter, ACK slot and
    delimiter, EOF 7, intermission 3) + 8 * dlc.  Stuffing applies to the 34 + 8 * dlc bits from
    SOF to the end of the CRC; the worst case is one stuff bit per 4 bits after the first
    (Davis et al., 2007): floor((34 + 8 * dlc - 1) / 4).
    """
    if not 0 <= dlc <= 8:
        raise ValueError(f"classic CAN DLC must be 0..8, got {dlc}")
    bits = 47 + 8 * dlc
    if worst_case_stuffing:
        bits += (34 + 8 * dlc - 1) // 4
    return bits


@dataclass(frozen=True)
class LoadRow:
    """One kind of frame in the budget: how many, how long, how often."""

    frame: str
    ids: str
    count: int
    dlc: int
    bits_nominal: int
    bits_worst: int
    rate_hz: float

    @property
    def bits_per_s(self) -> float:
        return self.count * self.bits_worst * self.rate_hz


@dataclass(frozen=True)
class BusLoad:
    """The bus-load budget: its rows and the bit rate they share."""

    rows: tuple[LoadRow, ...]
    bitrate: float

    @property
    def bits_per_s(self) -> float:
        return sum(r.bits_per_s for r in self.rows)

    @property
    def nominal_bits_per_s(self) -> float:
        return sum(r.count * r.bits_nominal * r.rate_hz for r in self.rows)

    @property
    def load(self) -> float:
        """Worst-case (stuffed) load as a fraction of the bit rate."""
        return self.bits_per_s / self.bitrate

    def table(self) -> str:
        """Markdown table of the budget."""
        out = [
            "| frame | ids | frames | DLC | bits (no stuffing) | bits (worst stuffing) "
            "| rate [Hz] | load [bit/s] | share of bit rate |",
            "|---|---|---:|---:|---:|---:|---:|---:|---:|",
        ]
        for r in self.rows:
            out.append(
                f"| {r.frame} | {r.ids} | {r.count} | {r.dlc} | {r.bits_nominal} | "
                f"{r.bits_worst} | {r.rate_hz:g} | {r.bits_per_s:,.0f} | "
                f"{100 * r.bits_per_s / self.bitrate:.2f} % |"
            )
        out.append(
            f"| **total** (worst case) | | {sum(r.count for r in self.rows)} | | | | | "
            f"**{self.bits_per_s:,.0f}** | **{100 * self.load:.1f} %** |"
        )
        out.append(
            f"| total without stuffing | | | | | | | {self.nominal_bits_per_s:,.0f} | "
            f"{100 * self.nominal_bits_per_s / self.bitrate:.1f} % |"
        )
        return "\n".join(out)


def bus_load(
    rate_hz: float = 50.0,
    heartbeat_hz: float = 10.0,
    bitrate: float = 1_000_000.0,
    estop_repeat: bool = True,
) -> BusLoad:
    """Bus-load budget: set-points and feedback at ``rate_hz``, heartbeats at ``heartbeat_hz``.

    ``estop_repeat`` adds the e-stop frame repeated every period (the worst case: it is only
    sent while an e-stop is latched).  Enable frames are sporadic and left out.
    """
    db = load_database()

    def dlc(name: str) -> int:
        return int(db.get_message_by_name(name).length)

    def row(frame: str, ids: str, count: int, msg: str, rate: float) -> LoadRow:
        n = dlc(msg)
        return LoadRow(frame, ids, count, n, frame_bits(n, False), frame_bits(n, True), rate)

    nm, nw = len(MEMBER_NODE_IDS), len(WHEEL_NODE_IDS)
    rows = [
        row("member set-point", "0x101-0x115", nm, "MemberSetpoint_01", rate_hz),
        row("wheel set-point", "0x116-0x119", nw, "WheelSetpoint_22", rate_hz),
        row("member feedback", "0x181-0x195", nm, "MemberFeedback_01", rate_hz),
        row("wheel feedback", "0x196-0x199", nw, "WheelFeedback_22", rate_hz),
        row("module heartbeat", "0x701-0x719", nm + nw, "Heartbeat_01", heartbeat_hz),
        row("bridge heartbeat", "0x700", 1, "Heartbeat_Bridge", heartbeat_hz),
    ]
    if estop_repeat:
        rows.append(row("e-stop (while latched)", "0x000", 1, "EStop", rate_hz))
    return BusLoad(tuple(rows), float(bitrate))


def measured_load(
    messages: Sequence[can.Message], duration_s: float, bitrate: float = 1_000_000.0
) -> float:
    """Worst-case-stuffed load fraction of a recorded frame sequence spanning ``duration_s``."""
    if duration_s <= 0.0:
        raise ValueError("duration must be > 0")
    bits = sum(frame_bits(len(m.data)) for m in messages if not m.is_error_frame)
    return bits / duration_s / bitrate
