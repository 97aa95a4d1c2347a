"""How far a plan's knots and the straight paths between them stay from a singular truss.

Two measures over a sequence of knots (each (9, 3) nodes [m]):
- the side of each cell: every outer node's signed distance from the shared triangle's plane
  (:func:`.constraints.cell_side_distances`; negative: the cell is turned through it);
- the 21st (smallest) singular value of the rigidity matrix (21 x 27, rows the member
  directions) on the straight node path between consecutive knots.  A plan that turns a cell
  passes near 0 on the way; the morphology set's rank test (tolerance 1e-8) does not see it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .constraints import cell_side_distances
from .geometry import N_MEMBERS, FloatArray, TrussModelError
from .kinematics import rigidity_matrix

#: sigma_21 below which a plan is reported as passing near a singular configuration.  The
#: planner's 0.10 m source stays >= 0.248; the plans that turn a cell reach 4e-05-0.0055
#: (docs/RESULTS.md, "0.195 m with the step corner and the cells kept").
SIGMA_WARN = 0.02
PATH_SAMPLES = 11  # points per straight path between two knots, both ends included


@dataclass(frozen=True)
class PlanConditioning:
    """min_cell_side_m [m] and the knot where it is smallest (flattened index); the first knot
    with a turned cell (None: none); min_sigma between knots and the knot ending that path."""

    min_cell_side_m: float
    cell_side_at_knot: int
    first_turned_knot: int | None
    min_sigma_between_knots: float
    at_knot: int

    def warnings(self) -> list[str]:
        """Human-readable findings, empty for a well-conditioned plan."""
        out = []
        if self.first_turned_knot is not None:
            out.append(
                f"a cell is turned through its shared triangle from knot {self.first_turned_knot}"
                f" (outer node {-self.min_cell_side_m:.3f} m on the wrong side at knot"
                f" {self.cell_side_at_knot})"
            )
        if self.min_sigma_between_knots < SIGMA_WARN:
            out.append(
                f"the path to knot {self.at_knot} passes near a singular configuration "
                f"(sigma_21 = {self.min_sigma_between_knots:.2g} < {SIGMA_WARN})"
            )
        return out


def path_sigma_min(knots: Sequence[FloatArray]) -> tuple[float, int]:
    """Smallest sigma_21 on the straight paths between consecutive knots, and the knot ending
    that path (inf, -1 for fewer than two knots)."""
    worst = (float("inf"), -1)
    for k in range(len(knots) - 1):
        q0, q1 = np.asarray(knots[k], float), np.asarray(knots[k + 1], float)
        for t in np.linspace(0.0, 1.0, PATH_SAMPLES):
            sv = np.linalg.svd(rigidity_matrix((1 - t) * q0 + t * q1), compute_uv=False)
            worst = min(worst, (float(sv[N_MEMBERS - 1]), k + 1))
    return worst


def plan_conditioning(knots: Sequence[FloatArray]) -> PlanConditioning:
    """Both measures over ``knots`` (at least one)."""
    if not knots:
        raise TrussModelError("plan_conditioning needs at least one knot, got none")
    sides = [min(float(d) for d in cell_side_distances(np.asarray(q, float))) for q in knots]
    sigma, at = path_sigma_min(knots)
    return PlanConditioning(
        min(sides),
        int(np.argmin(sides)),
        next((k for k, v in enumerate(sides) if v < 0.0), None),
        sigma,
        at,
    )
