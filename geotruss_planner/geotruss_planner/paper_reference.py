"""The paper's numbers, read from a data file for the side-by-side columns (``--paper FILE``).

The product computes and prints our numbers; the paper's are reproduction data and live in a
committed JSON file (``docs/paper/paper_results.json``), each with the table or section it comes
from.  This module only reads that file: it holds no numbers of its own.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .planning.core import PlannerError

#: Input columns of the paper's task-achievement table, in the file's column order.
TASK_MODES: tuple[str, ...] = ("wheel", "shape", "augmented")


class PaperReferenceError(PlannerError):
    """The paper data file is missing, not JSON, or lacks an entry the comparison needs."""


@dataclass(frozen=True)
class FeasibilityReference:
    """The paper's support-phase feasibility numbers.

    task_achievement: phase name (ContactPhase.name) -> {mode: mean alpha*}; min_beta [-];
    stroke_reserve [m] at stroke_reserve_height [m]; max_height [m] (support phases).
    """

    task_achievement: dict[str, dict[str, float]]
    min_beta: float
    stroke_reserve: float
    stroke_reserve_height: float
    max_height: float
    tested_heights: tuple[float, ...]


@dataclass(frozen=True)
class TransferReference:
    """The paper's objective evaluations of one transfer (source -> target [m])."""

    source: float
    target: float
    full_evaluations: int
    primitive_evaluations: int


def _load(path: Path) -> dict[str, Any]:
    try:
        doc = json.loads(Path(path).read_text())
    except OSError as err:
        raise PaperReferenceError(f"cannot read the paper data file {path}: {err}") from err
    except json.JSONDecodeError as err:
        raise PaperReferenceError(f"the paper data file {path} is not JSON: {err}") from err
    if not isinstance(doc, dict):
        raise PaperReferenceError(f"the paper data file {path} must hold a JSON object")
    return doc


def _entry(doc: dict[str, Any], path: Path, *keys: str) -> Any:
    node: Any = doc
    for k in keys:
        if not isinstance(node, dict) or k not in node:
            raise PaperReferenceError(f"the paper data file {path} has no '{'.'.join(keys)}'")
        node = node[k]
    return node


def load_feasibility_reference(path: Path) -> FeasibilityReference:
    """The ``feasibility`` section of the paper data file at ``path``."""
    doc = _load(path)
    table = _entry(doc, path, "feasibility", "task_achievement")
    columns = tuple(_entry(table, path, "columns"))
    if set(columns) != set(TASK_MODES):
        raise PaperReferenceError(
            f"feasibility.task_achievement.columns in {path} must be {list(TASK_MODES)}, "
            f"got {list(columns)}"
        )
    rows = {
        phase: dict(zip(columns, (float(v) for v in values), strict=True))
        for phase, values in _entry(table, path, "rows").items()
    }
    return FeasibilityReference(
        task_achievement=rows,
        min_beta=float(_entry(doc, path, "feasibility", "min_beta", "value")),
        stroke_reserve=float(_entry(doc, path, "feasibility", "stroke_reserve", "value_m")),
        stroke_reserve_height=float(_entry(doc, path, "feasibility", "stroke_reserve", "height_m")),
        max_height=float(_entry(doc, path, "feasibility", "max_height", "value_m")),
        tested_heights=tuple(
            float(h) for h in _entry(doc, path, "feasibility", "tested_heights_m", "value")
        ),
    )


def load_transfer_references(path: Path) -> tuple[TransferReference, ...]:
    """The ``transfers`` rows of the paper data file at ``path``."""
    doc = _load(path)
    return tuple(
        TransferReference(
            source=float(_entry(row, path, "source_m")),
            target=float(_entry(row, path, "target_m")),
            full_evaluations=int(_entry(row, path, "full_evaluations")),
            primitive_evaluations=int(_entry(row, path, "primitive_evaluations")),
        )
        for row in _entry(doc, path, "transfers", "rows")
    )
