"""The one exception root of geotruss_sim."""

from __future__ import annotations

from geotruss_core.errors import GeoTrussError


class SimError(GeoTrussError, RuntimeError):
    """Root of every error raised by geotruss_sim (bad scenario, model build, unstable step)."""


class ScenarioError(SimError, ValueError):
    """A scenario file or value that is missing, malformed or out of range."""


class SimInstabilityError(SimError):
    """MuJoCo reported a bad acceleration, or the state became non-finite."""
