"""ROS-free closed loop for diagnosis: TrussSim + ControllerCore, pipelined (each command acts
one period late, as geotruss-sim-run's default), the scenario's measurement noise on the state
the controller sees.  Prints progress and each wheel's sideways slip per plan phase (from the
sim's own slip integral), so a slip source can be isolated by switching single noise channels
or parameters off.  Not the judged run (that is geotruss-sim-run, through the ROS graph).

    .venv/bin/geotruss-plan --source 0.10 --target 0.075 --json runs/plan075.json
    .venv/bin/python scripts/ros_free_climb.py --plan runs/plan075.json \
        --scenario perturbed_no_yaw --tmax 60 --noise length_m=0 --set support_tolerance=2e-4
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import replace

import numpy as np

from geotruss_control.config import default_config_path, load_config
from geotruss_control.controller_core import ControllerCore
from geotruss_core.step_plan import ActuatorCommandSample, Configuration, PhasePlan, StepPlan
from geotruss_core.truss.geometry import WHEEL_NAMES
from geotruss_sim.scenarios import get_scenario
from geotruss_sim.sim import TrussSim, add_noise


def load_plan(path: str) -> StepPlan:
    d = json.load(open(path))

    def conf(c):
        return Configuration(np.array(c["nodes"]), np.array(c["lengths"]))

    phases = tuple(
        PhasePlan(
            name=p["name"],
            contact_phase=p["contact_phase"],
            method=p["method"],
            reason=p["reason"],
            endpoint=conf(p["endpoint"]),
            knots=tuple(conf(k) for k in p["knots"]),
            knot_progress=np.array([k["s"] for k in p["knots"]]),
            knot_surfaces=tuple(tuple(k["surfaces"]) for k in p["knots"]),
            min_load_multiplier=p["min_load_multiplier"],
            min_stroke_reserve=p["min_stroke_reserve"],
        )
        for p in d["phases"]
    )
    return StepPlan(
        d["source_height"],
        d["target_height"],
        d["step_distance"],
        d["member_force_limit"],
        d["friction"],
        conf(d["nominal"]),
        phases,
        np.array(d["primitives"]),
    )


def axle_yaw(nodes):
    out = []
    for i, j in ((0, 1), (6, 7)):
        a = nodes[i] - nodes[j]
        out.append(math.degrees(math.atan2(-a[0], a[1])))
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--plan", default="runs/plan075.json")
    ap.add_argument("--scenario", default="perturbed")
    ap.add_argument("--height", type=float, default=0.075)
    ap.add_argument("--tmax", type=float, default=300.0)
    ap.add_argument("--nonoise", action="store_true")
    ap.add_argument("--noise", nargs="*", default=[])
    ap.add_argument("--set", nargs="*", default=[])
    ap.add_argument("--log", default="")
    ap.add_argument("--every", type=float, default=2.0)
    a = ap.parse_args()
    plan = load_plan(a.plan)
    sc = get_scenario(a.scenario, a.height)
    if a.nonoise:
        sc = sc.with_(
            noise=replace(
                sc.noise,
                node_position_m=0.0,
                length_m=0.0,
                rate_mps=0.0,
                force_n=0.0,
                wheel_speed_rps=0.0,
                normal_force_n=0.0,
            )
        )
    for kv in a.noise:
        k, v = kv.split("=")
        sc = sc.with_(noise=replace(sc.noise, **{k: float(v)}))
    cfg = load_config(default_config_path())
    ch = {}
    for kv in a.set:
        k, v = kv.split("=")
        ch[k] = json.loads(v)
    if ch:
        cfg = cfg.replace(**ch)
    sim = TrussSim(sc)
    sim.reset_to_plan(plan)
    core = ControllerCore(cfg, sc.params())
    core.set_plan(plan)
    rng = np.random.default_rng(sc.noise.seed)
    dt = cfg.dt
    cmd = ActuatorCommandSample.zero(sim.time)
    slip_prev = np.zeros(4)
    slip = {}
    t0w = time.perf_counter()
    last_print = -1e9
    fmax = 0.0
    phase = 0
    while sim.time < a.tmax:
        truth = sim.state()
        st = add_noise(truth, sc.noise, rng)
        core.feed_state(st, st.stamp)
        out = core.tick(st.stamp)
        sim.step(cmd, dt)
        cmd = out.command
        ref = out.reference
        phase = ref.plan_phase if ref is not None else phase
        s = sim.diagnostics().wheel_slip_m
        d = s - slip_prev
        slip_prev = s.copy()
        row = slip.setdefault(phase, np.zeros(4))
        row += d
        fmax = max(fmax, float(np.abs(truth.forces).max()))
        if sim.time - last_print >= a.every:
            last_print = sim.time
            yw = axle_yaw(truth.nodes)
            note = ref.note[:90] if ref else out.status.fault_text
            print(
                f"t={sim.time:6.1f} ph={phase} k={ref.knot if ref else -1} "
                f"tau={ref.tau if ref else 0:.2f} "
                f"yaw={yw[0]:+.2f},{yw[1]:+.2f} y={truth.nodes[[0, 1, 6, 7], 1].mean():+.3f} "
                f"slip={np.round(1e3 * slip[phase], 2).tolist()} F={fmax:.1f} {note}",
                flush=True,
            )
        if ref is not None and ref.finished:
            break
    print(
        "wall",
        round(time.perf_counter() - t0w, 1),
        "sim",
        round(sim.time, 1),
        "Fmax",
        round(fmax, 1),
    )
    for k, v in sorted(slip.items()):
        print("slip phase", k, dict(zip(WHEEL_NAMES, np.round(1e3 * v, 2).tolist(), strict=True)))


if __name__ == "__main__":
    sys.exit(main())
