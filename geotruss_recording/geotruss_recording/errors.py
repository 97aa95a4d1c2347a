"""The one exception root of the recording subpackage."""

from __future__ import annotations

from geotruss_core.errors import GeoTrussError


class RecordingError(GeoTrussError):
    """Root of every error raised by :mod:`geotruss_recording`.

    Subclasses name the stage that failed; lower-level errors are chained (``raise ... from err``).
    """


class SchemaError(RecordingError):
    """A message definition could not be found or parsed."""


class ConfigError(RecordingError):
    """A recorder / analyzer / replay parameter is missing, malformed or of the wrong type."""


class McapFileError(RecordingError):
    """A recording could not be opened, written or read (missing file, not an MCAP, I/O error)."""
