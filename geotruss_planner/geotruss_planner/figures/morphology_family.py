"""Fig. morphology_family: (a) every phase endpoint and continuation knot of the plan at each
step height, embedded in the first three principal coordinates of the 21-member length vectors,
markers coloured by phase, one polyline per height; (b) the minimum stroke reserve over all
members against height and semantic progress.  Heights whose plan is infeasible are drawn
dashed and labelled, their failing knots crossed out."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import Normalize
from matplotlib.lines import Line2D
from mpl_toolkits.mplot3d import Axes3D

from geotruss_core.truss.geometry import FloatArray

from ..planning.core import SolvedPlan, nominal_lengths_at
from .plan_summary import PHASE_LABELS, plan_failure

#: Marker colour of the start (nominal) configuration and of each phase's knots.
START_COLOR = "#222222"
PHASE_COLORS: tuple[str, ...] = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd")
#: Family heights [m]: 7 in [0.05, 0.20].
DEFAULT_HEIGHTS: tuple[float, ...] = tuple(
    float(h) for h in np.round(np.linspace(0.05, 0.20, 7), 4)
)


@dataclass(frozen=True)
class ConfigPoint:
    """One configuration of a plan: the start (phase -1) or a continuation knot.

    progress: semantic progress u = phase index + s (0 for the start); ok: solver success and
    membership in M_{sigma,H}; stroke_reserve [m].
    """

    phase: int
    s: float
    progress: float
    lengths: FloatArray
    ok: bool
    stroke_reserve: float


def configurations(plan: SolvedPlan) -> list[ConfigPoint]:
    """Start configuration and every knot (endpoints included) of a plan, in sequence order."""
    l0 = nominal_lengths_at(plan.start)
    p = plan.params
    sr0 = float(np.min(np.minimum(l0 - p.length_min, p.length_max - l0)))
    out = [ConfigPoint(-1, 0.0, 0.0, l0, True, sr0)]
    for k, ph in enumerate(plan.phases):
        for kn in ph.knots:
            ok = bool(kn.solution.success and kn.membership.ok)
            out.append(
                ConfigPoint(
                    k,
                    kn.spec.s,
                    k + kn.spec.s,
                    kn.solution.lengths.copy(),
                    ok,
                    kn.membership.stroke_reserve,
                )
            )
    return out


def _pca3(x: FloatArray, fit: np.ndarray) -> tuple[FloatArray, FloatArray]:
    """Scores of ``x`` on the first three principal axes of the rows ``fit`` selects, and the
    explained variance ratio of those axes."""
    ref = x[fit] if np.count_nonzero(fit) >= 4 else x
    mean = ref.mean(axis=0)
    _, sv, vt = np.linalg.svd(ref - mean, full_matrices=False)
    var = sv**2
    ratio = var / max(float(var.sum()), 1e-300)
    ncomp = min(3, vt.shape[0])
    scores = np.zeros((x.shape[0], 3))
    scores[:, :ncomp] = (x - mean) @ vt[:ncomp].T
    out_ratio = np.zeros(3)
    out_ratio[:ncomp] = ratio[:ncomp]
    return scores, out_ratio


def _draw_family_pca(
    fig: Any,
    plans: Sequence[SolvedPlan],
    series: Sequence[Sequence[ConfigPoint]],
    scores: FloatArray,
    ratio: FloatArray,
) -> list[Line2D]:
    """Panel (a): one polyline per height through its configurations' principal coordinates;
    the legend handles of the heights."""
    hnorm = Normalize(min(p.height for p in plans), max(p.height for p in plans))
    hcmap = plt.get_cmap("viridis")
    ax = cast(Axes3D, fig.add_axes((0.13, 0.04, 0.40, 0.84), projection="3d"))
    i0 = 0
    height_handles: list[Line2D] = []
    for plan, ser in zip(plans, series, strict=True):
        sc = scores[i0 : i0 + len(ser)]
        i0 += len(ser)
        colour = hcmap(hnorm(plan.height))
        style = "-" if plan.feasible else "--"
        ax.plot(sc[:, 0], sc[:, 1], sc[:, 2], style, color=colour, lw=1.4, alpha=0.9)
        cols = [START_COLOR if c.phase < 0 else PHASE_COLORS[c.phase] for c in ser]
        good = np.array([c.ok and c.phase >= 0 for c in ser])
        rest = np.array([c.phase == len(PHASE_LABELS) - 1 for c in ser]) & good
        ax.scatter(
            sc[good, 0],
            sc[good, 1],
            sc[good, 2],
            c=[cols[i] for i in np.flatnonzero(good)],
            s=18,
            depthshade=False,
            edgecolors="none",
        )
        ax.scatter(
            sc[rest, 0],
            sc[rest, 1],
            sc[rest, 2],
            c=PHASE_COLORS[-1],
            s=34,
            edgecolors="k",
            linewidths=0.5,
            depthshade=False,
        )
        good |= np.array([c.phase < 0 for c in ser])
        if np.any(~good):
            ax.scatter(
                sc[~good, 0],
                sc[~good, 1],
                sc[~good, 2],
                marker="x",
                c="k",
                s=40,
                linewidths=1.6,
                depthshade=False,
            )
        label = f"H = {plan.height:.3f} m" + ("" if plan.feasible else "  INFEASIBLE")
        height_handles.append(Line2D([], [], color=colour, ls=style, lw=1.8, label=label))
    s0 = scores[0]  # the start (nominal morphology) is the same at every height
    ax.scatter(
        [s0[0]],
        [s0[1]],
        [s0[2]],
        marker="*",
        c=START_COLOR,
        s=160,
        depthshade=False,
        edgecolors="white",
        linewidths=0.6,
    )
    ax.set_xlabel(f"PC1 ({100 * ratio[0]:.0f}%) [m]")
    ax.set_ylabel(f"PC2 ({100 * ratio[1]:.0f}%) [m]")
    ax.set_zlabel(f"PC3 ({100 * ratio[2]:.0f}%) [m]")
    ax.view_init(elev=24, azim=-58)
    ax.set_title(
        "(a) morphology family, first three principal coordinates\n"
        "(PCA fitted on the feasible configurations)",
        fontsize=10,
    )
    return height_handles


def _draw_family_legends(fig: Any, height_handles: list[Line2D]) -> None:
    """The phase-marker legend and the step-height legend of panel (a)."""
    phase_handles: list[Any] = (
        [
            Line2D(
                [],
                [],
                marker="*",
                ms=10,
                ls="",
                color=START_COLOR,
                label="start = nominal (restoration returns here)",
            )
        ]
        + [
            Line2D([], [], marker="o", ls="", color=c, label=lab)
            for c, lab in zip(PHASE_COLORS, PHASE_LABELS, strict=True)
        ]
        + [Line2D([], [], marker="x", ls="", color="k", label="knot not in M (solver/membership)")]
    )
    fig.legend(
        handles=phase_handles,
        loc="upper left",
        fontsize=8,
        title="marker: phase",
        title_fontsize=8,
        bbox_to_anchor=(0.005, 0.86),
    )
    fig.legend(
        handles=height_handles,
        loc="lower left",
        fontsize=8,
        title="polyline: step height",
        title_fontsize=8,
        bbox_to_anchor=(0.005, 0.08),
    )


def _draw_stroke_heatmap(
    fig: Any, plans: Sequence[SolvedPlan], series: Sequence[Sequence[ConfigPoint]]
) -> FloatArray:
    """Panel (b): minimum stroke reserve [mm] per height (row) and knot (column); the grid."""
    axb = fig.add_axes((0.60, 0.1, 0.33, 0.76))
    ncol = max(len(s) for s in series)
    grid = np.full((len(plans), ncol), np.nan)
    bad = np.zeros_like(grid, dtype=bool)
    ref_ser = max(series, key=len)
    u = np.array([c.progress for c in ref_ser])
    for r, ser in enumerate(series):
        for cidx, c in enumerate(ser):
            grid[r, cidx] = 1e3 * c.stroke_reserve
            bad[r, cidx] = not c.ok
    # cell edges halfway between consecutive progress values
    mid = 0.5 * (u[1:] + u[:-1])
    xe = np.concatenate([[u[0] - 0.5 * (u[1] - u[0])], mid, [u[-1] + 0.5 * (u[-1] - u[-2])]])
    hs = np.array([p.height for p in plans])
    if len(hs) > 1:
        hmid = 0.5 * (hs[1:] + hs[:-1])
        ye = np.concatenate(
            [[hs[0] - 0.5 * (hs[1] - hs[0])], hmid, [hs[-1] + 0.5 * (hs[-1] - hs[-2])]]
        )
    else:
        ye = np.array([hs[0] - 0.01, hs[0] + 0.01])
    vmax = float(np.nanmax(grid)) if np.any(np.isfinite(grid)) else 1.0
    mesh = axb.pcolormesh(
        xe, ye, np.clip(grid, 0.0, None), cmap="magma", vmin=0.0, vmax=vmax, shading="flat"
    )
    cb = fig.colorbar(mesh, ax=axb, pad=0.02)
    cb.set_label("minimum stroke reserve over the 21 members [mm]")
    rr, cc = np.nonzero(bad)
    if rr.size:
        axb.scatter(
            u[cc], hs[rr], marker="x", c="cyan", s=36, linewidths=1.6, label="knot not in M"
        )
        axb.legend(loc="upper left", fontsize=8, framealpha=0.85)
    for cidx in range(1, len(ref_ser)):  # phase boundaries: between a phase's last knot and
        if ref_ser[cidx].phase != ref_ser[cidx - 1].phase:  # the next phase's first one
            axb.axvline(xe[cidx], color="white", lw=1.0, alpha=0.9)
    centres: list[float] = []
    for ph in range(-1, len(PHASE_LABELS)):
        idx = [i for i, c in enumerate(ref_ser) if c.phase == ph]
        centres.append(float(0.5 * (xe[idx[0]] + xe[idx[-1] + 1])) if idx else ph + 0.5)
    axb.set_xticks(centres)
    axb.set_xticklabels(["start", *PHASE_LABELS])
    axb.set_xlabel("semantic progress (phase + s)")
    axb.set_yticks(hs)
    axb.set_yticklabels(
        [f"{p.height:.3f}" + ("" if p.feasible else "\ninfeasible") for p in plans], fontsize=8
    )
    for lab, p in zip(axb.get_yticklabels(), plans, strict=True):
        if not p.feasible:
            lab.set_color("crimson")
    axb.set_ylabel("step height H [m]")
    axb.set_title("(b) minimum stroke reserve vs height and semantic progress", fontsize=10)
    return grid


def plot_morphology_family(
    plans: Sequence[SolvedPlan], path: Path, method_note: str
) -> dict[str, Any]:
    """Fig. morphology_family: (a) PCA of all configurations, (b) min stroke reserve heatmap."""
    plans = sorted(plans, key=lambda p: p.height)
    series = [configurations(p) for p in plans]
    x = np.array([c.lengths for ser in series for c in ser])
    ok = np.array([c.ok for ser in series for c in ser])
    feas_rows = np.concatenate(
        [[p.feasible] * len(ser) for p, ser in zip(plans, series, strict=True)]
    )
    scores, ratio = _pca3(x, ok & feas_rows)

    fig = plt.figure(figsize=(17.0, 7.0))
    height_handles = _draw_family_pca(fig, plans, series, scores, ratio)
    _draw_family_legends(fig, height_handles)
    grid = _draw_stroke_heatmap(fig, plans, series)
    fig.suptitle(
        f"Height-conditioned morphology family and stroke reserve ({method_note})", fontsize=12
    )
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return {
        "method": method_note,
        "explained_variance_ratio": ratio.tolist(),
        "heights": [
            {
                "height": p.height,
                "feasible": p.feasible,
                "failure": plan_failure(p),
                "min_stroke_reserve_mm": float(np.nanmin(grid[r])),
                "phase_min_stroke_reserve_mm": {
                    lab: float(min(k.membership.stroke_reserve for k in ph.knots) * 1e3)
                    for lab, ph in zip(PHASE_LABELS, p.phases, strict=True)
                },
                "objective_evaluations": p.stats.objective_evaluations,
            }
            for r, p in enumerate(plans)
        ],
    }
