"""Fault reports of the hardware bridge: severity, fault codes and the event record.

The node turns each :class:`FaultEvent` into a log line and a ``/diagnostics`` entry; the
severities use the numbers of ``diagnostic_msgs/DiagnosticStatus`` so that they map one to one.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum, StrEnum

from geotruss_hw.protocol import module_name

__all__ = ["FaultCode", "FaultEvent", "Severity"]


class Severity(IntEnum):
    """Same numbers as diagnostic_msgs/DiagnosticStatus levels."""

    OK = 0
    WARN = 1
    ERROR = 2


class FaultCode(StrEnum):
    """What a :class:`FaultEvent` is about (the ``code`` key of the node's diagnostics)."""

    ESTOP = "estop"
    MODULE_SILENT = "module_silent"
    FEEDBACK_LOST = "feedback_lost"
    STUCK = "stuck_member"
    OVER_CURRENT = "over_current"
    MODULE_FAULT = "module_fault"
    MODULE_DISABLED = "module_disabled"
    GARBLED_FRAME = "garbled_frame"
    GARBLED_BURST = "garbled_burst"
    BUS_ERROR = "bus_error"
    BUS_OFF = "bus_off"
    BUS_RECOVERED = "bus_recovered"
    TX_OVERFLOW = "tx_overflow"
    COMMAND_CLAMPED = "command_clamped"
    COMMAND_INVALID = "command_invalid"
    COMMAND_TIMEOUT = "command_timeout"
    FK_FAILED = "fk_failed"
    ESTIMATOR_FAILED = "estimator_failed"  # the state estimator raised: state published invalid
    RESET = "reset"


@dataclass(frozen=True)
class FaultEvent:
    """One change of the bridge's fault state: raised, latched, or cleared (``Severity.OK``)."""

    stamp: float  # bridge time [s]
    code: FaultCode
    severity: Severity
    message: str
    node_id: int | None = None
    latched: bool = False  # motion stays stopped until reset()

    def describe(self) -> str:
        where = f" [{module_name(self.node_id)}]" if self.node_id is not None else ""
        return f"{self.code}{where}: {self.message}"
