#!/usr/bin/env python3
"""Diagnostic (not the planner): rear-recovery variants of the step sequence, knot by knot.

    .venv/bin/python scripts/diag_rear_recovery.py [--heights H ...] [--variant NAME ...]
                                                   [--json FILE]

Runs the planner's own source solve (``plan_source``: the same NLP, continuation, trust region,
support margin and membership tests) with phase P4 replaced by one of these knot sequences, and
prints every P4 knot: support surfaces (FL FR RL RR; 0 lifted, 1 ground, 2 wall, 3 top), solver
status, membership, beta*, wheel x positions and the failing condition.

  lift        the planner's P4 (RR, then RL, lifted from the ground over the edge; from
              outcomes.HIGH_STEP_HEIGHT on: RL lifted, RR rolled to the wall and lifted)
  wall        each rear wheel first rolls to the wall and climbs its face with the other rear
              wheel on the ground, then is lifted from the top of the wall over the edge
  wall-front  'wall' with soft targets that roll the front axle forward to a nominal wheelbase
              (0.8 m) from the rear seat during P3's second segment and P4, so the middle
              bottom node has room between the axles
  wall-both   the paper's "rear wheels on wall" support: the rear-wall support
              configuration is solved first at H with the rear wheels where P3 left them (the
              front axle free), then (1) with the rear wheels held, the front axle and the
              middle triangle move towards it (soft targets, --approach-knots knots), (2) both
              rear wheels go onto the wall face and climb it together, (3) RR and then RL are
              lifted from the top of the wall over the edge
  wall-hybrid RR to the wall and half-way up it (RL on the ground), then RL to the wall and up
              to RR's height (so member RL-RR passes below the step corner), both up to the
              edge together, then RR and RL lifted from the top of the wall
  restance    before P4's lifts, RL is lifted on the ground and set down --restance-dy
              inward (towards the robot's centre line) and --restance-dx along x: a wheel on
              the ground cannot move sideways, and the RR lift over a 0.20 m edge needs the
              rear stance shifted (see docs/RESULTS.md); then the planner's RR and RL lifts
              (--lift-first RL: RR is re-stanced and RL lifted first; --rear-seat: where the
              first lifted wheel is seated)

It shows why rear recovery fails on high steps (docs/RESULTS.md, "Feasible range").
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from geotruss_core.truss import outcomes
from geotruss_core.truss.contact import ContactPhase, Surface
from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    FL,
    FR,
    FT,
    MB,
    ML,
    MR,
    RL,
    RR,
    RT,
    WHEEL_NODES,
    nominal_nodes,
)
from geotruss_core.truss.kinematics import member_lengths
from geotruss_core.truss.outcomes import KnotSpec, _lift
from geotruss_core.truss.phase_solve import (
    ConfigProblem,
    PointTarget,
    solve_configuration,
)
from geotruss_planner.feasibility import available_cores, height_arg
from geotruss_planner.planning import core

G, W, T = Surface.GROUND, Surface.WALL, Surface.TOP
VARIANTS = ("lift", "wall", "wall-front", "wall-both", "wall-hybrid", "restance")
N_APPROACH = 10  # knots of wall-both's approach to the rear-wall support
N_CLIMB = 4  # knots up the wall face
WALL_TOP_MARGIN = 0.01  # m: the climbing wheel's contact stays this far below the edge
WALL_LIFTOFF = 0.006  # m: a wheel leaving the wall first steps off its face (> half the
#                       NLP's rounded-corner width, or the lifted wheel is not clear of the step)
_NOMINAL = nominal_nodes(DEFAULT_PARAMS)
NOMINAL_WHEELBASE = float(_NOMINAL[FL, 0] - _NOMINAL[RL, 0])  # m, of the nominal morphology
RESTANCE_RAISE = 0.03  # m the re-stanced wheel is lifted above the ground while it moves


@dataclass(frozen=True)
class RestanceOptions:
    """The re-stance variant's settings.  dy: m towards the centre line (y = 0); dx: m along
    x (negative = back); seat: the first lifted wheel's seat, wheel radii past the edge;
    first: the rear wheel lifted onto the top first ("RR" or "RL"; the other one is
    re-stanced before it)."""

    dy: float = 0.08
    dx: float = -0.10
    seat: float = outcomes.REAR_SEAT
    first: str = "RR"

    def label(self) -> str:
        return (
            f"restance dy {self.dy:+.2f} dx {self.dx:+.2f} seat {self.seat:.1f}r {self.first} first"
        )


def _climb(
    node: int,
    base: tuple[Surface, ...],
    s0: float,
    s1: float,
    h: float,
    wall_x: float,
    z_top: float | None = None,
    hold: tuple[PointTarget, ...] = (),
) -> list[KnotSpec]:
    """Roll rear wheel ``node`` to the wall on the ground, then up the face to ``z_top`` (its
    centre height [m]; default just below the edge), with the ``hold`` targets on every knot."""
    r = DEFAULT_PARAMS.wheel_radius
    top = h - WALL_TOP_MARGIN if z_top is None else z_top
    wheel = (RL, RR).index(node) + 2
    s_app = s0 + 0.2 * (s1 - s0)
    gap = max(WALL_LIFTOFF, core.GROUND_WALL_GAP + 0.002)  # a ground wheel keeps its wall gap
    out = [KnotSpec(s_app, base, (PointTarget(node, 0, wall_x - r - gap), *hold))]  # type: ignore[arg-type]
    surf = tuple(W if w == wheel else base[w] for w in range(4))
    for i in range(1, N_CLIMB + 1):
        z = r + i / N_CLIMB * (top - r)
        s = s_app + i / N_CLIMB * (s1 - s_app)
        out.append(KnotSpec(s, surf, (PointTarget(node, 2, z), *hold)))  # type: ignore[arg-type]
    return out


#: wall-hybrid: RR climbs to this fraction of the face before RL comes to the wall, so that
#: member RL-RR passes below the step corner (with RR on the top it hits the corner)
HYBRID_FRACTION = 0.5
#: before RL goes onto the wall its load is capped along these fractions of the weight: the
#: wall friction carries at most mu^2 / (1 + mu^2) = 39 % of the weight on both rear wheels.
#: (Also measured at 0.25 and 0.30 m: soft targets drawing MB up to 0.35-0.55 m above
#: the step top, or rolling the front axle back to 0.22-0.30 m past the wall, during this
#: unloading.  Neither changed the 0.30 m result; MB 0.45 and 0.55 broke 0.25 m.)
HYBRID_UNLOAD = (0.4, 0.33, 0.27, 0.21, 0.15)


def _wall_hybrid(
    p: Any, h: float, wall_x: float, segment: int, fraction: float = HYBRID_FRACTION
) -> list[KnotSpec]:
    """RR to the wall and half-way up it (RL on the ground); RL to the wall and up to RR's
    height; both up to the edge together; RR, then RL, lifted from the top of the wall."""
    r = DEFAULT_PARAMS.wheel_radius
    z_mid = r + fraction * (h - WALL_TOP_MARGIN - r)
    if segment == 0:
        return _climb(RR, (T, T, G, G), 0.0, 0.2, h, wall_x, z_mid)
    if segment == 1:  # RL to the wall, and unloaded there before it goes onto the face
        hold = (PointTarget(RR, 2, float(p[RR, 2])),)
        climb = _climb(RL, (T, T, G, W), 0.2, 0.4, h, wall_x, float(p[RR, 2]), hold)
        shift = [
            KnotSpec(climb[0].s + (k + 1) * 0.01, (T, T, G, W), climb[0].targets, unload=(2, frac))  # type: ignore[arg-type]
            for k, frac in enumerate(HYBRID_UNLOAD)
        ]
        return [climb[0], *shift, *climb[1:]]
    if segment == 2:
        zs = np.linspace(float(p[RL, 2]), h - WALL_TOP_MARGIN, N_CLIMB + 1)[1:]
        return _climb_both(zs, 0.4, 0.1)
    if segment == 3:
        return _lift_from(3, p, (T, T, W, W), h, wall_x, 0.5, 0.75)
    return _lift_from(2, p, (T, T, W, T), h, wall_x, 0.75, 1.0)


def _climb_both(zs: Any, s0: float, ds: float) -> list[KnotSpec]:
    """Both rear wheels up the wall face together, one knot per height in ``zs`` [m], at
    progress s0 + ds * (i + 1) / N_CLIMB (the front wheels on the top)."""
    return [
        KnotSpec(
            s0 + ds * (i + 1) / N_CLIMB,
            (T, T, W, W),
            (PointTarget(RL, 2, float(z)), PointTarget(RR, 2, float(z))),
        )
        for i, z in enumerate(zs)
    ]


def _lift_from(
    wheel: int, p: Any, base: tuple[Surface, ...], h: float, wall_x: float, s0: float, s1: float
) -> list[KnotSpec]:
    """The planner's lift; a wheel on the wall steps WALL_LIFTOFF off the face at lift-off."""
    specs = _lift(wheel, p, base, h, wall_x, DEFAULT_PARAMS, s0, s1, outcomes.REAR_SEAT)
    if base[wheel] != W:
        return specs
    n = len(outcomes.UNLOAD_FRACTIONS)  # the lift-off knot follows the weight-shift knots
    off = specs[n]
    tg = tuple(replace(t, value=t.value - WALL_LIFTOFF) if t.axis == 0 else t for t in off.targets)
    specs[n] = replace(off, targets=tg)
    return specs


def _restance(
    wheel: int, p: Any, base: tuple[Surface, ...], s0: float, s1: float, opt: RestanceOptions
) -> list[KnotSpec]:
    """Lift a rear wheel on the ground after the planner's gradual unloading, move it opt.dy
    towards y = 0 and opt.dx along x, and set it down on the ground."""
    node = WHEEL_NODES[wheel]
    x0, y0, z0 = (float(v) for v in p[node])
    dy = -opt.dy if y0 > 0 else opt.dy
    x1, y1, zc = x0 + opt.dx, y0 + dy, z0 + RESTANCE_RAISE
    way = [
        (x0, y0, z0),
        (x0, y0, zc),
        (0.5 * (x0 + x1), 0.5 * (y0 + y1), zc),
        (x1, y1, zc),
        (x1, y1, z0),
    ]
    n = len(outcomes.UNLOAD_FRACTIONS)
    s = np.linspace(s0, s1, n + len(way) + 1)[1:]
    out = outcomes.unload_knots(wheel, p[node], base, s[:n])
    lifted = tuple(Surface.NONE if w == wheel else base[w] for w in range(4))
    for k, (x, y, z) in enumerate(way):
        surf = base if k == len(way) - 1 else lifted  # set down on the ground at the end
        tg = (PointTarget(node, 0, x), PointTarget(node, 1, y), PointTarget(node, 2, z))
        out.append(KnotSpec(float(s[n + k]), surf, tg))  # type: ignore[arg-type]
    return out


#: Initial guesses of the rear-wall goal: the middle triangle (MB, ML, MR) of the P3 endpoint
#: shifted by (dx, dz) [m]; several branches exist, and the nearest to P3 is kept.
GOAL_GUESSES = ((0.0, 0.0), (-0.15, 0.10), (-0.30, 0.15), (0.0, 0.20))


def rear_wall_goal(p: Any, h: float, wall_x: float) -> Any:
    """The rear-wall support at ``h`` (both rear wheels half-way up the face) with the rear
    wheels at the lateral positions of ``p`` (9, 3) and the front wheels free (the planner's
    NLP, no trust region, targets as a penalty, q_ref = p), solved from each GOAL_GUESSES start;
    the solution nearest to ``p`` (smallest largest node displacement), or None when IPOPT
    finds none."""
    spec = outcomes.support_configuration_targets(ContactPhase.REAR_WALL, h, wall_x)
    fixed_y = np.array([np.nan, np.nan, p[RL, 1], p[RR, 1]])
    l_nom = member_lengths(outcomes.start_nodes(wall_x))
    prob = ConfigProblem(
        surfaces=spec.surfaces,
        targets=spec.targets,
        height=h,
        wall_x=wall_x,
        q_ref=p.reshape(-1),
        l_ref=l_nom,
        fixed_y=fixed_y,
        eps_y=float("inf"),
        mu_q=1.0,
    )
    best, best_d = None, np.inf
    for dx, dz in GOAL_GUESSES:
        g = p.copy()
        g[[MB, ML, MR], 0] += dx
        g[[MB, ML, MR], 2] += dz
        sol = solve_configuration(prob, (g, member_lengths(g)))
        dist = float(np.abs(sol.nodes - p).max())
        if sol.success and dist < best_d:
            best, best_d = sol.nodes, dist
    return best


APPROACHES = ("together", "mb-first", "all-nodes")


def _wall_both(
    p: Any,
    h: float,
    wall_x: float,
    segment: int,
    n_approach: int,
    approach: str = "together",
    rear_cap: float = 1.0,
) -> list[KnotSpec]:
    r = DEFAULT_PARAMS.wheel_radius
    if segment == 0:
        goal = rear_wall_goal(p, h, wall_x)
        if goal is None:  # the approach then holds still, and the climb's knots fail
            print(
                f"[diag] H={h:.3f} m: no rear-wall support with the rear stance of P3",
                file=sys.stderr,
            )
            goal = p
        out = []
        for k in range(1, n_approach + 1):
            b = k / n_approach
            bz, bx = b, b  # "together": every target blends at the same pace
            if approach == "mb-first":  # the middle triangle rises first, then all moves on
                bz, bx = min(1.0, 2.0 * b), max(0.0, 2.0 * b - 1.0)
            pts = [(FL, 0, bx), (FR, 0, bx), (MB, 0, bx), (MB, 2, bz), (ML, 2, bz), (MR, 2, bz)]
            if approach == "all-nodes":  # every non-wheel node blends in x, y and z
                pts = [(FL, 0, b), (FR, 0, b)]
                pts += [(n, a, b) for n in (FT, ML, MR, MB, RT) for a in (0, 1, 2)]
            tg = tuple(
                PointTarget(n, a, float((1 - bb) * p[n, a] + bb * goal[n, a]), soft=True)
                for n, a, bb in pts
            )
            hold = (PointTarget(RL, 0, float(p[RL, 0])), PointTarget(RR, 0, float(p[RR, 0])))
            caps = ()
            if rear_cap < 1.0:  # both rear wheels' loads capped ever lower towards rear_cap
                frac = (1 - b) * 1.0 + b * rear_cap
                caps = ((2, frac), (3, frac))
            out.append(KnotSpec(0.3 * b, (T, T, G, G), (*tg, *hold), load_fractions=caps))
        return out
    if segment == 1:
        zs = np.linspace(r + 0.004, h - WALL_TOP_MARGIN, N_CLIMB)
        return _climb_both(zs, 0.3, 0.2)
    if segment == 2:
        return _lift_from(3, p, (T, T, W, W), h, wall_x, 0.5, 0.75)
    return _lift_from(2, p, (T, T, W, T), h, wall_x, 0.75, 1.0)


def _with_front(specs: list[KnotSpec], x: float) -> list[KnotSpec]:
    extra = (PointTarget(FL, 0, x, soft=True), PointTarget(FR, 0, x, soft=True))
    return [replace(sp, targets=(*sp.targets, *extra)) for sp in specs]


def _install_p4(
    p4: Callable[[Any, float, float, Any, int], list[KnotSpec]], n_segments: int
) -> None:
    """Make ``p4(p, h, wall_x, params, segment)`` the planner's P4 knots, in ``n_segments``
    segments, and leave every other phase as it is (this process only)."""
    base = outcomes.phase_knots

    def knots(
        phase: int, p: Any, h: float, wall_x: float, params: Any = DEFAULT_PARAMS, segment: int = 0
    ) -> list[KnotSpec]:
        if phase != 3:
            return base(phase, p, h, wall_x, params, segment)
        return p4(p, h, wall_x, params, segment)

    core.phase_knots = knots  # type: ignore[assignment]
    segs = (*outcomes.PHASE_SEGMENTS[:3], n_segments, *outcomes.PHASE_SEGMENTS[4:])
    core.phase_segments = lambda phase, height: segs[phase]  # type: ignore[assignment]


def _install(
    variant: str,
    ro: RestanceOptions,
    n_approach: int = N_APPROACH,
    approach: str = "together",
    rear_cap: float = 1.0,
    hybrid_fraction: float = HYBRID_FRACTION,
) -> None:
    """Replace P4's knots in the planner's source solve by the variant's (this process only)."""
    if variant == "lift":
        return
    if variant == "wall-hybrid":
        _install_p4(
            lambda p, h, wall_x, params, seg: _wall_hybrid(p, h, wall_x, seg, hybrid_fraction), 5
        )
        return
    if variant == "wall-both":
        _install_p4(
            lambda p, h, wall_x, params, seg: _wall_both(
                p, h, wall_x, seg, n_approach, approach, rear_cap
            ),
            4,
        )
        return
    if variant == "restance":

        def restance_p4(
            p: Any, h: float, wall_x: float, params: Any, segment: int
        ) -> list[KnotSpec]:
            first, other = (3, 2) if ro.first == "RR" else (2, 3)  # wheel indices
            after = tuple(T if w == first else G for w in range(4))
            after = (T, T, *after[2:])
            seat2 = outcomes.REAR_SEAT
            seq = [
                lambda: _restance(other, p, (T, T, G, G), 0.0, 0.3, ro),
                lambda: _lift(first, p, (T, T, G, G), h, wall_x, params, 0.3, 0.65, ro.seat),
                lambda: _lift(other, p, after, h, wall_x, params, 0.65, 1.0, seat2),  # type: ignore[arg-type]
            ]
            return seq[segment]()

        _install_p4(restance_p4, 3)
        return
    base_knots = outcomes.phase_knots
    r = DEFAULT_PARAMS.wheel_radius
    front = variant == "wall-front"
    segs = list(outcomes.PHASE_SEGMENTS)

    def knots(
        phase: int, p: Any, h: float, wall_x: float, params: Any = DEFAULT_PARAMS, segment: int = 0
    ) -> list[KnotSpec]:
        xf = wall_x + outcomes.REAR_SEAT * r + NOMINAL_WHEELBASE
        if phase == 2 and segment == 1 and front:
            return _with_front(base_knots(phase, p, h, wall_x, params, segment), xf)
        if phase != 3:
            return base_knots(phase, p, h, wall_x, params, segment)
        seq = [
            lambda: _climb(RR, (T, T, G, G), 0.0, 0.2, h, wall_x),
            lambda: _lift_from(3, p, (T, T, G, W), h, wall_x, 0.2, 0.5),
            lambda: _climb(RL, (T, T, G, T), 0.5, 0.7, h, wall_x),
            lambda: _lift_from(2, p, (T, T, W, T), h, wall_x, 0.7, 1.0),
        ]
        specs = seq[segment]()
        return _with_front(specs, xf) if front else specs

    core.phase_knots = knots  # type: ignore[assignment]
    segs[3] = 4
    core.phase_segments = lambda phase, height: segs[phase]  # type: ignore[assignment]


def run_one(
    height: float,
    variant: str,
    ro: RestanceOptions,
    n_approach: int = N_APPROACH,
    approach: str = "together",
    rear_cap: float = 1.0,
    mb_beyond_edge: float | None = None,
    hybrid_fraction: float = HYBRID_FRACTION,
) -> dict[str, Any]:
    if mb_beyond_edge is not None:  # P3's carry of MB past the edge, at every height
        outcomes.MB_BEYOND_EDGE = outcomes.MB_BEYOND_EDGE_LOW = mb_beyond_edge
    _install(variant, ro, n_approach, approach, rear_cap, hybrid_fraction)
    plan = core.plan_source(height)
    p4 = plan.phases[3]
    knots = []
    for k in p4.knots:
        m, n = k.membership, k.solution.nodes
        knots.append(
            {
                "s": k.spec.s,
                "surfaces": [int(v) for v in k.spec.surfaces],
                "solver": k.solution.message,
                "in_M": m.ok,
                "beta": m.beta,
                "wheel_x": [float(n[i, 0]) for i in (FL, FR, RL, RR)],
                "mb": [float(v) for v in n[MB]],
                "failure": "" if m.ok else m.summary(),
            }
        )
    label = {
        "restance": ro.label(),
        "wall-both": f"wall-both {approach} rear cap {rear_cap:g}",
        "wall-hybrid": f"wall-hybrid RR at {hybrid_fraction:g}",
    }.get(variant, variant)
    if mb_beyond_edge is not None:
        label += f" MB past edge {mb_beyond_edge:g}"
    return {
        "height": height,
        "variant": label,
        "feasible": plan.feasible,
        "phases": {ph.name: ph.failure() or "ok" for ph in plan.phases},
        "objective_evaluations": plan.stats.objective_evaluations,
        "time_s": plan.time_s,
        "p4_knots": knots,
    }


def _print(res: dict[str, Any]) -> None:
    ok = "FEASIBLE" if res["feasible"] else "infeasible"
    print(
        f"\nH = {res['height']:.3f} m, variant {res['variant']}: {ok} "
        f"({res['objective_evaluations']} evaluations, {res['time_s']:.1f} s)"
    )
    for name, why in res["phases"].items():
        print(f"  {name:24s} {why[:110]}")
    print(
        f"  {'s':>6} {'surf':8} {'solver':14} {'in M':5} {'beta*':>6}  wheel x FL FR RL RR [m]"
        "   MB z [m]"
    )
    for k in res["p4_knots"]:
        surf = "".join(str(v) for v in k["surfaces"])
        wx = " ".join(f"{v:+.3f}" for v in k["wheel_x"])
        print(
            f"  {k['s']:6.3f} {surf:8} {k['solver'][:14]:14} {'yes' if k['in_M'] else 'NO':5} "
            f"{k['beta']:6.2f}  {wx}  {k['mb'][2]:.3f}  {k['failure'][:70]}"
        )


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument(
        "--heights",
        type=height_arg,
        nargs="+",
        default=[0.15, 0.20, 0.30],
        metavar="H",
        help="step heights [m] (default: 0.15 0.20 0.30)",
    )
    ap.add_argument("--variant", choices=VARIANTS, nargs="+", default=list(VARIANTS))
    ap.add_argument(
        "--restance-dy",
        type=float,
        nargs="+",
        default=[0.08],
        metavar="M",
        help="re-stance: m towards the centre line (several values: a grid)",
    )
    ap.add_argument(
        "--restance-dx",
        type=float,
        nargs="+",
        default=[-0.10],
        metavar="M",
        help="re-stance: m along x, negative = back (several values: a grid)",
    )
    ap.add_argument(
        "--rear-seat",
        type=float,
        default=outcomes.REAR_SEAT,
        metavar="R",
        help="re-stance: seat of the first lifted rear wheel, wheel radii past the "
        f"edge (default {outcomes.REAR_SEAT})",
    )
    ap.add_argument(
        "--lift-first",
        choices=("RR", "RL"),
        default="RR",
        help="re-stance: the rear wheel lifted onto the top first (default RR)",
    )
    ap.add_argument(
        "--approach-knots",
        type=int,
        default=N_APPROACH,
        metavar="N",
        help=f"wall-both: knots of the approach (default {N_APPROACH})",
    )
    ap.add_argument(
        "--approach",
        choices=APPROACHES,
        nargs="+",
        default=["together"],
        help="wall-both: how the approach blends its targets towards the rear-wall "
        "support: all at one pace, the middle triangle's height first, or every "
        "non-wheel node (default together)",
    )
    ap.add_argument(
        "--rear-cap",
        type=float,
        nargs="+",
        default=[1.0],
        metavar="F",
        help="wall-both: each rear wheel's load is capped down to this fraction of "
        "the weight over the approach (1 = no cap; several values: a grid)",
    )
    ap.add_argument(
        "--mb-beyond-edge",
        type=float,
        nargs="+",
        default=[None],
        metavar="M",
        help="P3: how far past the edge MB is carried [m], at every height "
        "(default: the planner's outcomes.mb_beyond_edge(H); several values: a "
        "grid)",
    )
    ap.add_argument(
        "--hybrid-fraction",
        type=float,
        nargs="+",
        default=[HYBRID_FRACTION],
        metavar="F",
        help="wall-hybrid: fraction of the face RR climbs before RL "
        f"comes to the wall (default {HYBRID_FRACTION}; several values: a grid)",
    )
    ap.add_argument("--jobs", type=int, default=available_cores(), help="worker processes")
    ap.add_argument("--json", type=Path, help="write all results here")
    a = ap.parse_args(argv)
    if a.jobs < 1:
        ap.error("--jobs must be >= 1")
    ros = [
        RestanceOptions(dy, dx, a.rear_seat, a.lift_first)
        for dy in a.restance_dy
        for dx in a.restance_dx
    ]
    # each variant's grid over its own options only (the others at their first value)
    cases = [
        (h, v, ro, a.approach_knots, how, rc, mb, hf)
        for v in a.variant
        for how in (a.approach if v == "wall-both" else a.approach[:1])
        for rc in (a.rear_cap if v == "wall-both" else a.rear_cap[:1])
        for mb in a.mb_beyond_edge
        for hf in (a.hybrid_fraction if v == "wall-hybrid" else a.hybrid_fraction[:1])
        for ro in (ros if v == "restance" else ros[:1])
        for h in a.heights
    ]
    print(f"[diag] {len(cases)} plans in {a.jobs} worker processes", file=sys.stderr)
    # one process per plan: _install patches the planner module of that process only
    with ProcessPoolExecutor(max_workers=a.jobs, max_tasks_per_child=1) as pool:
        results = list(pool.map(run_one, *zip(*cases, strict=True)))
    for res in results:
        _print(res)
    print("\nsummary:")
    for res in results:
        bad = next((f"{n}: {w}" for n, w in res["phases"].items() if w != "ok"), "")
        print(
            f"  {res['height']:.3f} m {res['variant']:42s} "
            f"{'FEASIBLE' if res['feasible'] else 'infeasible':10s} {bad[:90]}"
        )
    if a.json:
        a.json.write_text(json.dumps(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
