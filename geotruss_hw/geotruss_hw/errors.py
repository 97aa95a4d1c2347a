"""The one exception root of geotruss_hw and its specialisations."""

from __future__ import annotations

from geotruss_core.errors import GeoTrussError

__all__ = ["BusError", "ConfigError", "HardwareError", "ProtocolError"]


class HardwareError(GeoTrussError):
    """Root of every error raised by geotruss_hw (protocol, bus, configuration)."""


class ProtocolError(HardwareError):
    """A frame that does not match the DBC: unknown id, wrong length, invalid field value."""


class BusError(HardwareError):
    """The CAN bus failed (open, send, receive, bus-off)."""


class ConfigError(HardwareError):
    """A bridge parameter has the wrong type or is out of range."""
