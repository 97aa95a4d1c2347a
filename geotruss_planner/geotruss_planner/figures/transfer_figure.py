"""Fig. minimal_main_results a: objective evaluations of Full and Primitive per transfer, both
measured in this run, infeasible outcomes labelled; with paper references (``--paper FILE``),
the paper's counts in each transfer's note."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
from matplotlib.patches import Patch

from ..paper_reference import TransferReference
from .plan_summary import fmt_height, recomputed_phases, short_failure
from .transfers import TransferMeasurement


def _paper_counts(
    m: TransferMeasurement, paper: Sequence[TransferReference]
) -> TransferReference | None:
    """The paper's row for the transfer of ``m`` (heights compared to the millimetre)."""
    key = (round(m.source_height, 3), round(m.target_height, 3))
    return next((p for p in paper if (round(p.source, 3), round(p.target, 3)) == key), None)


def plot_transfer_evaluations(
    transfers: Sequence[TransferMeasurement],
    path: Path,
    paper: Sequence[TransferReference] = (),
) -> None:
    """Fig. minimal_main_results a: objective evaluations, Full vs Primitive, per transfer;
    ``paper``: the paper's counts, noted under the transfers they belong to."""
    fig, ax = plt.subplots(figsize=(8.6, 5.2))
    width = 0.36
    top = max(
        max(m.full.stats.objective_evaluations, m.primitive.stats.objective_evaluations)
        for m in transfers
    )
    for i, m in enumerate(transfers):
        for j, (_name, plan, colour) in enumerate(
            (("Full", m.full, "#7f7f7f"), ("Primitive", m.primitive, "#1f77b4"))
        ):
            v = plan.stats.objective_evaluations
            xpos = i + (j - 0.5) * width
            ax.bar(
                xpos,
                v,
                width * 0.92,
                color=colour if plan.feasible else "white",
                edgecolor=colour,
                hatch="" if plan.feasible else "///",
                lw=1.5,
            )
            txt = f"{v:,}\n{plan.time_s:.2f} s"
            if not plan.feasible:
                txt += "\nINFEASIBLE"
            ax.text(
                xpos,
                v + 0.015 * top,
                txt,
                ha="center",
                va="bottom",
                fontsize=8.5,
                color="crimson" if not plan.feasible else "k",
            )
        rec = [r["phase"].split("_")[0] for r in recomputed_phases(m.primitive)]
        red = 100 * (1 - m.evaluation_ratio)
        note = (
            f"Primitive/Full: evaluations {m.evaluation_ratio:.2f} "
            f"({abs(red):.1f}% {'fewer' if red >= 0 else 'more'})\n"
            f"time {m.time_ratio:.2f}; recomputed: {', '.join(rec) or 'none'}"
        )
        if not m.source.feasible:
            note += (
                f"\nsource plan at {fmt_height(m.source_height)} m is itself infeasible\n"
                f"({short_failure(m.source)})"
            )
        ref = _paper_counts(m, paper)
        if ref is not None:
            note += (
                f"\npaper: Full {ref.full_evaluations:,}, Primitive {ref.primitive_evaluations:,}"
            )
        ax.text(i, -0.2 * top, note, ha="center", va="top", fontsize=7.5)
    ax.set_xticks(range(len(transfers)))
    ax.set_xticklabels(
        [
            f"{fmt_height(m.source_height)} → {fmt_height(m.target_height)} m"
            f"\n(support distance {100 * m.source.options.support_distance:g} cm)"
            for m in transfers
        ]
    )
    ax.set_ylabel("objective evaluations (IPOPT, all phases)")
    ax.set_ylim(0, 1.3 * top)
    ax.legend(
        handles=[
            Patch(color="#7f7f7f", label="Full (recompute every phase)"),
            Patch(color="#1f77b4", label="Primitive (project, recompute failing)"),
            Patch(facecolor="white", edgecolor="k", hatch="///", label="infeasible plan"),
        ],
        loc="upper left",
        fontsize=8,
    )
    ax.set_title(
        "(a) Planning transfer: objective evaluations, Full vs Primitive (same run)", fontsize=11
    )
    fig.subplots_adjust(bottom=0.25, top=0.93, left=0.1, right=0.97)
    fig.savefig(path, dpi=150)
    plt.close(fig)
