"""Fig. primitives: the truss at the start and at each of the five phase endpoints at one step
height (the highest feasible one found when the wanted plan is infeasible, said in the title),
members coloured by their signed length change from the preceding configuration."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import SymLogNorm
from mpl_toolkits.mplot3d import Axes3D
from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

from geotruss_core.truss.geometry import MEMBERS, WHEEL_NODES, FloatArray

from ..planning.core import SolvedPlan, nominal_lengths_at
from .plan_summary import short_failure
from .progress_log import log
from .source_plans import SourcePlanCache

PHASE_TITLES: tuple[str, ...] = (
    "P1 front-right seating",
    "P2 front-left seating",
    "P3 edge clearance",
    "P4 rear recovery",
    "restoration",
)


def _step_polys(height: float, wall_x: float, x_end: float, y_half: float) -> list[FloatArray]:
    w, h = wall_x, height
    wall = np.array([[w, -y_half, 0], [w, y_half, 0], [w, y_half, h], [w, -y_half, h]])
    top = np.array([[w, -y_half, h], [w, y_half, h], [x_end, y_half, h], [x_end, -y_half, h]])
    side = np.array([[w, -y_half, 0], [x_end, -y_half, 0], [x_end, -y_half, h], [w, -y_half, h]])
    return [wall, top, side]


@dataclass(frozen=True)
class _PanelFrame:
    """What every panel of the figure shares: the step, the wheel radius and the axis limits
    [m], so that the panels compare at one scale."""

    height: float
    wall_x: float
    r: float
    xlo: float
    xhi: float
    yh: float
    zhi: float


def _draw_truss_panel(
    fig: Any,
    rect: tuple[float, float, float, float],
    nodes: FloatArray,
    colours: Sequence[Any],
    f: _PanelFrame,
    label: str,
) -> None:
    """One panel: the step, the truss ``nodes`` (9, 3) with members in ``colours``, the wheels."""
    th = np.linspace(0, 2 * np.pi, 40)
    ax = cast(Axes3D, fig.add_axes(rect, projection="3d"))
    ax.add_collection3d(
        Poly3DCollection(
            _step_polys(f.height, f.wall_x, f.xhi, f.yh),
            facecolor="#c8b48c",
            edgecolor="#6a5a3a",
            alpha=0.45,
            lw=0.8,
        )
    )
    for yy in (-f.yh, f.yh):
        ax.plot([f.xlo, f.wall_x], [yy, yy], [0, 0], color="#6a5a3a", lw=0.8)
    segs = np.array([[nodes[a], nodes[b]] for a, b in MEMBERS])
    ax.add_collection3d(Line3DCollection(segs, colors=colours, linewidths=3.2))
    ax.scatter(nodes[:, 0], nodes[:, 1], nodes[:, 2], c="k", s=9, depthshade=False)
    for n in WHEEL_NODES:
        c = nodes[n]
        ax.plot(
            c[0] + f.r * np.cos(th),
            np.full_like(th, c[1]),
            c[2] + f.r * np.sin(th),
            color="#333333",
            lw=1.0,
        )
    ax.set_xlim(f.xlo, f.xhi)
    ax.set_ylim(-f.yh, f.yh)
    ax.set_zlim(0.0, f.zhi)
    ax.set_box_aspect((f.xhi - f.xlo, 2 * f.yh, f.zhi), zoom=1.08)
    ax.view_init(elev=18, azim=-64)
    ax.set_yticks([-0.3, 0.0, 0.3])
    ax.set_zticks([0.0, 0.2, 0.4, 0.6])
    ax.set_xlabel("x [m]", fontsize=8, labelpad=-3)
    ax.set_ylabel("y [m]", fontsize=8, labelpad=-5)
    ax.set_zlabel("z [m]", fontsize=8, labelpad=-6)
    ax.tick_params(labelsize=6, pad=-1)
    ax.text2D(0.5, 0.93, label, transform=ax.transAxes, ha="center", va="top", fontsize=10)


def _draw_colorbar(fig: Any, norm: SymLogNorm, cmap: Any, dmax: float) -> None:
    """The shared colour bar of the length changes, ticks up to ``dmax`` [mm]."""
    cax = fig.add_axes((0.915, 0.15, 0.013, 0.65))
    sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    cb = fig.colorbar(sm, cax=cax)
    ticks = [t for t in (1, 2, 5, 10, 20, 50, 100) if t <= dmax]
    cb.set_ticks([-t for t in reversed(ticks)] + [0] + ticks)
    cb.set_ticklabels([f"{t:g}" for t in [-t for t in reversed(ticks)] + [0] + ticks])
    cb.set_label(
        "signed length change from the preceding configuration [mm]\n"
        "(blue: contract, red: extend; symmetric log scale)"
    )


def plot_primitives(plan: SolvedPlan, path: Path, title: str) -> dict[str, Any]:
    """Fig. primitives: the truss at the start and the five phase endpoints, members coloured by
    the signed length change from the preceding configuration, the step drawn."""
    confs = [(plan.start, nominal_lengths_at(plan.start))] + [
        (ph.endpoint.solution.nodes, ph.endpoint.solution.lengths) for ph in plan.phases
    ]
    deltas = [np.zeros(len(MEMBERS))] + [
        confs[i][1] - confs[i - 1][1] for i in range(1, len(confs))
    ]
    dmax = 1e3 * max(float(np.max(np.abs(d))) for d in deltas)
    dmax = max(dmax, 1e-3)
    # symmetric log scale: the P1/P2 changes are tens of mm, the later ones a few mm
    norm = SymLogNorm(linthresh=1.0, linscale=0.6, vmin=-dmax, vmax=dmax, base=10)
    cmap = plt.get_cmap("coolwarm")
    r = plan.params.wheel_radius
    wall_x = plan.options.wall_x
    allx = np.concatenate([c[0][:, 0] for c in confs])
    xlo, xhi = float(allx.min()) - r - 0.03, float(allx.max()) + r + 0.03
    zhi = float(max(c[0][:, 2].max() for c in confs)) + 0.04
    yh = 0.42

    fig = plt.figure(figsize=(16, 8.6))
    names = ["start (nominal morphology)"] + [
        f"{t}  (b{k + 1})" if k < 4 else t for k, t in enumerate(PHASE_TITLES)
    ]
    frame = _PanelFrame(plan.height, wall_x, r, xlo, xhi, yh, zhi)
    for i, ((nodes, _lengths), d) in enumerate(zip(confs, deltas, strict=True)):
        row, col = divmod(i, 3)
        rect = (0.005 + 0.295 * col, 0.47 - 0.45 * row, 0.30, 0.43)
        colours = ["#888888"] * len(MEMBERS) if i == 0 else [cmap(norm(1e3 * v)) for v in d]
        sub = "" if i == 0 else f"\nmax |Δl| = {1e3 * float(np.max(np.abs(d))):.1f} mm"
        if i > 0 and not plan.phases[i - 1].feasible:
            sub += "  (phase INFEASIBLE)"
        _draw_truss_panel(fig, rect, nodes, colours, frame, names[i] + sub)
    _draw_colorbar(fig, norm, cmap, dmax)
    fig.suptitle(title, fontsize=13, y=0.995)
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return {
        "height": plan.height,
        "feasible": plan.feasible,
        "title": title,
        "max_abs_delta_mm": {
            n: 1e3 * float(np.max(np.abs(d))) for n, d in zip(names[1:], deltas[1:], strict=True)
        },
    }


def choose_primitives_plan(
    cache: SourcePlanCache, wanted: float, known: Sequence[float], tol: float = 0.005
) -> tuple[SolvedPlan, str]:
    """The source plan at ``wanted`` if feasible; otherwise the highest feasible height found
    (known heights below ``wanted`` searched downwards, then bisection to ``tol``), with a title."""
    plan = cache.source(wanted)
    if plan.feasible:
        return plan, f"Contact-semantic morphology sequence at H = {wanted:.3f} m"
    why = short_failure(plan)
    lo: float | None = None
    hi = wanted
    for h in sorted((h for h in known if h < wanted), reverse=True):
        if cache.source(h).feasible:
            lo = h
            break
        hi = h
    if lo is None:
        return plan, (
            f"Contact-semantic morphology sequence at H = {wanted:.3f} m: INFEASIBLE "
            f"({why}); no feasible height found"
        )
    while hi - lo > tol:
        mid = round(0.5 * (lo + hi), 3)
        if mid <= lo or mid >= hi:
            break
        log(f"primitives: bisecting the feasibility boundary in ({lo:.3f}, {hi:.3f}) m")
        if cache.source(mid).feasible:
            lo = mid
        else:
            hi = mid
    return cache.source(lo), (
        f"Contact-semantic morphology sequence at H = {lo:.3f} m, the highest feasible height found"
        f"\n(H = {wanted:.2f} m is infeasible in our model: {why}; H = {hi:.3f} m also infeasible)"
    )
