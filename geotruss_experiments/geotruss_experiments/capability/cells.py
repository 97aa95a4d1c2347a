"""The capability map's cells: one (step height, member force limit) pair and what was found there.

A cell's status is one of

- ``executed``: a plan exists (every knot in its morphology set) and the sim climb passed;
- ``planned``: a plan exists; the sim climb was not run (``--no-sim``) or did not pass
  (``sim.passed`` False, with the verdict's reason);
- ``impossible``: no plan can exist, with a reason that does not depend on a local solve
  (``limit``: which bound, and its evidence);
- ``unknown``: the planner found no plan and no bound proves that none exists (the planner's
  failure is kept in ``plan.message``: "the solver did not converge" is not a limit).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

from .errors import CapabilityError

STATUSES = ("executed", "planned", "impossible", "unknown")
#: Heights a cell may name [m]: beyond GEOMETRIC_HEIGHT_LIMIT the reach bound rules them out.
HEIGHT_RANGE = (0.01, 1.0)  # m
FORCE_LIMIT_RANGE = (1.0, 1000.0)  # N, as the plan_step service accepts


@dataclass(frozen=True, order=True)
class Cell:
    """One cell of the map: step height [m] and every member's thrust limit [N]."""

    height: float
    force_limit: float

    def __post_init__(self) -> None:
        lo, hi = HEIGHT_RANGE
        if not (math.isfinite(self.height) and lo <= self.height <= hi):
            raise CapabilityError(f"height must be in [{lo}, {hi}] m, got {self.height!r}")
        flo, fhi = FORCE_LIMIT_RANGE
        if not (math.isfinite(self.force_limit) and flo <= self.force_limit <= fhi):
            raise CapabilityError(
                f"force limit must be in [{flo:g}, {fhi:g}] N, got {self.force_limit!r}"
            )

    @property
    def key(self) -> str:
        """Stable text key of the cell in the result file (mm and N, rounded)."""
        return f"{round(self.height * 1000.0, 3):g}mm_{round(self.force_limit, 3):g}N"


@dataclass(frozen=True)
class PlanOutcome:
    """The plan_step answer for a cell: success, the planner's message, what the request paid
    (objective evaluations, wall time [s]) and the source library's cost solved ahead of time on
    the worker and shared by its cells (reported apart, not in the request's)."""

    success: bool
    message: str
    objective_evaluations: int
    time_s: float
    library_objective_evaluations: int = 0
    library_time_s: float = 0.0
    projected_phases: tuple[str, ...] = ()
    recomputed_phases: tuple[str, ...] = ()


@dataclass(frozen=True)
class SimOutcome:
    """The sim climb of a cell's plan (``geotruss-sim-run``): verdict, reason, result file."""

    passed: bool
    reason: str
    peak_member_force_n: float | None
    real_time_factor: float | None
    result_json: str
    wall_time_s: float


@dataclass(frozen=True)
class LimitEvidence:
    """Why no plan can exist: the bound's name and its numbers (independent of any solve)."""

    bound: str
    detail: str


@dataclass(frozen=True)
class CellResult:
    """What one cell found; ``status`` is derived from the outcomes (see the module docstring)."""

    cell: Cell
    plan: PlanOutcome | None
    sim: SimOutcome | None = None
    limit: LimitEvidence | None = None
    time_s: float = 0.0
    worker: str = ""
    errors: tuple[str, ...] = field(default_factory=tuple)

    @property
    def status(self) -> str:
        if self.limit is not None:
            return "impossible"
        if self.plan is None or not self.plan.success:
            return "unknown"
        if self.sim is not None and self.sim.passed:
            return "executed"
        return "planned"

    def to_json(self) -> dict[str, Any]:
        return {
            "height": self.cell.height,
            "force_limit": self.cell.force_limit,
            "status": self.status,
            "plan": None if self.plan is None else asdict(self.plan),
            "sim": None if self.sim is None else asdict(self.sim),
            "limit": None if self.limit is None else asdict(self.limit),
            "time_s": self.time_s,
            "worker": self.worker,
            "errors": list(self.errors),
        }

    @classmethod
    def from_json(cls, doc: dict[str, Any]) -> CellResult:
        try:
            plan = doc.get("plan")
            sim = doc.get("sim")
            limit = doc.get("limit")
            return cls(
                cell=Cell(float(doc["height"]), float(doc["force_limit"])),
                plan=None
                if plan is None
                else PlanOutcome(
                    **{
                        **plan,
                        "projected_phases": tuple(plan.get("projected_phases", ())),
                        "recomputed_phases": tuple(plan.get("recomputed_phases", ())),
                    }
                ),
                sim=None if sim is None else SimOutcome(**sim),
                limit=None if limit is None else LimitEvidence(**limit),
                time_s=float(doc.get("time_s", 0.0)),
                worker=str(doc.get("worker", "")),
                errors=tuple(doc.get("errors", ())),
            )
        except (KeyError, TypeError, ValueError) as err:
            raise CapabilityError(f"malformed cell record {doc!r}: {err}") from err


def parse_heights(text: str) -> tuple[float, ...]:
    """Heights [m] from ``"0.05:0.46:0.01"`` (start:stop:step, stop included) or ``"0.1,0.2"``."""
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) != 3 or parts[2] <= 0 or parts[1] < parts[0]:
                raise ValueError("need start:stop:step with step > 0 and stop >= start")
            n = int(math.floor((parts[1] - parts[0]) / parts[2] + 1e-9)) + 1
            values = [round(parts[0] + i * parts[2], 6) for i in range(n)]
        else:
            values = [float(p) for p in text.split(",") if p.strip()]
    except ValueError as err:
        raise CapabilityError(
            f"heights {text!r}: {err} (e.g. 0.05:0.46:0.01 or 0.10,0.20)"
        ) from err
    if not values:
        raise CapabilityError(f"heights {text!r}: no height given")
    return tuple(values)


def grid(heights: Iterable[float], force_limits: Sequence[float]) -> tuple[Cell, ...]:
    """Every (height, force limit) cell, validated, sorted by force limit then height."""
    cells = {Cell(float(h), float(f)) for h in heights for f in force_limits}
    return tuple(sorted(cells, key=lambda c: (c.force_limit, c.height)))
