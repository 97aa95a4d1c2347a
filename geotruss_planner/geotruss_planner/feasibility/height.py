"""One height of the sweep: the plan check and the five support configurations."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

from geotruss_core.truss.contact import check_height
from geotruss_core.truss.geometry import DEFAULT_PARAMS, TrussParams

from ..planning.core import PlannerOptions
from .configurations import PhaseEvaluation, support_configurations
from .json_values import format_or_na, json_number
from .plan_check import PlanCheck, solve_and_check
from .progress import Progress, quiet


@dataclass(frozen=True)
class HeightResult:
    """Sweep result at one height: the plan check and the five support configurations."""

    height: float
    plan: PlanCheck
    configurations: tuple[PhaseEvaluation, ...]
    time_s: float

    @property
    def support_feasible(self) -> bool:
        """All five support-phase configurations in their morphology sets (paper criterion)."""
        return all(c.in_morphology_set for c in self.configurations)

    @property
    def feasible(self) -> bool:
        """support_feasible and every knot of the plan in its morphology set."""
        return self.plan.feasible and self.support_feasible

    def to_json(self) -> dict[str, Any]:
        valid = [c for c in self.configurations if c.in_morphology_set]
        nan = float("nan")
        return {
            "height": self.height,
            "height_wheel_radii": self.height / DEFAULT_PARAMS.wheel_radius,
            "feasible": self.feasible,
            "support_feasible": self.support_feasible,
            "plan": self.plan.to_json(),
            "configurations_in_morphology_set": len(valid),
            "min_beta": json_number(min((c.beta for c in valid), default=nan)),
            "min_stroke_reserve": json_number(min((c.stroke_reserve for c in valid), default=nan)),
            "time_s": self.time_s,
        }


def _plan_line(h: float, chk: PlanCheck) -> str:
    if chk.feasible:
        state = "all knots in M"
    else:
        state = (
            f"INFEASIBLE at {chk.failing_phase} knot {chk.failing_knot} "
            f"(s={format_or_na(chk.failing_s)}): {chk.reason}"
        )
    return f"[feasibility] H={h:.3f} m: plan {chk.time_s:.1f} s, {chk.n_knots} knots, {state}"


def _configuration_line(c: PhaseEvaluation) -> str:
    a = c.alpha
    stroke = format_or_na(json_number(1e3 * c.stroke_reserve), ".1f")
    return (
        f"[feasibility]   {c.phase.name:10s} alpha w/s/a "
        f"{format_or_na(a['wheel'])}/{format_or_na(a['shape'])}/{format_or_na(a['augmented'])}  "
        f"beta* {format_or_na(json_number(c.beta))}  stroke {stroke} mm  "
        f"{'in M' if c.in_morphology_set else 'NOT in M: ' + c.reason}"
    )


def evaluate_height(
    height: float,
    options: PlannerOptions,
    params: TrussParams = DEFAULT_PARAMS,
    progress: Progress = quiet,
    plans: dict[float, PlanCheck] | None = None,
) -> HeightResult:
    """Solve the semantic sequence at ``height`` and evaluate its five support configurations.

    Infeasible plans and configurations are reported, not raised; only bad input raises
    (TrussModelError naming the valid range).  ``plans`` caches the plan check per height.
    """
    h = check_height(height)
    t0 = time.perf_counter()
    plan, chk = solve_and_check(h, options, params)
    if plans is not None:
        plans[round(h, 9)] = chk
    progress(_plan_line(h, chk))
    confs = support_configurations(plan, options, params, height=h)
    for c in confs:
        progress(_configuration_line(c))
    return HeightResult(h, chk, tuple(confs), time.perf_counter() - t0)
