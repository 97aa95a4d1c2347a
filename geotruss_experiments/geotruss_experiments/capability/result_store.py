"""The capability map's result file: written after every cell, read back to resume.

One JSON document ``{"format": ..., "settings": {...}, "cells": {key: record}}``.  Each write
goes to a temporary file that then replaces the result file, so a run killed at any moment
leaves the last complete document.  A resumed run skips every cell already in the file with the
same settings; a file written with other settings is refused rather than mixed.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from .cells import Cell, CellResult
from .errors import CapabilityError

FORMAT = "geotruss-capability/1"


class ResultStore:
    """The cells found so far, backed by ``path``; ``settings`` must match a resumed file's."""

    def __init__(self, path: Path, settings: dict[str, Any]) -> None:
        self.path = path
        self.settings = settings
        self.results: dict[str, CellResult] = {}
        if path.exists():
            self._load()

    def _load(self) -> None:
        try:
            doc = json.loads(self.path.read_text())
        except (OSError, ValueError) as err:
            raise CapabilityError(
                f"{self.path}: not a readable capability file ({err}); move it away or choose "
                "another --json"
            ) from err
        if doc.get("format") != FORMAT:
            raise CapabilityError(f"{self.path}: format {doc.get('format')!r}, expected {FORMAT}")
        if doc.get("settings") != self.settings:
            raise CapabilityError(
                f"{self.path} was written with other settings ({doc.get('settings')}); this run "
                f"has {self.settings}: choose another --json to keep both"
            )
        for key, rec in doc.get("cells", {}).items():
            self.results[key] = CellResult.from_json(rec)

    def pending(self, cells: Iterable[Cell]) -> list[Cell]:
        """The cells not found yet, in the given order."""
        return [c for c in cells if c.key not in self.results]

    def add(self, result: CellResult) -> None:
        """Keep ``result`` and rewrite the file."""
        self.results[result.cell.key] = result
        self.write()

    def write(self) -> None:
        ordered = sorted(self.results.values(), key=lambda r: (r.cell.force_limit, r.cell.height))
        doc = {
            "format": FORMAT,
            "settings": self.settings,
            "summary": summary(ordered),
            "cells": {r.cell.key: r.to_json() for r in ordered},
        }
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_name(self.path.name + ".tmp")
        tmp.write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n")
        os.replace(tmp, self.path)


def summary(results: Iterable[CellResult]) -> dict[str, Any]:
    """Per force limit: how many cells have each status, and the highest planned and executed
    heights."""
    out: dict[str, Any] = {}
    for r in results:
        s = out.setdefault(
            f"{r.cell.force_limit:g}",
            {"cells": 0, "executed": 0, "planned": 0, "impossible": 0, "unknown": 0},
        )
        s["cells"] += 1
        s[r.status] += 1
        if r.status in ("executed", "planned"):
            s["highest_planned_m"] = max(s.get("highest_planned_m", 0.0), r.cell.height)
        if r.status == "executed":
            s["highest_executed_m"] = max(s.get("highest_executed_m", 0.0), r.cell.height)
    return out
