"""The Foxglove layout of a run, live or recorded (``docs/foxglove/geotruss_run.json``).

    python -m geotruss_recording.live_layout [OUT.json]    # default: print it

Panels: a 3D view (the live view's ``/truss_scene`` and a recording's ``/truss_markers``), the
contact phase over time, and plots of the 21 member forces, the 4 wheel normal forces and the 2
axle loads.  The plotted paths are TrussState field names on ``/truss_state``: the live view's
JSON channel carries them under the same names (:func:`.live_scene.state_record`), so one
layout serves both.  The file is generated with ``foxglove.layouts`` (foxglove-sdk); a test
checks that the committed file is this module's output.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import foxglove.layouts as fl

from geotruss_core.truss.geometry import N_MEMBERS, N_WHEELS

from .live_foxglove import SCENE_TOPIC, STATE_TOPIC, STATUS_TOPIC

MARKER_TOPIC = "/truss_markers"
WHEEL_LABELS = ("FL", "FR", "RL", "RR")
AXLE_LABELS = ("front", "rear")


def plotted_paths() -> dict[str, list[str]]:
    """Panel title -> the message paths it plots."""
    return {
        "member forces [N]": [f"{STATE_TOPIC}.forces[{j}]" for j in range(N_MEMBERS)],
        "wheel normal forces [N]": [
            f"{STATE_TOPIC}.wheel_normal_forces[{w}]" for w in range(N_WHEELS)
        ],
        "axle loads [N]": [f"{STATE_TOPIC}.axle_loads[{a}]" for a in range(len(AXLE_LABELS))],
    }


def _plot(title: str, paths: list[str], labels: list[str]) -> fl.PlotPanel:
    return fl.PlotPanel(
        title=title,
        config=fl.PlotConfig(
            paths=[
                fl.PlotSeries(value=p, label=lab, enabled=True, timestamp_method="headerStamp")
                for p, lab in zip(paths, labels, strict=True)
            ],
            show_legend=True,
            x_axis_val="timestamp",
        ),
    )


def build_layout() -> fl.Layout:
    paths = plotted_paths()
    three_d = fl.ThreeDeePanel(
        title="truss",
        config=fl.ThreeDeeConfig(
            follow_tf="world",
            topics={
                SCENE_TOPIC: fl.BaseRendererSceneUpdateTopicSettings(visible=True),
                MARKER_TOPIC: fl.BaseRendererRosMarkerTopicSettings(visible=True),
            },
        ),
    )
    phase = fl.StateTransitionsPanel(
        title="phase",
        config=fl.StateTransitionsConfig(
            paths=[
                fl.StateTransitionsSeries(
                    value=f"{STATE_TOPIC}.phase", label="contact phase", enabled=True
                ),
                fl.StateTransitionsSeries(
                    value=f"{STATUS_TOPIC}.plan_phase", label="plan phase", enabled=True
                ),
            ]
        ),
    )
    forces = _plot(
        "member forces [N]", paths["member forces [N]"], [f"m{j}" for j in range(N_MEMBERS)]
    )
    wheels = _plot("wheel normal forces [N]", paths["wheel normal forces [N]"], list(WHEEL_LABELS))
    axles = _plot("axle loads [N]", paths["axle loads [N]"], list(AXLE_LABELS))
    right = fl.SplitContainer(
        direction="column",
        items=[
            fl.SplitItem(proportion=0.6, content=phase),
            fl.SplitItem(proportion=2, content=forces),
            fl.SplitItem(proportion=1, content=wheels),
            fl.SplitItem(proportion=1, content=axles),
        ],
    )
    return fl.Layout(
        content=fl.SplitContainer(
            direction="row",
            items=[
                fl.SplitItem(proportion=1.3, content=three_d),
                fl.SplitItem(proportion=1, content=right),
            ],
        )
    )


def layout_json() -> str:
    """The layout as indented JSON text (what ``docs/foxglove/geotruss_run.json`` holds)."""
    return json.dumps(json.loads(build_layout().to_json()), indent=2) + "\n"


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    text = layout_json()
    if args:
        Path(args[0]).write_text(text)
        print(f"wrote {args[0]}", file=sys.stderr)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
