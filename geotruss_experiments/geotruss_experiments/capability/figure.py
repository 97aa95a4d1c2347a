"""The capability map's figure: step height on x, member force limit on y, one square per cell
coloured by its status (executed / planned / impossible / unknown)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from .cells import CellResult

COLOURS = {
    "executed": "#1a9850",
    "planned": "#91cf60",
    "impossible": "#d73027",
    "unknown": "#bdbdbd",
}


def plot_map(results: Sequence[CellResult], path: Path, title: str = "") -> None:
    """Write the map of ``results`` to ``path`` (PNG, SVG or PDF by its suffix)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    limits = sorted({r.cell.force_limit for r in results})
    heights = sorted({r.cell.height for r in results})
    step = min((b - a for a, b in zip(heights, heights[1:], strict=False)), default=0.01)
    fig, ax = plt.subplots(figsize=(max(6.0, 0.16 * len(heights) + 2.0), 1.0 + 0.8 * len(limits)))
    for r in results:
        row = limits.index(r.cell.force_limit)
        ax.add_patch(
            plt.Rectangle(
                (r.cell.height - 0.45 * step, row - 0.4),
                0.9 * step,
                0.8,
                color=COLOURS[r.status],
            )
        )
    ax.set_xlim(heights[0] - step, heights[-1] + step)
    ax.set_ylim(-0.6, len(limits) - 0.4)
    ax.set_yticks(range(len(limits)), [f"{f:g} N" for f in limits])
    ax.set_xlabel("step height H [m]")
    ax.set_ylabel("member force limit")
    counts = {s: sum(r.status == s for r in results) for s in COLOURS}
    ax.legend(
        handles=[Patch(color=c, label=f"{s} ({counts[s]})") for s, c in COLOURS.items()],
        loc="upper center",
        bbox_to_anchor=(0.5, -0.35 if len(limits) < 3 else -0.2),
        ncol=4,
        frameon=False,
    )
    ax.set_title(title or "capability map")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
