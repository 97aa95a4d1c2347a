"""Bus faults on the bridge's side of a virtual CAN bus, for tests of the bridge's recovery.

:class:`FaultInjectionBus` wraps the bridge's bus to fail like a SocketCAN interface: while its
:class:`BusFaultSwitch` says bus-off, an error frame flagged bus-off, then ``CanOperationError``
on send and receive, and ``CanInitializationError`` on reopening, until the condition is
cleared; with ``tx_full`` sends fail with ENOBUFS (transmit queue full) while the bus stays up.
"""

from __future__ import annotations

import errno
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import can

__all__ = ["CAN_ERR_BUSOFF", "BusFaultSwitch", "FaultInjectionBus"]

#: Linux SocketCAN error class of a bus-off error frame (linux/can/error.h CAN_ERR_BUSOFF).
CAN_ERR_BUSOFF = 0x40


@dataclass
class BusFaultSwitch:
    """Shared bus-off condition for :class:`FaultInjectionBus` instances (thread-safe enough:
    a bool and an int written by the test, read by the bridge)."""

    bus_off: bool = False
    tx_full: bool = False  # sends fail with ENOBUFS (transmit queue full), the bus stays up
    pending_error_frames: int = 0
    open_attempts: int = 0
    failed_opens: int = 0

    def set_bus_off(self, on: bool = True) -> None:
        """Enter (one bus-off error frame is delivered first) or leave the bus-off condition."""
        if on and not self.bus_off:
            self.pending_error_frames += 1
        self.bus_off = on

    def factory(self, channel: str, **kwargs: Any) -> Callable[[], can.BusABC]:
        """Bus factory for the bridge: a virtual bus on ``channel`` wrapped with this switch."""

        def make() -> can.BusABC:
            self.open_attempts += 1
            if self.bus_off:
                self.failed_opens += 1
                raise can.CanInitializationError(f"{channel}: controller is bus-off")
            return FaultInjectionBus(can.Bus(interface="virtual", channel=channel, **kwargs), self)

        return make


class FaultInjectionBus(can.BusABC):
    """A bus wrapper that fails like a bus-off SocketCAN interface while its switch is set."""

    def __init__(self, inner: can.BusABC, switch: BusFaultSwitch) -> None:
        self.inner = inner
        self.switch = switch
        super().__init__(channel=getattr(inner, "channel_info", "virtual"))

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        if self.switch.bus_off:
            raise can.CanOperationError("Network is down (bus-off)", error_code=errno.ENETDOWN)
        if self.switch.tx_full:
            raise can.CanOperationError(
                "Failed to transmit: No buffer space available", error_code=errno.ENOBUFS
            )
        self.inner.send(msg, timeout)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        if self.switch.pending_error_frames > 0:
            self.switch.pending_error_frames -= 1
            err = can.Message(
                arbitration_id=CAN_ERR_BUSOFF, is_error_frame=True, is_extended_id=False, dlc=8
            )
            return err, False
        if self.switch.bus_off:
            raise can.CanOperationError("Network is down (bus-off)", error_code=errno.ENETDOWN)
        return self.inner.recv(timeout), False

    def shutdown(self) -> None:
        try:
            self.inner.shutdown()
        finally:
            super().shutdown()
