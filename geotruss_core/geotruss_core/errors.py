"""The error root of every GeoTrussRover package.

Each package has one root of its own, derived from :class:`GeoTrussError` (``PlannerError``,
``ControlError``, ``SimError``, ``HardwareError``, ``RecordingError``, ``GraphError``), so that a
caller can catch one package's errors, or all of the project's, and let everything else through.
Messages name the valid range of what was wrong.
"""

from __future__ import annotations


class GeoTrussError(Exception):
    """Root of every error raised on purpose by GeoTrussRover code."""
