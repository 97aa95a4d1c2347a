"""Membership test of the contact-conditioned morphology set M_{sigma,H} (eq. morphology_set).

(q, l) is in M_{sigma,H} when g(q, l) = 0, c_{sigma,H}(q) = 0, d_{sigma,H}(q) >= 0,
l- <= l <= l+, rank R(q) = 21 and beta*(q) >= 1.  The test reports every condition that fails
and by how much, so a planner can say why it recomputes a phase.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .constraints import (
    clearance_inequalities,
    contact_equalities,
    shape_inequalities,
    support_inequalities,
)
from .contact import Step, Surface
from .geometry import DEFAULT_PARAMS, N_MEMBERS, FloatArray, TrussModelError, TrussParams
from .kinematics import as_nodes, closure_residual, rigidity_rank
from .statics import load_multiplier

CLOSURE_TOL = 1e-6  # m, |g_e| / l_e
CONTACT_TOL = 1e-5  # m
CLEARANCE_TOL = 1e-6  # m


@dataclass(frozen=True)
class Violation:
    """One failed condition: ``margin`` < 0 is by how much (units in ``unit``)."""

    condition: str
    margin: float
    unit: str
    detail: str


@dataclass(frozen=True)
class MembershipResult:
    """Outcome of the membership test, with every measured quantity.

    closure_residual [m]; contact_error [m] (max |c|); min_clearance [m] (min d);
    stroke_reserve [m] (min distance to an end stop, < 0 outside); rank; beta [-].
    """

    ok: bool
    violations: tuple[Violation, ...]
    closure_residual: float
    contact_error: float
    min_clearance: float
    stroke_reserve: float
    rank: int
    beta: float

    def summary(self) -> str:
        """One line: 'in M' or the failed conditions with their margins."""
        if self.ok:
            return "in M"
        return "; ".join(
            f"{v.condition} short by {-v.margin:.3g} {v.unit} ({v.detail})" for v in self.violations
        )


def stroke_reserve(lengths: FloatArray, params: TrussParams = DEFAULT_PARAMS) -> float:
    """Minimum over members of the distance to either stroke limit [m] (< 0: out of stroke)."""
    ell = np.asarray(lengths, dtype=float)
    return float(np.min(np.minimum(ell - params.length_min, params.length_max - ell)))


def check_membership(
    nodes: FloatArray,
    lengths: FloatArray,
    surfaces: tuple[Surface, ...],
    step: Step,
    params: TrussParams = DEFAULT_PARAMS,
    *,
    force_limit: float | None = None,
    friction: float | None = None,
    beta_min: float = 1.0,
) -> MembershipResult:
    """Test (q, l) against M_{sigma,H}; ``surfaces`` is the support (NONE = lifted wheel)."""
    p = as_nodes(nodes)
    ell = np.asarray(lengths, dtype=float)
    r = params.wheel_radius
    viol: list[Violation] = []
    if ell.shape != (N_MEMBERS,) or not np.all(np.isfinite(ell)):
        raise TrussModelError(f"lengths must be 21 finite values, shape (21,), got {ell.shape}")
    clo = float(np.max(np.abs(closure_residual(p, ell)) / ell))
    if clo > CLOSURE_TOL:
        viol.append(Violation("closure", CLOSURE_TOL - clo, "m", f"residual {clo:.2e} m"))
    ceq = contact_equalities(p, surfaces, step.height, step.wall_x, r)
    cerr = max((abs(float(v)) for _, v in ceq), default=0.0)
    for label, v in ceq:
        if abs(float(v)) > CONTACT_TOL:
            viol.append(Violation("contact", CONTACT_TOL - abs(float(v)), "m", label))
    ineq = support_inequalities(p, surfaces, step.height, step.wall_x, r) + shape_inequalities(p, r)
    ineq += clearance_inequalities(p, surfaces, step.height, step.wall_x, r, np.maximum)
    dmin = min(float(v) for _, v in ineq)
    worst = min(ineq, key=lambda lv: float(lv[1]))
    if dmin < -CLEARANCE_TOL:
        viol.append(Violation("clearance/support", dmin, "m", worst[0]))
    sr = stroke_reserve(ell, params)
    if sr < -1e-9:
        worst_member = int(np.argmin(np.minimum(ell - params.length_min, params.length_max - ell)))
        viol.append(Violation("stroke", sr, "m", f"member {worst_member}"))
    rank = rigidity_rank(p)
    if rank < N_MEMBERS:
        viol.append(Violation("rank", float(rank - N_MEMBERS), "", f"rank R = {rank}"))
    lr = load_multiplier(p, surfaces, params, force_limit=force_limit, mu=friction)
    if lr.beta < beta_min:
        viol.append(Violation("load", lr.beta - beta_min, "", f"beta* = {lr.beta:.3f}"))
    return MembershipResult(not viol, tuple(viol), clo, cerr, dmin, sr, rank, lr.beta)
