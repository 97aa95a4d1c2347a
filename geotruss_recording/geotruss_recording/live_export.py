"""``geotruss-foxglove-export RUN [--out FILE] [--rate HZ] [--namespace NS]``: the live view's
channels for a recorded run, as an MCAP file that Foxglove opens beside the bag.

Reads ``/truss_state``, ``/step_plan`` and ``/controller_status`` of a recorded run (its bag
directory or ``.mcap`` file; ``--namespace robot_a`` reads ``/robot_a/truss_state`` ...) and
writes the same ``/truss_scene`` (3D, members coloured by force), ``/truss_state`` and
``/controller_status`` channels as the live view (:mod:`.live_foxglove`), at most ``--rate``
scenes per second of recorded stamp time (default 25).  Default output:
``<bag directory>_foxglove.mcap`` beside the bag directory (not inside it: a bag directory holds
one storage file).  Open it in Foxglove with the layout ``docs/foxglove/geotruss_run.json``.
Exit codes: 0 written, 2 bad input (no such run, no truss state in it).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import foxglove

from .bag import mcap_of
from .errors import RecordingError
from .live_foxglove import LiveChannels, status_record
from .live_scene import build_scene, state_record
from .mcap_reader import read_recording

PROG = "geotruss-foxglove-export"


@dataclass(frozen=True)
class ExportSummary:
    """What :func:`export_run` wrote: ``scenes`` scene + state messages, ``statuses`` status
    messages, from ``states`` recorded states, to ``path``."""

    path: Path
    states: int
    scenes: int
    statuses: int


def _stamp_ns(msg: Any) -> int:
    """The header stamp [ns]: sim time in a sim run (starting at 0), so that the scene lines up
    with the bag's header-stamped plots."""
    s = msg.header.stamp
    return int(s.sec) * 1_000_000_000 + int(s.nanosec)


def default_output(run: Path) -> Path:
    """``<bag directory>_foxglove.mcap`` beside the run's bag directory."""
    bag_dir = mcap_of(run).parent
    return bag_dir.parent / f"{bag_dir.name}_foxglove.mcap"


def export_run(
    run: str | Path, out: str | Path | None = None, *, rate_hz: float = 25.0, namespace: str = ""
) -> ExportSummary:
    """Write the live view's channels for recorded run ``run`` (see the module docstring)."""
    if not rate_hz > 0.0:
        raise RecordingError(f"--rate must be > 0 Hz, got {rate_hz}")
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    state_t, plan_t, status_t = (
        f"{ns}/{t}" for t in ("truss_state", "step_plan", "controller_status")
    )
    rec = read_recording(run, topics=[state_t, plan_t, status_t])
    states = rec.decoded(state_t)
    if not states:
        found = ", ".join(sorted(rec.channels)) or "none"
        raise RecordingError(f"{run}: no {state_t} messages (topics: {found})")
    plans = rec.decoded(plan_t)
    statuses = rec.decoded(status_t)
    path = Path(out) if out is not None else default_output(Path(run))
    period_ns = int(1e9 / rate_hz)
    context = foxglove.Context()
    n_scenes = n_status = 0
    with foxglove.open_mcap(path, allow_overwrite=True, context=context):
        channels = LiveChannels(context)
        p_i, plan, last = 0, None, None
        for log_ns, msg in states:
            while p_i < len(plans) and plans[p_i][0] <= log_ns:
                plan = plans[p_i][1]
                p_i += 1
            t = _stamp_ns(msg)
            if last is not None and 0 <= t - last < period_ns:
                continue
            last = t
            channels.log_scene(build_scene(msg, plan), state_record(msg), t)
            n_scenes += 1
        last = None
        for _, msg in statuses:
            t = _stamp_ns(msg)
            if last is not None and 0 <= t - last < period_ns:
                continue
            last = t
            channels.log_status(status_record(msg), t)
            n_status += 1
    return ExportSummary(path, len(states), n_scenes, n_status)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    ap.add_argument("run", type=Path, help="the run's bag directory or .mcap file")
    ap.add_argument("--out", type=Path, default=None, help="output .mcap (default: see above)")
    ap.add_argument("--rate", type=float, default=25.0, help="scenes per second of stamp time")
    ap.add_argument("--namespace", default="", help="the robot's namespace in the recording")
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    try:
        s = export_run(args.run, args.out, rate_hz=args.rate, namespace=args.namespace)
    except (RecordingError, ValueError) as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    print(
        f"{PROG}: wrote {s.path}: {s.scenes} scenes from {s.states} states, {s.statuses} statuses"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
