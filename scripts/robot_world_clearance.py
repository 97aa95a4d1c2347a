"""Closest approach of each hub and member capsule to the world over a recorded run: the recorded
noise-free states are put into the MuJoCo model kinematically and ``mj_geomDistance`` is taken
against the step wall, the top slab and the ground (negative = touching, the soft contact's give).

    .venv/bin/python scripts/robot_world_clearance.py RUN.mcap --height H [--topic T] --json OUT
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import mujoco
import numpy as np

from geotruss_recording.mcap_reader import read_recording
from geotruss_sim import mjcf
from geotruss_sim.scenarios import get_scenario
from geotruss_sim.sim import TrussSim


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("mcap", type=Path)
    ap.add_argument("--height", type=float, required=True)
    ap.add_argument("--topic", default="/truss_state")
    ap.add_argument("--every", type=int, default=5, help="use every n-th state")
    ap.add_argument("--json", type=Path, required=True)
    a = ap.parse_args()
    sim = TrussSim(get_scenario(None, a.height))
    m, d = sim.model, sim.data
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or "" for g in range(m.ngeom)]
    robot = [g for g, n in enumerate(names) if n.startswith(("hub_", "member_"))]
    world = [names.index(n) for n in (mjcf.WALL_GEOM, mjcf.TOP_GEOM, mjcf.GROUND_GEOM)]
    states = read_recording(a.mcap, topics=[a.topic]).decoded(a.topic)
    best: dict[str, dict[str, float | str]] = {}
    frm = np.zeros(6)
    for _, msg in states[:: a.every]:
        t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        d.qpos[:] = m.qpos0
        sim.set_pose_qpos(d.qpos, np.array([[q.x, q.y, q.z] for q in msg.nodes]))
        mujoco.mj_kinematics(m, d)
        for g in robot:
            for w in world:
                dist = mujoco.mj_geomDistance(m, d, g, w, 0.05, frm)
                if dist < float(best.get(names[g], {"distance_m": 1.0})["distance_m"]):
                    best[names[g]] = {"distance_m": dist, "t_s": t, "world_geom": names[w]}
    rows = dict(sorted(best.items(), key=lambda kv: float(kv[1]["distance_m"])))
    out = {"mcap": str(a.mcap), "height": a.height, "topic": a.topic, "closest": rows}
    a.json.write_text(json.dumps(out, indent=1) + "\n")
    for n, v in list(rows.items())[:6]:
        print(
            f"{n}: {1e3 * float(v['distance_m']):.2f} mm at t={float(v['t_s']):.1f} s "
            f"({v['world_geom']})"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
