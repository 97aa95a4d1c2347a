"""Member clearances over every knot of the recorded plans: the smallest distance between the
axes of members that share no node (the reason the sim models no robot-robot contact; see
geotruss_sim.mjcf), and per phase the member whose axis comes closest to the step edge.

    .venv/bin/python scripts/member_clearance.py RUN.mcap [RUN.mcap ...] --json OUT.json

A member is a capsule of ACTUATOR_OUTER_DIAMETER: two members touch when their axes come
closer than that diameter.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from geotruss_core.truss.geometry import ACTUATOR_OUTER_DIAMETER, MEMBER_NAMES, MEMBERS
from geotruss_rclpy.msg_conversions import plan_from_msg
from geotruss_recording.mcap_reader import read_recording


def segment_distance(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> float:
    """Closest distance between segments p0-p1 and q0-q1 (dense sampling of one, exact on the
    other)."""
    s = np.linspace(0.0, 1.0, 201)[:, None]
    pts = p0 * (1 - s) + p1 * s
    d = q1 - q0
    t = np.clip(((pts - q0) @ d) / (d @ d), 0.0, 1.0)[:, None]
    return float(np.min(np.linalg.norm(pts - (q0 + t * d), axis=1)))


def edge_distance(p: np.ndarray, e: int, height: float, wall_x: float) -> float:
    """Distance of member e's axis from the step edge (the line x = wall_x, z = height) [m],
    negative when the axis is inside the step."""
    s = np.linspace(0.0, 1.0, 801)[:, None]
    pts = p[MEMBERS[e, 0]] * (1 - s) + p[MEMBERS[e, 1]] * s
    dx, dz = wall_x - pts[:, 0], pts[:, 2] - height
    sd = np.hypot(np.maximum(dx, 0.0), np.maximum(dz, 0.0)) + np.minimum(np.maximum(dx, dz), 0.0)
    return float(sd.min())


def closest_to_edge_by_phase(plan_doc: dict, height: float) -> dict[str, dict]:
    """Per phase of a ``geotruss-plan --json`` document: the member axis closest to the step edge
    over its knots (``axis_to_edge_m`` [m], ``member``, ``knot``) and the phase's method."""
    out = {}
    for ph in plan_doc["phases"]:
        best = (np.inf, "", -1)
        for k, kn in enumerate(ph["knots"]):
            p = np.array(kn["nodes"] if isinstance(kn, dict) else kn)
            for e in range(len(MEMBERS)):
                v = edge_distance(p, e, height, plan_doc["step_distance"])
                if v < best[0]:
                    best = (v, MEMBER_NAMES[e], k)
        out[ph["name"]] = {
            "axis_to_edge_m": best[0],
            "member": best[1],
            "knot": best[2],
            "method": ph["method"],
        }
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("mcap", nargs="+", type=Path)
    ap.add_argument("--json", type=Path, required=True)
    a = ap.parse_args()
    pairs = [
        (e, f)
        for e in range(21)
        for f in range(e + 1, 21)
        if not set(MEMBERS[e].tolist()) & set(MEMBERS[f].tolist())
    ]
    out = []
    for path in a.mcap:
        msgs = read_recording(path, topics=["/step_plan"]).decoded("/step_plan")
        plan = plan_from_msg(msgs[-1][1])
        best = (np.inf, "", "", -1)
        edge = {}
        for ph in plan.phases:
            for k, knot in enumerate(ph.knots):
                p = np.asarray(knot.nodes)
                for e in range(21):
                    d = edge_distance(p, e, plan.target_height, plan.step_distance)
                    if d < edge.get(ph.name, {"axis_to_edge_m": np.inf})["axis_to_edge_m"]:
                        edge[ph.name] = {"axis_to_edge_m": d, "member": MEMBER_NAMES[e], "knot": k}
        for ph in plan.phases:
            for k, knot in enumerate(ph.knots):
                p = np.asarray(knot.nodes)
                for e, f in pairs:
                    d = segment_distance(
                        p[MEMBERS[e, 0]], p[MEMBERS[e, 1]], p[MEMBERS[f, 0]], p[MEMBERS[f, 1]]
                    )
                    if d < best[0]:
                        best = (d, f"{MEMBER_NAMES[e]} / {MEMBER_NAMES[f]}", ph.name, k)
        row = {
            "mcap": str(path),
            "target_height": plan.target_height,
            "min_axis_distance_m": best[0],
            "pair": best[1],
            "phase": best[2],
            "knot": best[3],
            "diameter_m": ACTUATOR_OUTER_DIAMETER,
            "surface_gap_m": best[0] - ACTUATOR_OUTER_DIAMETER,
            "closest_member_to_step_edge_by_phase": edge,
        }
        print(json.dumps(row))
        out.append(row)
    a.json.write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
