"""Time the hand-written TrussState CDR path against rclpy.serialization, side by side.

    .venv/bin/python scripts/bench_truss_state_cdr.py [--calls 2000] [--rounds 15] [--json FILE]

Both ways do the whole job of the 50 Hz path: a ``TrussStateSample`` to bytes to publish
(``state_to_cdr`` vs ``serialize_message(state_to_msg(...))``) and received bytes to a validated
sample (``state_from_cdr`` vs ``state_from_msg(deserialize_message(...))``). The rounds
alternate between the two ways, so that machine load hits both alike; the medians per call and
their ratio are printed.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from rclpy.serialization import deserialize_message, serialize_message

from geotruss_core.step_plan import TrussStateSample
from geotruss_core.truss.geometry import N_MEMBERS, N_NODES, N_WHEELS
from geotruss_msgs.msg import TrussState
from geotruss_rclpy.msg_conversions import (
    state_from_cdr,
    state_from_msg,
    state_to_cdr,
    state_to_msg,
)


def sample(rng: np.random.Generator) -> TrussStateSample:
    return TrussStateSample(
        stamp=12.34,
        nodes=rng.normal(0.0, 0.5, (N_NODES, 3)),
        lengths=rng.uniform(0.47, 0.62, N_MEMBERS),
        rates=rng.normal(0.0, 0.005, N_MEMBERS),
        forces=rng.normal(0.0, 20.0, N_MEMBERS),
        wheel_speeds=rng.normal(0.0, 2.0, N_WHEELS),
        wheel_contact=np.array([True, True, False, True]),
        wheel_surface=np.array([1, 1, 2, 3], dtype=np.uint8),
        wheel_normal_forces=rng.uniform(0.0, 40.0, N_WHEELS),
        axle_loads=rng.uniform(0.0, 80.0, 2),
        phase=1,
    )


def per_call_us(fn: Callable[[], object], calls: int) -> float:
    t0 = time.perf_counter()
    for _ in range(calls):
        fn()
    return 1e6 * (time.perf_counter() - t0) / calls


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=2000, help="calls per timed round")
    ap.add_argument("--rounds", type=int, default=15, help="alternating rounds per way")
    ap.add_argument("--json", type=Path, help="also write the medians here")
    args = ap.parse_args(argv)
    s = sample(np.random.default_rng(1))
    raw = bytes(serialize_message(state_to_msg(s)))
    assert state_to_cdr(s)[:16] == raw[:16]
    cases = {
        "serialize": (lambda: state_to_cdr(s), lambda: serialize_message(state_to_msg(s))),
        "deserialize": (
            lambda: state_from_cdr(raw),
            lambda: state_from_msg(deserialize_message(raw, TrussState)),
        ),
    }
    result: dict[str, dict[str, float]] = {}
    print(f"TrussState ({len(raw)} bytes), median of {args.rounds} rounds x {args.calls} calls")
    print(f"{'direction':<12} {'hand-written':>14} {'rclpy.serialization':>20} {'ratio':>7}")
    for name, (hand, lib) in cases.items():
        hand_t: list[float] = []
        lib_t: list[float] = []
        for _ in range(args.rounds):
            hand_t.append(per_call_us(hand, args.calls))
            lib_t.append(per_call_us(lib, args.calls))
        h, lb = statistics.median(hand_t), statistics.median(lib_t)
        result[name] = {"hand_us": h, "library_us": lb, "library_over_hand": lb / h}
        print(f"{name:<12} {h:>11.1f} us {lb:>17.1f} us {lb / h:>6.1f}x")
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
