"""The human-readable report of a feasibility run (stdout of ``geotruss-feasibility``)."""

from __future__ import annotations

from typing import Any

from geotruss_core.truss.geometry import DEFAULT_PARAMS

from .bisection import CRITERIA, Bisection
from .configurations import PHASE_ORDER
from .height import HeightResult
from .json_values import format_or_na
from .report import Report

TABLE_TITLE = (
    "Mean task-achievement ratio alpha* per support phase (ours over configurations in "
    "their morphology set"
)
BISECTION_TITLES = (
    ("bisection", "max feasible height, every support phase in M"),
    ("plan_bisection", "max plannable height, every plan knot in M"),
)


def _table_lines(rep: Report, table: dict[str, Any]) -> list[str]:
    head = f"{'contact phase':24s} {'n':>3s}   {'wheel':>6s} {'shape':>6s} {'augm.':>6s}"
    if rep.paper is None:
        lines = [TABLE_TITLE + ")", head]
    else:
        lines = [
            TABLE_TITLE + " | paper Table theory)",
            head + f"   | {'wheel':>6s} {'shape':>6s} {'augm.':>6s}",
        ]
    for phase in PHASE_ORDER:
        row = table[phase.name]
        o = row["ours"]
        line = (
            f"{row['label']:24s} {row['n']:>3d}   {format_or_na(o['wheel'], '6.3f')} "
            f"{format_or_na(o['shape'], '6.3f')} {format_or_na(o['augmented'], '6.3f')}"
        )
        if "paper" in row:
            p = row["paper"]
            line += f"   | {p['wheel']:6.3g} {p['shape']:6.3g} {p['augmented']:6.3g}"
        lines.append(line)
    return lines


def _min_beta_line(rep: Report, summ: dict[str, Any]) -> str:
    at = summ["min_beta_at"]
    line = f"min beta* over configurations in M: {format_or_na(summ['min_beta'], '.3f')}"
    if at:
        line += f" ({at['phase']} at {at['height']:.3f} m)"
    if rep.paper is not None:
        line += f"   (paper {rep.paper.min_beta})"
    return line


def _height_lines(rep: Report, x: HeightResult, conf_sr: float | None) -> list[str]:
    valid = [c for c in x.configurations if c.in_morphology_set]
    plan_s = "feasible  " if x.plan.feasible else "INFEASIBLE"
    mbc = min((c.beta for c in valid), default=None)
    sr = format_or_na(None if conf_sr is None else 1e3 * conf_sr)
    line = (
        f"  H={x.height:.3f} m ({x.height / DEFAULT_PARAMS.wheel_radius:4.2f} r): {plan_s} "
        f"min beta* {x.plan.min_beta:5.2f}, stroke {1e3 * x.plan.min_stroke_reserve:5.2f} mm"
        f" | {len(valid)}/5 in M, min beta* {format_or_na(mbc)}, stroke {sr} mm"
    )
    paper = rep.paper
    if paper is not None and abs(x.height - paper.stroke_reserve_height) < 1e-9:
        line += f"   (paper {paper.stroke_reserve_height:g} m: {1e3 * paper.stroke_reserve:.2f} mm)"
    lines = [line]
    if not x.plan.feasible:
        lines.append(
            f"      plan fails at {x.plan.failing_phase} knot {x.plan.failing_knot} "
            f"(s={format_or_na(x.plan.failing_s)}): {x.plan.reason}"
        )
    for c in x.configurations:
        if not c.in_morphology_set:
            lines.append(f"      {c.phase.name} not in M: {c.reason}")
    detached = [c.phase.name for c in valid if c.reached_by_feasible_plan is False]
    if detached:
        lines.append(
            "      in M but derived from the plan after its failing knot: "
            f"{', '.join(detached)} (counted in the table)"
        )
    return lines


def _claim_lines(claims: dict[str, Any]) -> list[str]:
    lines = ["", "paper claims on our model:"]
    for k, v in claims.items():
        lines.append(f"  {k:40s} {'n/a (no data)' if v is None else ('yes' if v else 'NO')}")
    return lines


def _bisection_lines(rep: Report, b: Bisection, title: str) -> list[str]:
    r = DEFAULT_PARAMS.wheel_radius
    lo_b, hi_b = b.bracket
    lines = [""]
    if b.max_feasible_height is None:
        lines.append(
            f"{title}: none in [{b.lo:.3f}, {b.hi:.3f}] m ({b.lo:.3f} m already infeasible)"
        )
    else:
        m = b.max_feasible_height
        br = f"[{lo_b:.4f}, {hi_b:.4f}] m" if hi_b is not None else f"[{lo_b:.4f}, -]"
        line = f"{title} (bisection): {m:.4f} m = {m / r:.2f} wheel radii; bracket {br}"
        if rep.paper is not None:
            ph = rep.paper.max_height
            line += f"   (paper: {ph} m = {ph / r:.2f} r, support phases)"
        lines.append(line)
    lines.append(f"  criterion: {CRITERIA[b.criterion]}")
    lines.append(f"  note: {b.note}")

    def meets(x: HeightResult) -> bool:
        return x.support_feasible if b.criterion == "support" else x.plan.feasible

    above = [x.height for x in rep.results if meets(x) and hi_b is not None and x.height > hi_b]
    if above:
        lines.append(
            "  non-monotone: the sweep found feasible heights above the bracket at "
            + ", ".join(f"{h:.3f}" for h in above)
            + " m"
        )
    lines.append(f"  bisection time {b.time_s:.1f} s, {len(b.steps)} heights probed")
    return lines


def _timing_line(rep: Report, doc: dict[str, Any]) -> str:
    t = doc["timing"]
    n = doc["summary"]["n_configurations"]
    return (
        f"timing: sweep {t['sweep_s']:.1f} s for {len(rep.results)} heights, {n} "
        f"configurations ({format_or_na(t['per_configuration_s'])} s per configuration incl. "
        f"its share of the plan); total {t['total_s']:.1f} s"
    )


def format_report(rep: Report) -> str:
    """Human-readable report: the alpha* table (beside the paper's when the report carries it),
    beta*/stroke, the claims, the bisections and timing."""
    doc = rep.to_json()
    summ = doc["summary"]
    lines = _table_lines(rep, doc["table"])
    lines += ["", _min_beta_line(rep, summ)]
    lines.append("per height: plan (all knots)          | five support configurations")
    for x in rep.results:
        lines += _height_lines(rep, x, summ["stroke_reserve_by_height"][f"{x.height:.3f}"])
    lines += _claim_lines(doc["claims"])
    for attr, title in BISECTION_TITLES:
        b: Bisection | None = getattr(rep, attr)
        if b is not None:
            lines += _bisection_lines(rep, b, title)
    lines.append(_timing_line(rep, doc))
    return "\n".join(lines)
