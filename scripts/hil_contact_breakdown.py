"""Where the bridge's contact flags disagree with the sim's, from a geotruss-hil-run recording.

Pairs each ``/truss_state`` (the bridge's estimate) with the ``/sim/truth`` published one cycle
earlier (the sensor latency; both are published in the same bridge cycle, in that order, once the
robot is placed) and counts, per wheel, the cycles where the flags differ: estimate on / truth
off, estimate off / truth on, with the true contact phase and the true normal force then; and,
where both flags are on, the cycles where the surfaces differ (estimate / truth surface).

    .venv/bin/python scripts/hil_contact_breakdown.py RUN_DIR [RUN_DIR ...] \
        --out docs/data/issue18_hil_contact_breakdown.json
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path

import numpy as np
from rclpy.serialization import deserialize_message

from geotruss_core.truss.contact import Surface
from geotruss_msgs.msg import TrussState
from geotruss_recording.mcap_reader import read_recording

WHEELS = ("FL", "FR", "RL", "RR")
SURFACES = {int(s): s.name.lower() for s in Surface}


def _share_below(forces: dict[tuple[str, str], list[float]], limit: float) -> float | None:
    """Fraction of the disagreeing wheel-cycles whose true normal force is below ``limit`` [N]."""
    values = [f for v in forces.values() for f in v]
    return sum(f < limit for f in values) / len(values) if values else None


def breakdown(run: Path, lag: int = 1) -> dict[str, object]:
    rec = read_recording(run, ["/truss_state", "/sim/truth"])
    est = [deserialize_message(m.data, TrussState) for m in rec.messages["/truss_state"]]
    truth = [deserialize_message(m.data, TrussState) for m in rec.messages["/sim/truth"]]
    est = est[len(est) - len(truth) :]  # the truth starts at placement, with the estimates
    kinds: Counter[tuple[str, str, int]] = Counter()
    surfaces: Counter[tuple[str, str, str, int]] = Counter()
    forces: dict[tuple[str, str], list[float]] = {}
    n = 0
    all_agree = 0
    for k in range(lag, len(truth)):
        a, b = est[k], truth[k - lag]
        n += 1
        all_agree += all(a.wheel_contact[w] == b.wheel_contact[w] for w in range(4))
        for w in range(4):
            if a.wheel_contact[w] != b.wheel_contact[w]:
                kind = "estimate on, truth off" if a.wheel_contact[w] else "estimate off, truth on"
                kinds[(WHEELS[w], kind, int(b.phase))] += 1
                forces.setdefault((WHEELS[w], kind), []).append(float(b.wheel_normal_forces[w]))
            elif a.wheel_contact[w] and a.wheel_surface[w] != b.wheel_surface[w]:
                key = (
                    WHEELS[w],
                    SURFACES.get(int(a.wheel_surface[w]), "?"),
                    SURFACES.get(int(b.wheel_surface[w]), "?"),
                    int(b.phase),
                )
                surfaces[key] += 1
    return {
        "run": str(run),
        "cycles": n,
        "all_four_agree": all_agree / n if n else None,
        "disagreements": [
            {"wheel": w, "kind": kind, "true_phase": ph, "cycles": c}
            for (w, kind, ph), c in kinds.most_common()
        ],
        "surface_disagreements_in_contact": [
            {"wheel": w, "estimate": e, "truth": t, "true_phase": ph, "cycles": c}
            for (w, e, t, ph), c in surfaces.most_common()
        ],
        "disagreeing_wheel_cycles_with_true_normal_below_1N": _share_below(forces, 1.0),
        "true_normal_force_N_when_disagreeing": {
            f"{w} {kind}": {
                "median": float(np.median(v)),
                "p90": float(np.percentile(v, 90)),
                "max": float(np.max(v)),
            }
            for (w, kind), v in forces.items()
        },
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", type=Path, nargs="+")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    out = [breakdown(r) for r in args.runs]
    text = json.dumps(out, indent=1)
    print(text)
    if args.out is not None:
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
