"""The capability map (``geotruss-capability``): per step height and member force limit, whether
a plan exists, whether the sim climb passes, or which bound proves that no plan exists."""

from __future__ import annotations

from .cells import Cell, CellResult, LimitEvidence, PlanOutcome, SimOutcome, grid, parse_heights
from .cli import main
from .errors import CapabilityError

__all__ = [
    "CapabilityError",
    "Cell",
    "CellResult",
    "LimitEvidence",
    "PlanOutcome",
    "SimOutcome",
    "grid",
    "main",
    "parse_heights",
]
