"""Short texts about a plan for figure labels, logs and figures_data.json: where it fails,
which phases it recomputed, a height label."""

from __future__ import annotations

from ..planning.core import SolvedPlan

PHASE_LABELS: tuple[str, ...] = ("P1", "P2", "P3", "P4", "restoration")


def plan_failure(plan: SolvedPlan) -> str:
    """'' for a feasible plan, else the first failing phase and knot ('P4: knot s=0.58: ...')."""
    for label, ph in zip(PHASE_LABELS, plan.phases, strict=True):
        why = ph.failure()
        if why:
            return f"{label}: {why}"
    return ""


def short_failure(plan: SolvedPlan) -> str:
    """Compact failure note, e.g. 'P4 knot s=0.42: IPOPT Infeasible_Problem_Detected'."""
    for label, ph in zip(PHASE_LABELS, plan.phases, strict=True):
        for k in ph.knots:
            if not k.solution.success:
                msg = k.solution.message.replace("Infeasible_Problem_Detected", "infeasible")
                return f"{label} knot s={k.spec.s:.2f}: IPOPT {msg}"
            if not k.membership.ok:
                v = k.membership.violations[0]
                return f"{label} knot s={k.spec.s:.2f}: {v.condition} ({v.detail})"
    return ""


def fmt_height(h: float) -> str:
    """Height in m with at least two decimals: 0.10, 0.075, 0.30."""
    txt = f"{h:.4f}".rstrip("0")
    return txt if len(txt.split(".")[1]) >= 2 else f"{h:.2f}"


def recomputed_phases(plan: SolvedPlan) -> list[dict[str, str]]:
    """The phases a plan recomputed, with the reason the planner gave."""
    return [
        {"phase": ph.name, "reason": ph.reason} for ph in plan.phases if ph.method == "recomputed"
    ]
