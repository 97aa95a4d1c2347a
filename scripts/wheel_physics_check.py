"""Measured behaviour of the MuJoCo wheel model (docs/RESULTS.md, "Simulation model"):

- rolling along a yawed axle (0, 30, 45 deg): distance along the rolling direction against
  omega r t, sideways displacement, the sim's sideways-slip integral, axle yaw drift;
- creep of braked wheels under a steady sideways push of 0.2 and 0.5 of the friction limit, for
  the solver settings tried (pyramidal impratio 1, elliptic impratio 10, + no-slip iterations);
- the wheel motors' reaction: front wheels stalled against the wall, the torque arm's moment
  about the axle against the motor torques, the largest member force change;

    .venv/bin/python scripts/wheel_physics_check.py --json docs/data/issue17_wheel_physics.json
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np

from geotruss_core.step_plan import ActuatorCommandSample
from geotruss_core.truss.geometry import FL, N_MEMBERS, nominal_nodes
from geotruss_sim import mjcf
from geotruss_sim.scenarios import Friction, get_scenario
from geotruss_sim.sim import TrussSim

HOLD = np.zeros(N_MEMBERS)


def yawed(nodes: np.ndarray, yaw_deg: float, dx: float = -1.5) -> np.ndarray:
    a = math.radians(yaw_deg)
    rz = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    out = nodes @ rz.T
    out[:, 0] += dx
    return out


def run(sim: TrussSim, wheels: np.ndarray, seconds: float, rates: np.ndarray = HOLD) -> None:
    for _ in range(int(round(seconds / 0.02))):
        sim.step(ActuatorCommandSample(0.0, rates, wheels), 0.02)


def rolling(yaw: float) -> dict[str, float]:
    sc = get_scenario("source")
    sim = TrussSim(sc, start_nodes=yawed(nominal_nodes(sc.params()), yaw))
    sim.reset(settle_s=1.0)
    ax = sim.axle_directions()[0]
    fwd = np.array([-ax[1], ax[0], 0.0])
    fwd *= np.sign(fwd[0])
    yaw0 = math.atan2(ax[1], ax[0])
    c0 = sim.node_positions().mean(axis=0)
    s0 = sim.diagnostics().wheel_slip_m.copy()
    run(sim, np.full(4, 2.0), 3.0)
    dc = sim.node_positions().mean(axis=0) - c0
    ax1 = sim.axle_directions()[0]
    return {
        "yaw_deg": yaw,
        "commanded_m": 2.0 * sc.params().wheel_radius * 3.0,
        "along_rolling_m": float(dc @ fwd),
        "sideways_m": float(dc @ ax),
        "max_wheel_slip_m": float(np.max(sim.diagnostics().wheel_slip_m - s0)),
        "axle_yaw_change_deg": math.degrees(math.atan2(ax1[1], ax1[0]) - yaw0),
    }


def creep(opts: mjcf.SimOptions, ratio: float, mu: float = 0.4) -> float:
    sc = get_scenario("source").with_(friction=Friction(mu, mu, mu))
    sim = TrussSim(sc, options=opts, start_nodes=yawed(nominal_nodes(sc.params()), 30.0))
    sim.reset(settle_s=1.0)
    ax = sim.axle_directions()[0]
    c0 = sim.node_positions().mean(axis=0)
    g = sim.params.gravity
    sim.model.opt.gravity[:] = np.array([0.0, 0.0, -g]) + ratio * mu * g * ax
    run(sim, np.zeros(4), 2.0)
    return abs(float((sim.node_positions().mean(axis=0) - c0) @ ax)) / 2.0


def torque_path() -> dict[str, float]:
    sim = TrussSim(get_scenario("source").with_(height=0.30))
    sim.reset(settle_s=1.0)
    m, d = sim.model, sim.data

    def arm_moment() -> float:
        mujoco.mj_forward(m, d)
        eq = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, "torque_arm_F")
        rows = np.flatnonzero(
            (d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY) & (d.efc_id == eq)
        )
        tip = d.site_xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "arm_tip_F")]
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, mjcf.node_body(FL))
        return float(np.cross(tip - d.xpos[b], d.efc_force[rows]) @ d.xmat[b].reshape(3, 3)[:, 0])

    f0, a0 = sim.state().forces.copy(), arm_moment()
    run(sim, np.array([1.0, 1.0, 0.0, 0.0]), 0.6)
    acts = [
        mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, mjcf.wheel_actuator(w)) for w in (0, 1)
    ]
    tau = float(np.sum(d.actuator_force[acts]))
    return {
        "front_motor_torque_Nm": tau,
        "arm_moment_change_Nm": arm_moment() - a0,
        "max_member_force_change_N": float(np.max(np.abs(sim.state().forces - f0))),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", type=Path, required=True)
    a = ap.parse_args()
    base = mjcf.DEFAULT_OPTIONS
    variants = {
        "pyramidal, impratio 1": replace(base, cone="pyramidal", impratio=1.0, noslip_iterations=0),
        "elliptic, impratio 10": replace(base, noslip_iterations=0),
        "elliptic, impratio 10, 2 no-slip iterations (model)": base,
    }
    out = {
        "rolling": [rolling(y) for y in (0.0, 30.0, 45.0)],
        "creep_mps": {},
        "torque_path": torque_path(),
    }
    for name, opts in variants.items():
        out["creep_mps"][name] = {
            f"{r:.1f} of the friction limit": creep(opts, r) for r in (0.2, 0.5)
        }
    a.json.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
