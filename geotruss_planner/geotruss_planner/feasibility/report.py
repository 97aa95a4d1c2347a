"""The document of one feasibility run: the alpha* table, the claims checked on it, beta* and
stroke-reserve summaries, the bisections and timings (:meth:`Report.to_json`).

With a :class:`~geotruss_planner.paper_reference.FeasibilityReference` (``--paper FILE``) the
table rows and the summary carry the paper's numbers beside ours under the key ``paper``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from geotruss_core.truss.contact import GEOMETRIC_HEIGHT_LIMIT, PHASE_NAMES
from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    MEMBER_NAMES,
    MEMBERS,
    NODE_NAMES,
    WHEEL_NAMES,
    WHEEL_NODES,
)

from ..paper_reference import FeasibilityReference
from ..planning.core import PlannerOptions
from .bisection import CRITERIA, Bisection
from .configurations import MODES, PHASE_ORDER, PhaseEvaluation
from .height import HeightResult
from .json_values import json_number


def _mean_alpha(confs: Sequence[PhaseEvaluation]) -> dict[str, float | None]:
    out: dict[str, float | None] = {}
    for mode in MODES:
        vals = [v for c in confs if (v := c.alpha[mode.value]) is not None]
        out[mode.value] = json_number(float(np.mean(vals))) if vals else None
    return out


def build_table(
    results: Sequence[HeightResult], paper: FeasibilityReference | None = None
) -> dict[str, Any]:
    """Mean alpha* per phase and input mode over the configurations in their morphology set
    (and, for reference, over all configurations including those outside M); with ``paper``,
    the paper's table row beside it."""
    table: dict[str, Any] = {}
    for phase in PHASE_ORDER:
        confs = [c for r in results for c in r.configurations if c.phase == phase]
        valid = [c for c in confs if c.in_morphology_set]
        row: dict[str, Any] = {"label": PHASE_NAMES[phase], "ours": _mean_alpha(valid)}
        if paper is not None:
            row["paper"] = dict(paper.task_achievement[phase.name])
        row |= {
            "n": len(valid),
            "n_total": len(confs),
            "heights": [c.height for c in valid],
            "ours_all_configurations": _mean_alpha(confs),
        }
        table[phase.name] = row
    return table


def claims(table: dict[str, Any]) -> dict[str, Any]:
    """The paper's qualitative claims checked on our table (None: no data)."""

    def cmp(phase: str) -> bool | None:
        o = table[phase]["ours"]
        if any(o[m] is None for m in ("wheel", "shape", "augmented")):
            return None
        return bool(o["augmented"] > o["wheel"] + 1e-9 and o["augmented"] > o["shape"] + 1e-9)

    def wheel_does(phase: str) -> bool | None:
        w = table[phase]["ours"]["wheel"]
        return None if w is None else bool(w >= 1.0 - 1e-6)

    return {
        "augmented_beats_each_at_front_wall": cmp("FRONT_WALL"),
        "augmented_beats_each_at_rear_wall": cmp("REAR_WALL"),
        "wheel_alone_does_task_on_ground": wheel_does("GROUND"),
        "wheel_alone_does_task_on_front_top": wheel_does("FRONT_TOP"),
        "wheel_alone_does_task_on_top": wheel_does("TOP"),
    }


def _min_stroke_reserve(confs: Sequence[PhaseEvaluation]) -> float | None:
    vals = (c.stroke_reserve for c in confs if c.in_morphology_set)
    return json_number(min(vals, default=float("nan")))


def summary(
    results: Sequence[HeightResult], paper: FeasibilityReference | None = None
) -> dict[str, Any]:
    """min beta* and stroke reserve over the configurations in M, per height and overall."""
    valid = [c for r in results for c in r.configurations if c.in_morphology_set]
    worst = min(valid, key=lambda c: c.beta, default=None)
    out: dict[str, Any] = {
        "min_beta": json_number(worst.beta) if worst else None,
        "min_beta_at": None
        if worst is None
        else {"height": worst.height, "phase": worst.phase.name},
        "min_stroke_reserve": _min_stroke_reserve(valid),
        "stroke_reserve_by_height": {
            f"{r.height:.3f}": _min_stroke_reserve(r.configurations) for r in results
        },
        "plan_min_beta_by_height": {
            f"{r.height:.3f}": json_number(r.plan.min_beta) for r in results
        },
        "plan_min_stroke_reserve_by_height": {
            f"{r.height:.3f}": json_number(r.plan.min_stroke_reserve) for r in results
        },
    }
    if paper is not None:
        out["paper"] = {
            "min_beta": paper.min_beta,
            f"stroke_reserve_{paper.stroke_reserve_height:g}": paper.stroke_reserve,
        }
    out["n_configurations"] = sum(len(r.configurations) for r in results)
    out["n_in_morphology_set"] = len(valid)
    return out


def _bisection_heights(b: Bisection | None, key: str) -> dict[str, Any]:
    m = b.max_feasible_height if b else None
    r = DEFAULT_PARAMS.wheel_radius
    return {key: m, f"{key}_wheel_radii": None if m is None else m / r}


@dataclass
class Report:
    """Everything one run produced (the JSON document is :meth:`to_json`)."""

    options: PlannerOptions
    heights: tuple[float, ...]
    results: list[HeightResult] = field(default_factory=list)
    #: highest step with all five support configurations in M (the paper's criterion)
    bisection: Bisection | None = None
    #: highest step with every knot of the plan in M (a connected traversal)
    plan_bisection: Bisection | None = None
    sweep_time_s: float = 0.0
    total_time_s: float = 0.0
    #: the paper's numbers to show beside ours (None: ours only)
    paper: FeasibilityReference | None = None

    def _settings(self) -> dict[str, Any]:
        return {
            "heights": list(self.heights),
            "force_limit": self.options.force_limit,
            "friction": self.options.friction,
            "eps_y": self.options.eps_y,
            "wall_x": self.options.wall_x,
            "geometric_height_limit": GEOMETRIC_HEIGHT_LIMIT,
        }

    def _timing(self) -> dict[str, Any]:
        n_conf = sum(len(x.configurations) for x in self.results)
        return {
            "sweep_s": self.sweep_time_s,
            "total_s": self.total_time_s,
            "per_height_s": {f"{x.height:.3f}": x.time_s for x in self.results},
            "per_configuration_s": self.sweep_time_s / n_conf if n_conf else None,
        }

    def to_json(self) -> dict[str, Any]:
        table = build_table(self.results, self.paper)
        return {
            "members": MEMBERS.tolist(),
            "member_names": list(MEMBER_NAMES),
            "node_names": list(NODE_NAMES),
            "wheel_names": list(WHEEL_NAMES),
            "wheel_nodes": list(WHEEL_NODES),
            "wheel_radius": DEFAULT_PARAMS.wheel_radius,
            "settings": self._settings(),
            **_bisection_heights(self.bisection, "max_feasible_height"),
            "max_feasible_height_criterion": CRITERIA["support"],
            **_bisection_heights(self.plan_bisection, "max_plannable_height"),
            "max_plannable_height_criterion": CRITERIA["plan"],
            "bisection": None if self.bisection is None else self.bisection.to_json(),
            "plan_bisection": None
            if self.plan_bisection is None
            else self.plan_bisection.to_json(),
            "table": table,
            "claims": claims(table),
            "summary": summary(self.results, self.paper),
            "heights": [x.to_json() for x in self.results],
            "configurations": [c.to_json() for x in self.results for c in x.configurations],
            "timing": self._timing(),
        }
