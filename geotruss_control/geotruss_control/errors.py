"""The one exception root of geotruss_control and its specialisations."""

from __future__ import annotations

from geotruss_core.errors import GeoTrussError


class ControlError(GeoTrussError):
    """Root of every error raised by geotruss_control."""


class ConfigError(ControlError, ValueError):
    """A controller parameter of the wrong type or out of range."""


class PlanError(ControlError, ValueError):
    """A step plan that the controller cannot track (wrong shape, non-finite, inconsistent)."""


class StateError(ControlError, ValueError):
    """A truss state sample that is malformed or non-finite."""


class SolverError(ControlError, RuntimeError):
    """The QP solver failed (raised with the solver's own error as ``__cause__``)."""
