"""The capability map's exception root."""

from __future__ import annotations

from geotruss_core.errors import GeoTrussError


class CapabilityError(GeoTrussError, ValueError):
    """Bad input to the capability map (a cell, a height list, a result file); exit code 2."""
