"""Does the state estimator fit the bridge's 20 ms period?  Side by side, in one run.

Two identical rigs, each a HardwareBridge and 25 emulated modules on their own virtual CAN
channel, the modules reporting through the sensor model a robot standing on the ground in its
nominal shape (member forces of its quasi-static balance, geotruss_hw.state_estimation
.model_truth): rig A runs the estimator in its cycle, rig B does not.  The cycles alternate
A, B, A, B, ... so that both see the same machine load; each cycle is timed whole (receive,
supervise, send, forward kinematics, and for A the estimator), and A's estimator update on its
own.  A four-wheel stance is the estimator's dearest case (each wheel placed by the other three:
four extra pose solves).

    .venv/bin/python scripts/bench_bridge_estimator.py --cycles 1500 \
        --out docs/data/issue18_bridge_estimator_bench.json
"""

from __future__ import annotations

import argparse
import json
import os
import time
import uuid
from pathlib import Path

import can
import numpy as np

from geotruss_core.truss.contact import Step, Surface
from geotruss_core.truss.geometry import N_WHEELS, nominal_nodes
from geotruss_core.truss.kinematics import member_lengths
from geotruss_hw.bridge import HardwareBridge
from geotruss_hw.bridge_params import BridgeConfig
from geotruss_hw.emulator import EmulatorConfig, ModuleEmulator, PhysicsSample
from geotruss_hw.sensor_model import SensorFigures
from geotruss_hw.state_estimation import EstimatorConfig
from geotruss_hw.state_estimation.model_truth import static_truth

PERIOD = 0.02


def standing_physics():
    """A physics backend of the robot standing still on the ground in its nominal shape."""
    nodes = nominal_nodes()
    truth = static_truth(nodes, (Surface.GROUND,) * N_WHEELS)
    lengths = member_lengths(nodes)

    def physics(rates: np.ndarray, speeds: np.ndarray, dt: float) -> PhysicsSample:
        return PhysicsSample(lengths, np.zeros(21), truth.tensions.copy(), np.zeros(N_WHEELS))

    return physics


def rig(seed: int, estimate: bool) -> tuple[HardwareBridge, ModuleEmulator]:
    channel = f"bench-{uuid.uuid4().hex[:8]}"
    emu = ModuleEmulator(
        can.Bus(interface="virtual", channel=channel),
        EmulatorConfig(sensors=SensorFigures(), sensor_seed=seed),
        physics=standing_physics(),
    )
    bridge = HardwareBridge(
        BridgeConfig(interface="virtual", channel=channel),
        bus_factory=lambda: can.Bus(interface="virtual", channel=channel),
    )
    bridge.open(0.0)
    bridge.enable(0.0)
    if estimate:
        bridge.start_estimation(
            EstimatorConfig(step=Step(0.10, 2.0), initial_nodes=nominal_nodes())  # wall ahead
        )
    return bridge, emu


def stats(ms: list[float]) -> dict[str, float]:
    a = np.asarray(ms)
    return {
        "n": int(a.size),
        "mean": float(a.mean()),
        "p50": float(np.percentile(a, 50)),
        "p99": float(np.percentile(a, 99)),
        "max": float(a.max()),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=1500)
    ap.add_argument("--warmup", type=int, default=50)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    a_bridge, a_emu = rig(1, True)
    b_bridge, b_emu = rig(1, False)
    with_est, without, update, valid = [], [], [], 0
    t = 0.0
    for k in range(args.warmup + args.cycles):
        t += PERIOD
        a_emu.step(PERIOD)
        b_emu.step(PERIOD)
        t0 = time.perf_counter()
        ra = a_bridge.cycle(t)
        t1 = time.perf_counter()
        b_bridge.cycle(t)
        t2 = time.perf_counter()
        if k < args.warmup:
            continue
        if ra.estimation is None or ra.estimation.estimate is None:
            raise SystemExit(f"cycle {k}: no estimate ({ra.estimation})")
        with_est.append(1e3 * (t1 - t0))
        without.append(1e3 * (t2 - t1))
        update.append(ra.estimation.update_ms)
        valid += bool(ra.estimation.estimate.valid)
    out = {
        "command": f"scripts/bench_bridge_estimator.py --cycles {args.cycles}",
        "load_average": os.getloadavg(),
        "cpu_count": os.cpu_count(),
        "period_ms": 1e3 * PERIOD,
        "bridge_cycle_with_estimator_ms": stats(with_est),
        "bridge_cycle_without_estimator_ms": stats(without),
        "estimator_update_ms": stats(update),
        "ratio_median_with_over_without": float(np.median(with_est) / np.median(without)),
        "p99_with_estimator_over_period": float(np.percentile(with_est, 99) / (1e3 * PERIOD)),
        "valid_estimates": valid,
    }
    text = json.dumps(out, indent=2)
    print(text)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
