"""Primitive (projection + recompute of failing phases) against Full at one transfer, both
measured in the same run from the same options."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..planning.core import PlannerOptions, SolvedPlan, plan_full, project_plan
from .plan_summary import plan_failure, recomputed_phases

#: (source, target, support distance [m] or None for the planner's): the paper's two transfers;
#: 0.30 m planned only with the centre of mass 1.5 cm inside the three-wheel supports
#: (geotruss_core.truss.outcomes, HIGH_STEP_HEIGHT) and 7 clearance rows per member
DEFAULT_TRANSFERS: tuple[tuple[float, float, float | None], ...] = (
    (0.10, 0.075, None),
    (0.20, 0.30, 0.015),
)


@dataclass(frozen=True)
class TransferMeasurement:
    """Primitive (projection + recompute of failing phases) against Full at one target height,
    both measured in the same run from the same options."""

    source: SolvedPlan
    primitive: SolvedPlan
    full: SolvedPlan

    @property
    def source_height(self) -> float:
        return self.source.height

    @property
    def target_height(self) -> float:
        return self.primitive.height

    @property
    def evaluation_ratio(self) -> float:
        """Primitive / Full objective evaluations."""
        return self.primitive.stats.objective_evaluations / max(
            self.full.stats.objective_evaluations, 1
        )

    @property
    def time_ratio(self) -> float:
        """Primitive / Full synthesis wall time."""
        return self.primitive.time_s / max(self.full.time_s, 1e-12)

    def to_json(self) -> dict[str, Any]:
        def method(plan: SolvedPlan) -> dict[str, Any]:
            s = plan.stats
            return {
                "feasible": plan.feasible,
                "failure": plan_failure(plan),
                "objective_evaluations": s.objective_evaluations,
                "constraint_evaluations": s.constraint_evaluations,
                "jacobian_evaluations": s.jacobian_evaluations,
                "iterations": s.iterations,
                "solves": s.solves,
                "time_s": plan.time_s,
                "phase_methods": {ph.name: ph.method for ph in plan.phases},
                "phase_objective_evaluations": {
                    ph.name: ph.stats.objective_evaluations for ph in plan.phases
                },
                "phase_feasible": {ph.name: ph.feasible for ph in plan.phases},
            }

        return {
            "source_height": self.source_height,
            "target_height": self.target_height,
            "height_gap": self.target_height - self.source_height,
            "source_feasible": self.source.feasible,
            "source_failure": plan_failure(self.source),
            "primitive": method(self.primitive),
            "full": method(self.full),
            "recomputed": recomputed_phases(self.primitive),
            "evaluation_ratio": self.evaluation_ratio,
            "evaluation_reduction": 1.0 - self.evaluation_ratio,
            "time_ratio": self.time_ratio,
            "time_reduction": 1.0 - self.time_ratio,
        }


def measure_transfer(
    source: SolvedPlan,
    target: float,
    options: PlannerOptions | None = None,
    full_options: PlannerOptions | None = None,
) -> TransferMeasurement:
    """Project ``source`` to ``target`` (ours), then run Full at ``target``, one after the other
    in this process with the same options (``full_options`` for Full when given; the compiled
    solvers are shared by both)."""
    opt = options or source.options
    prim = project_plan(source, target, opt)
    full = plan_full(target, full_options or opt, source.params)
    return TransferMeasurement(source, prim, full)


def describe_transfer(m: TransferMeasurement) -> str:
    """One line per transfer for the log."""
    rec = ", ".join(r["phase"] for r in recomputed_phases(m.primitive)) or "none"
    return (
        f"{m.source_height:.3f} -> {m.target_height:.3f} m: evaluations Primitive "
        f"{m.primitive.stats.objective_evaluations} / Full {m.full.stats.objective_evaluations} "
        f"= {m.evaluation_ratio:.3f}; time {m.primitive.time_s:.2f} / {m.full.time_s:.2f} s = "
        f"{m.time_ratio:.3f}; feasible Primitive {m.primitive.feasible}, Full {m.full.feasible}; "
        f"recomputed: {rec}"
    )
