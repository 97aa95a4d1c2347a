"""What an executed run did beyond the pass rule of :mod:`.verdict`: the checks the MuJoCo model
can measure, and the plan compared with the execution (ROS-free, plain numpy).

Execution checks (:func:`execution_checks`), each reported in every run's JSON:

- ``sideways_slip``: each wheel's slip along its axle (the path length of its contact point's
  velocity along the axle, from the sim's ``/sim/diagnostics``), summed per plan phase.  Pass
  requires every wheel, every phase, under ``slip_bound_m`` (5 mm).  Why 5 mm: the planner treats
  a wheel as holding laterally, so every millimetre of sideways slide moves a support point the
  plan did not move; the planner keeps the weight ``support_distance`` (35 mm) inside the support
  polygon, and 5 mm is a seventh of that margin.  It is above the model's own floor: a wheel
  driven 0.55 m along a 30 or 45 degree axle slips 0.08 mm, and under a steady sideways push of
  half the friction limit a braked wheel creeps 0.018 mm/s (2.7 mm over a 150 s phase, a load
  no plan holds that long; scripts/wheel_physics_check.py).
- ``penetration``: the deepest a hub or member capsule went into the world in the solver's
  contacts (soft-contact give; limit ``contact_penetration_m``, 5 mm) and the deepest the surface
  of a member without collision geometry cut into the step or the ground (geometric; limit
  ``member_clearance_tolerance_m``, 1 mm).
- ``holding_limit``: total time members spent at the lead screws' holding limit (the screw would
  slip there); pass requires none.
- ``restoration``: the controller finished the restoration phase (plan phase "finished").

Plan against execution (:func:`plan_vs_executed`): every planned knot is compared with the
executed (noise-free) state at the moment the controller reached it (first status sample of
that phase with progress >= the knot's s): node positions, axle yaw (front FL->FR, rear
RL->RR) and wheel normal loads.  The planned loads are the planner's quasi-static model at the
knot (:func:`planned_wheel_loads`: the equilibrium at beta = 1 with the smallest largest member
force, on the knot's supports), so a deviation shows what the model leaves out (dynamics, the
wheel module moment, the truss's own compliance).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from geotruss_core.step_plan import PHASE_ORDER
from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    FL,
    FR,
    N_MEMBERS,
    N_WHEELS,
    RL,
    RR,
    WHEEL_NAMES,
    WHEEL_NODES,
    TrussParams,
)

F = NDArray[np.float64]
PLAN_FINISHED = len(PHASE_ORDER)  # ControllerStatus.plan_phase after the restoration
#: Layout of ``/sim/diagnostics`` (std_msgs/Float64MultiArray), see geotruss_sim.sim.
DIAG_LEN = 50
DIAG_SLIP = slice(45, 49)


@dataclass(frozen=True)
class ExecutionLimits:
    """Bounds of the execution checks (see the module docstring for the reasons)."""

    slip_bound_m: float = 0.005
    contact_penetration_m: float = 0.005
    member_clearance_tolerance_m: float = 0.001
    holding_limit_s: float = 0.0


def phase_name(k: int) -> str:
    return PHASE_ORDER[k] if 0 <= k < len(PHASE_ORDER) else ("finished" if k == 5 else str(k))


def phase_intervals(t: F, plan_phase: NDArray[np.int64]) -> list[tuple[int, float, float]]:
    """(phase, t_first, t_last) of each contiguous stretch of the controller's plan phase."""
    out: list[tuple[int, float, float]] = []
    for i, k in enumerate(plan_phase.tolist()):
        if out and out[-1][0] == k:
            out[-1] = (k, out[-1][1], float(t[i]))
        else:
            if out:  # the previous stretch ends where this one begins
                out[-1] = (out[-1][0], out[-1][1], float(t[i]))
            out.append((int(k), float(t[i]), float(t[i])))
    return out


def slip_by_phase(
    diag_t: F, diag_slip: F, status_t: F, plan_phase: NDArray[np.int64]
) -> dict[str, dict[str, float]]:
    """Sideways slip [m] per wheel, per plan phase: the growth of the cumulative slip series
    (diag_t (n,), diag_slip (n, 4)) over each phase's time interval."""
    out: dict[str, dict[str, float]] = {}
    if diag_t.size == 0 or status_t.size == 0:
        return out
    for k, a, b in phase_intervals(status_t, plan_phase):
        name = phase_name(k)
        if k >= PLAN_FINISHED:
            continue
        row = out.setdefault(name, dict.fromkeys(WHEEL_NAMES, 0.0))
        for w, wn in enumerate(WHEEL_NAMES):
            s = np.interp([a, b], diag_t, diag_slip[:, w])
            row[wn] += float(max(s[1] - s[0], 0.0))
    return out


def execution_checks(
    *,
    diag: F | None,
    status_t: F,
    plan_phase: NDArray[np.int64],
    t_start: float,
    limits: ExecutionLimits | None = None,
) -> dict[str, Any]:
    """The execution checks of a sim run: ``diag`` (n, 50) the recorded /sim/diagnostics rows
    (None: not recorded), the controller's plan phase over time, the run's start time [s]."""
    lim = limits or ExecutionLimits()
    out: dict[str, Any] = {"limits": lim.__dict__.copy(), "checks": {}, "failures": []}
    fails: list[str] = out["failures"]
    keep = status_t >= t_start - 1e-9
    st, ph = status_t[keep], plan_phase[keep]
    finished = bool(ph.size and int(ph.max()) >= PLAN_FINISHED)
    out["restoration_finished"] = finished
    out["checks"]["restoration"] = finished
    if not finished:
        last = phase_name(int(ph[-1])) if ph.size else "none"
        fails.append(f"the restoration did not finish (last plan phase {last})")
    if diag is None or diag.size == 0 or diag.shape[1] != DIAG_LEN:
        out["checks"]["sim_diagnostics"] = False
        fails.append("no /sim/diagnostics of the expected layout recorded")
        out["passed"] = False
        return out
    dt = diag[:, 0]
    slip = slip_by_phase(dt, diag[:, DIAG_SLIP], st, ph)
    worst = max((v for row in slip.values() for v in row.values()), default=0.0)
    out["sideways_slip_m"] = slip
    out["max_sideways_slip_per_phase_m"] = worst
    ok_slip = worst <= lim.slip_bound_m
    out["checks"]["sideways_slip"] = ok_slip
    if not ok_slip:
        ph_name, wheel = max(
            ((p, w) for p, row in slip.items() for w in row), key=lambda pw: slip[pw[0]][pw[1]]
        )
        fails.append(
            f"wheel {wheel} slipped {worst * 1e3:.1f} mm sideways in {ph_name} "
            f"(bound {lim.slip_bound_m * 1e3:.0f} mm per phase)"
        )
    last = diag[-1]
    hold = float(np.sum(last[22:43]))
    out["time_at_holding_limit_s"] = hold
    out["checks"]["holding_limit"] = hold <= lim.holding_limit_s
    if hold > lim.holding_limit_s:
        fails.append(f"members spent {hold:.2f} s at the lead screws' holding limit")
    geo, con = float(last[43]), float(last[49])
    out["member_clearance_penetration_m"] = geo
    out["contact_penetration_m"] = con
    ok_pen = geo <= lim.member_clearance_tolerance_m and con <= lim.contact_penetration_m
    out["checks"]["penetration"] = ok_pen
    if not ok_pen:
        fails.append(
            f"penetration of the world: member without collision geometry {geo * 1e3:.1f} "
            f"mm (limit {lim.member_clearance_tolerance_m * 1e3:.0f}), hub/member "
            f"contact {con * 1e3:.1f} mm (limit {lim.contact_penetration_m * 1e3:.0f})"
        )
    out["passed"] = all(out["checks"].values())
    return out


# --- plan against execution ---------------------------------------------------------------------


def axle_yaw(nodes: F) -> F:
    """Yaw [rad] of the front (FL->FR) and rear (RL->RR) axles' normal, (..., 2); 0 = axle along
    -y (the robot facing +x)."""
    p = np.asarray(nodes, dtype=float)
    out = []
    for a, b in ((FL, FR), (RL, RR)):
        d = p[..., b, :] - p[..., a, :]
        out.append(np.arctan2(d[..., 0], -d[..., 1]))
    return np.stack(out, axis=-1)


def knot_surfaces_of(
    nodes: F, height: float, wall_x: float, params: TrussParams, tol: float = 0.003
) -> tuple[int, ...]:
    """Surface code (0 none, 1 ground, 2 wall, 3 top) under each wheel of a knot, from its
    geometry (a wheel within ``tol`` of a surface touches it; top > wall > ground)."""
    r = params.wheel_radius
    out = []
    for n in WHEEL_NODES:
        x, _, z = nodes[n]
        s = 0
        if abs(z - r) <= tol and x < wall_x:
            s = 1
        if z < height + tol and abs(x - (wall_x - r)) <= tol:
            s = 2
        if x > wall_x - tol and abs(z - (height + r)) <= tol:
            s = 3
        out.append(s)
    return tuple(out)


def planned_wheel_loads(
    nodes: F, surfaces: tuple[int, ...], params: TrussParams, force_limit: float, mu: float
) -> F:
    """Wheel normal loads (4,) [N] of the planner's quasi-static model at a knot: the
    equilibrium at beta = 1 on ``surfaces`` with the smallest largest |member force| (NaN when
    none exists)."""
    from scipy.optimize import linprog

    from geotruss_core.truss.contact import Surface
    from geotruss_core.truss.statics import _lp_data

    surf = tuple(Surface(int(s)) for s in surfaces)
    frames, gens, a_eq, bounds, _ = _lp_data(
        np.asarray(nodes, float), surf, params, force_limit, mu, 8
    )
    nv = a_eq.shape[1]
    bounds = list(bounds)
    bounds[-1] = (1.0, 1.0)  # beta = 1: the robot's own weight
    a = np.hstack([a_eq, np.zeros((a_eq.shape[0], 1))])
    # |t_e| <= s
    rows = np.zeros((2 * N_MEMBERS, nv + 1))
    for e in range(N_MEMBERS):
        rows[2 * e, e], rows[2 * e, -1] = 1.0, -1.0
        rows[2 * e + 1, e], rows[2 * e + 1, -1] = -1.0, -1.0
    cost = np.zeros(nv + 1)
    cost[-1] = 1.0
    res = linprog(
        cost,
        A_ub=rows,
        b_ub=np.zeros(2 * N_MEMBERS),
        A_eq=a,
        b_eq=np.zeros(a.shape[0]),
        bounds=[*bounds, (0.0, None)],
        method="highs",
    )
    loads = np.full(N_WHEELS, np.nan)
    if res.status != 0:
        return loads
    loads[:] = 0.0
    nf = 8
    c = res.x[N_MEMBERS : N_MEMBERS + len(frames) * nf].reshape(len(frames), nf)
    for f, g, ck in zip(frames, gens, c, strict=True):
        loads[f.wheel] = float((g @ ck) @ f.normal)
    return loads


def plan_vs_executed(
    plan: Any,
    *,
    status_t: F,
    plan_phase: NDArray[np.int64],
    progress: F,
    state_t: F,
    state_nodes: F,
    state_normals: F,
    height: float,
    params: TrussParams = DEFAULT_PARAMS,
) -> dict[str, Any]:
    """Each planned knot against the executed state when the controller reached it.

    ``plan``: a :class:`geotruss_core.step_plan.StepPlan`; status (t, plan_phase, progress) and
    noise-free state (t, nodes (n, 9, 3), wheel normal forces (n, 4)) series.  Returns per-knot
    rows and the largest deviations (node position [m], axle yaw [deg], wheel load [N]).
    """
    rows: list[dict[str, Any]] = []
    mu = float(plan.friction) if plan.friction > 0 else params.friction
    fl = float(plan.member_force_limit) if plan.member_force_limit > 0 else params.member_force_max
    for k, ph in enumerate(plan.phases):
        for j, (knot, s) in enumerate(zip(ph.knots, ph.knot_progress, strict=True)):
            hit = np.flatnonzero(
                ((plan_phase == k) & (progress >= float(s) - 1e-9)) | (plan_phase > k)
            )
            if hit.size == 0:
                rows.append({"phase": ph.name, "knot": j, "s": float(s), "reached": False})
                continue
            t = float(status_t[hit[0]])
            i = min(int(np.searchsorted(state_t, t)), int(state_t.size) - 1)
            ex = state_nodes[i]
            pn = np.asarray(knot.nodes)
            surf = (
                tuple(int(v) for v in ph.knot_surfaces[j])
                if ph.knot_surfaces
                else knot_surfaces_of(pn, height, plan.step_distance, params)
            )
            planned_loads = planned_wheel_loads(pn, surf, params, fl, mu)
            rows.append(
                {
                    "phase": ph.name,
                    "knot": j,
                    "s": float(s),
                    "reached": True,
                    "t": t,
                    "node_deviation_m": float(np.max(np.linalg.norm(ex - pn, axis=1))),
                    "planned_axle_yaw_deg": np.degrees(axle_yaw(pn)).tolist(),
                    "executed_axle_yaw_deg": np.degrees(axle_yaw(ex)).tolist(),
                    "planned_wheel_loads_N": planned_loads.tolist(),
                    "executed_wheel_loads_N": np.asarray(state_normals[i], float).tolist(),
                }
            )
    reached: list[dict[str, Any]] = [r for r in rows if r["reached"]]

    def worst(key: str) -> dict[str, Any] | None:
        if not reached:
            return None
        vals = []
        for r in reached:
            if key == "node":
                v = r["node_deviation_m"]
            else:
                a = np.asarray(r[f"planned_{key}"], dtype=np.float64)
                b = np.asarray(r[f"executed_{key}"], dtype=np.float64)
                ok = np.isfinite(a) & np.isfinite(b)
                v = float(np.max(np.abs(a[ok] - b[ok]))) if ok.any() else math.nan
            vals.append(v)
        arr = np.array(vals)
        if not np.isfinite(arr).any():
            return None
        m = int(np.nanargmax(arr))
        return {"value": float(arr[m]), "phase": reached[m]["phase"], "knot": reached[m]["knot"]}

    return {
        "knots": rows,
        "knots_reached": len(reached),
        "knots_planned": len(rows),
        "max_node_deviation_m": worst("node"),
        "max_axle_yaw_deviation_deg": worst("axle_yaw_deg"),
        "max_wheel_load_deviation_N": worst("wheel_loads_N"),
    }
