"""The semantic phase outcomes of a step climb: P1-P4 and restoration (Section 3.4).

The designer states each outcome in the world frame of the step (wall at ``wall_x``), as
targets y*_k(H) on a few points; eq. source_solve then chooses how all 21 members coordinate.
Each phase is a sequence of continuation knots gamma_k(s), s in (0, 1]; the last knot is the
phase endpoint.  A wheel being moved is lifted (its surface NONE) and follows a path up, over
and down onto the top, clear of the edge; the other three wheels support the truss
quasi-statically (the NLP carries the equilibrium, so the centre of mass stays over them).

Sequence:
  start  the approach stance: the nominal morphology's wheel positions with the rear wheels
         ``REAR_OFFSET`` sideways (the truss between solved, :func:`start_nodes`), front wheel
         rims ``START_GAP`` from the wall, all on the ground.
  P1     front-right seating: FR lifted over the edge and set on the top.
  P2     front-left seating: FL likewise; both front wheels are then on the top.
  P3     edge-clearance elevation: raise the middle bottom node MB above the step top and
         roll forward until it reaches the edge (:func:`mb_beyond_edge`: 5 cm past it up to
         0.20 m, 5 cm before it above; segment 1); then, from there, roll on towards
         the wall with the rear wheels (segment 2; a soft target: as close as the shape allows).
  P4     wheelbase contraction for rear recovery: RR, then RL, lifted onto the top (from
         HIGH_STEP_HEIGHT on: RL lifted, RR rolled to the wall, RR lifted).
  restoration  back to the nominal morphology with all wheels on the top.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from .contact import ContactPhase, Surface
from .geometry import (
    DEFAULT_PARAMS,
    FL,
    FR,
    MB,
    RL,
    RR,
    WHEEL_NODES,
    FloatArray,
    TrussModelError,
    TrussParams,
)
from .phase_solve import PointTarget

#: Seat distance of the rear wheels, in wheel radii past the edge.  Seating them further
#: (1.0-2.5 r) does not extend the feasible range (the lift over the edge fails).
REAR_SEAT = 0.6
UNLOAD_FRACTIONS = (0.15, 0.08, 0.03)  # load caps (fraction of the weight) before a lift
START_GAP = 0.015  # m, front wheel rims to the wall at the start (> planner GROUND_WALL_GAP)
LIFT_CLEARANCE = 0.03  # m between a lifted wheel rim and the top surface while it passes over
LIFT_BACKOFF = 0.01  # m a lifted wheel moves away from the wall before rising
SEAT_BEYOND_EDGE = 0.6  # seated wheel centre this many wheel radii beyond the edge
#: knots over which a lifted wheel crosses from above the wall to above its seat (each knot
#: moves it a 1/LIFT_OVER_KNOTS share of the way; more knots: shorter motions between them)
LIFT_OVER_KNOTS = 2
REAR_APPROACH_GAP = 0.015  # m, rear wheel rims to the wall at the end of P3 (> the same)
MB_ELEVATION = 0.06  # m of the middle bottom node above the step top during P3
#: m past the edge the middle bottom node reaches at the end of P3 (negative: it stops before
#: the edge), for steps of MB_STOP_HEIGHT and above; below it, MB_BEYOND_EDGE_LOW.  Why: carried
#: past the edge (+0.05), P3 fails at 0.15, 0.19, 0.21, 0.22, 0.24 and 0.25 m and P4 at 0.17 and
#: 0.18 m; after P3 at 0.20 m MB's members to FL and FR sit at their minimum length (measured in
#: the rear-wall diagnostic), so the front axle cannot roll back under MB while the rear
#: recovers.  Stopped 5 cm before the edge, MB is still MB_ELEVATION above the step top, and the
#: sequence plans 0.05-0.16, 0.18-0.22, 0.24 and 0.25 m (``scripts/paper/rear_recovery_variants.py
#: --variant lift --mb-beyond-edge``; 0, -0.10 and -0.15 give the same verdicts at 0.10-0.30 m).
MB_BEYOND_EDGE = -0.05
#: Below MB_STOP_HEIGHT MB is carried 5 cm past the edge.  That outcome plans 0.05-0.14, 0.16,
#: 0.195 and 0.20 m and is the one the sim, the CAN run and the execution table execute; -0.05
#: there costs: the 0.195 m plan is feasible but slower, and the sim runs out of its 600 s before
#: the rear is up; the 0.10 -> 0.075 m transfer saves 63.0 % of the evaluations instead of
#: 65.5 %.  (-0.05 would also plan 0.15, 0.18 and 0.19 m, where +0.05 fails.)
MB_BEYOND_EDGE_LOW = 0.05
MB_STOP_HEIGHT = 0.205  # m: above the highest step the MB_BEYOND_EDGE_LOW outcome plans (0.20 m)


def mb_beyond_edge(height: float) -> float:
    """The P3 outcome for MB along x [m past the edge] at step height ``height`` [m]."""
    return MB_BEYOND_EDGE if height >= MB_STOP_HEIGHT else MB_BEYOND_EDGE_LOW


#: knots over which P3 carries the raised MB forward past the edge.  The whole truss rolls
#: forward there; with rolling without lateral slip a yawed axle drifts sideways as it rolls,
#: and 2 knots leave the continuation too long a step at 0.11-0.21 m.
MB_CARRY_KNOTS = 4

G, W, T, N = Surface.GROUND, Surface.WALL, Surface.TOP, Surface.NONE

#: Phase names (message/JSON interface) and the support phase each endpoint belongs to.
PHASES: tuple[tuple[str, ContactPhase], ...] = (
    ("P1_front_right_seating", ContactPhase.FRONT_WALL),
    ("P2_front_left_seating", ContactPhase.FRONT_TOP),
    ("P3_edge_clearance", ContactPhase.REAR_WALL),
    ("P4_rear_recovery", ContactPhase.TOP),
    ("restoration", ContactPhase.TOP),
)


@dataclass(frozen=True)
class KnotSpec:
    """One continuation knot: progress s, support surfaces, point targets, and for restoration
    the blend b of the length reference l_ref = (1 - b) l_start + b l_nom (None otherwise)."""

    s: float
    surfaces: tuple[Surface, Surface, Surface, Surface]
    targets: tuple[PointTarget, ...]
    length_blend: float | None = None
    #: (wheel, fraction): that supporting wheel carries at most this fraction of the weight
    unload: tuple[int, float] | None = None
    #: more such caps, on several wheels at once (e.g. both rear wheels before they go onto the
    #: wall face, whose friction can carry only part of the weight)
    load_fractions: tuple[tuple[int, float], ...] = ()


#: Lateral offset [m] of the rear wheels in the approach stance, towards -y (the side of FR and
#: RR, the wheels lifted first).  Why: a supporting wheel rolls without slipping sideways, so
#: the rear wheels' lateral positions are set by the stance they approach in, and lifting RR
#: over a 0.15-0.20 m edge with RL on the ground needs the rear axle shifted beside the front
#: one (with the rear wheels straight behind the front ones no RR-seated configuration exists
#: there).  The robot takes this stance on the flat before the step (a lane change of the rear
#: axle); the plan and the sim start in it.  Measured at 0.195 m with the step corner kept
#: (constraints.MEMBER_SAMPLES) and the cells on their sides (CELL_HEIGHT_MIN): -0.15, -0.21 and
#: -0.24 jam RL's lift-off with 11-13 members at a stroke limit; -0.27 and -0.30 plan.
REAR_OFFSET = -0.27


def start_nodes(wall_x: float, params: TrussParams = DEFAULT_PARAMS) -> FloatArray:
    """The approach stance placed with the front wheel rims START_GAP before the wall (9, 3) [m].

    Every wheel where the nominal morphology has it, the rear ones REAR_OFFSET sideways; the
    rest of the truss is solved (eq. source_solve on flat ground: closure, stroke, balance, the
    lengths as close to the nominal ones as the wheel positions allow).  A rigid shear of the
    nominal would take three members out of their stroke.
    """
    return _approach_stance(float(wall_x), params, REAR_OFFSET).copy()


@functools.lru_cache(maxsize=16)
def _approach_stance(wall_x: float, params: TrussParams, rear_offset: float) -> FloatArray:
    from .geometry import ML, MR, RT, nominal_nodes
    from .kinematics import member_lengths
    from .phase_solve import ConfigProblem, solve_configuration

    p = nominal_nodes(params)
    p[:, 0] += wall_x - params.wheel_radius - START_GAP - p[FL, 0]
    if rear_offset == 0.0:
        return p
    guess = p.copy()
    guess[[RL, RR, RT], 1] += rear_offset
    guess[[ML, MR, MB], 1] += 0.5 * rear_offset
    targets = tuple(
        PointTarget(WHEEL_NODES[w], a, float(guess[WHEEL_NODES[w], a]))
        for w in range(4)
        for a in (0, 1)
    )
    prob = ConfigProblem(
        surfaces=(G, G, G, G),
        targets=targets,
        height=1.0,
        wall_x=wall_x,
        q_ref=guess.reshape(-1),
        l_ref=member_lengths(p),
        fixed_y=np.full(4, np.nan),
        eps_y=1e-6,
    )
    sol = solve_configuration(prob, (guess, member_lengths(guess)), params=params, local=True)
    if not sol.success:
        raise TrussModelError(
            f"no approach stance with the rear cell offset {rear_offset} m: {sol.message}"
        )
    out = sol.nodes.copy()
    out.setflags(write=False)
    return out


def unload_knots(
    wheel: int, start: FloatArray, base: tuple[Surface, ...], progress: FloatArray
) -> list[KnotSpec]:
    """Weight-shift knots before wheel ``wheel`` is lifted, one per UNLOAD_FRACTIONS entry at
    the progress values ``progress``: the wheel keeps its contact at ``start`` (3,) while its
    load is capped ever lower, so the continuation moves the centre of mass over the other
    three wheels gradually."""
    node = WHEEL_NODES[wheel]
    hold = (PointTarget(node, 0, float(start[0])), PointTarget(node, 2, float(start[2])))
    return [
        KnotSpec(float(sv), base, hold, unload=(wheel, frac))  # type: ignore[arg-type]
        for sv, frac in zip(progress, UNLOAD_FRACTIONS, strict=True)
    ]


def _lift(
    wheel: int,
    p: FloatArray,
    base: tuple[Surface, ...],
    height: float,
    wall_x: float,
    params: TrussParams,
    s0: float,
    s1: float,
    seat: float = 0.0,
) -> list[KnotSpec]:
    """Knots that lift one wheel from where it stands in ``p`` (9, 3) over the edge onto the top.

    No soft centre-of-mass lean targets towards the three-wheel support: they break P2 seating
    and make the rear lifts worse."""
    r = params.wheel_radius
    node = WHEEL_NODES[wheel]
    start = p[node]
    x0 = min(float(start[0]), wall_x - r) - LIFT_BACKOFF
    z0 = float(start[2])
    zc = height + r + LIFT_CLEARANCE
    x1 = wall_x + (seat or SEAT_BEYOND_EDGE) * r
    way = [
        (float(start[0]), z0),  # wheel unloaded in place (the weight has moved off it)
        (x0, 0.5 * (z0 + zc)),
        (x0, zc),
        *(((1 - f) * x0 + f * x1, zc) for f in np.linspace(0.0, 1.0, LIFT_OVER_KNOTS + 1)[1:]),
        (x1, height + r),  # seated
    ]
    n_shift = len(UNLOAD_FRACTIONS)
    s = np.linspace(s0, s1, n_shift + len(way) + 1)[1:]
    lifted = tuple(N if w == wheel else base[w] for w in range(4))
    seated = tuple(T if w == wheel else base[w] for w in range(4))
    out = unload_knots(wheel, start, base, s[:n_shift])
    s = s[n_shift:]
    for k, (x, z) in enumerate(way):
        last = k == len(way) - 1
        surf = seated if last else lifted
        tg: tuple[PointTarget, ...] = (PointTarget(node, 0, x), PointTarget(node, 2, z))
        if k == 0:  # lift-off: the wheel leaves its contact where it stands (y too)
            tg = (*tg, PointTarget(node, 1, float(start[1])))
        out.append(KnotSpec(float(s[k]), surf, tg))  # type: ignore[arg-type]
    return out


#: Number of knot segments of each phase; a segment's targets are built from the configuration
#: reached at the end of the previous segment (P3 rolls the rear on from where MB's passage left
#: it; P4 lifts RR, then RL from wherever it rolled to).  Steps of HIGH_STEP_HEIGHT and above
#: have a three-segment P4 (:func:`phase_segments`).
PHASE_SEGMENTS: tuple[int, ...] = (1, 1, 2, 2, 1)
PHASE_SEGMENTS_HIGH: tuple[int, ...] = (1, 1, 2, 3, 1)
#: Rear recovery on high steps: RL is lifted first, then RR rolls to the wall (REAR_APPROACH_GAP, a
#: soft target: as close as the shape allows) in HIGH_ROLL_KNOTS knots, and is lifted last.  Why:
#: with RR lifted first (the order below HIGH_STEP_HEIGHT) RL's weight shift at 0.30 m fails at the
#: 8 % cap with 12 of the 21 members at a stroke limit, a reach limit.  With RL first and RR left
#: where P3 put it (its centre 0.253 m before the wall), RR unloads to 3 % but its lift-off fails:
#: the centre of mass cannot get SUPPORT_DISTANCE inside the other three wheels with a wheel that
#: far back on the ground.  Rolled towards the wall first (it gets to 0.225 m: closer, the rear axle
#: member RL-RR would cut the step corner), RR lifts off with the centre of mass 2.2 and 1.5 cm
#: inside the support triangle, so 0.30 m plans with a support distance of 1.5 cm, not 3.5 cm
#: (measured at 0.30 m with 7 clearance rows per member, no cell rows and the -0.21 m stance).
#: With the step corner and the cells kept, the source solves at 0.21 and 0.25 m fail (P4 at
#: s = 0.33; P1 at s = 0.56).
HIGH_STEP_HEIGHT = MB_STOP_HEIGHT  # m: one switch for the P3 and the P4 outcome
HIGH_ROLL_KNOTS = 4


def is_high_step(height: float, high_step: bool | None = None) -> bool:
    """Whether the high-step rear recovery (RL first) is the outcome at ``height`` [m]:
    ``high_step`` when it is given (a source plan also solves the other outcome, so that it can
    be projected to targets on the other side of HIGH_STEP_HEIGHT), else by the height."""
    return bool(height >= HIGH_STEP_HEIGHT) if high_step is None else bool(high_step)


def phase_segments(phase: int, height: float, high_step: bool | None = None) -> int:
    """Number of knot segments of phase ``phase`` at step height ``height`` [m] (``high_step``:
    see :func:`is_high_step`)."""
    table = PHASE_SEGMENTS_HIGH if is_high_step(height, high_step) else PHASE_SEGMENTS
    return table[phase]


def phase_knots(
    phase: int,
    prev_nodes: FloatArray,
    height: float,
    wall_x: float,
    params: TrussParams = DEFAULT_PARAMS,
    segment: int = 0,
    high_step: bool | None = None,
) -> list[KnotSpec]:
    """Knot specifications of ``segment`` of phase ``phase`` (0..4), starting from the
    configuration ``prev_nodes`` (9, 3) reached before it (``high_step``: the rear-recovery
    outcome, by default the one of ``height``; see :func:`is_high_step`)."""
    p = np.asarray(prev_nodes, dtype=float).reshape(9, 3)
    r = params.wheel_radius
    high = is_high_step(height, high_step)
    if not 0 <= phase < len(PHASE_SEGMENTS) or not 0 <= segment < phase_segments(
        phase, height, high
    ):
        raise ValueError(f"no segment {segment} in phase {phase} at a {height} m step")
    if phase == 0:
        return _lift(1, p, (G, G, G, G), height, wall_x, params, 0.0, 1.0)
    if phase == 1:
        return _lift(0, p, (G, T, G, G), height, wall_x, params, 0.0, 1.0)
    if phase == 2:
        if segment == 0:  # raise MB over the edge, then carry it past the edge
            x0, z0 = float(p[MB, 0]), float(p[MB, 2])
            zc = max(z0, height + MB_ELEVATION)  # raise MB, never push it down
            x1 = wall_x + mb_beyond_edge(height)
            carry = [(x0 + f * (x1 - x0), zc) for f in np.linspace(0.0, 1.0, MB_CARRY_KNOTS + 1)]
            way = [(x0, 0.5 * (z0 + zc)), *carry]
            return [
                KnotSpec(float(s), (T, T, G, G), (PointTarget(MB, 0, x), PointTarget(MB, 2, z)))
                for s, (x, z) in zip(np.linspace(0.0, 0.6, len(way) + 1)[1:], way, strict=True)
            ]
        # then roll on from where the rear wheels are until they reach the wall: the centre of
        # mass is then over the top, where the three-wheel supports of P4 can hold it
        xr0 = 0.5 * (p[RL, 0] + p[RR, 0])
        xr1 = wall_x - r - REAR_APPROACH_GAP
        out = []
        for s in (0.7, 0.8, 0.9, 1.0):
            b = (s - 0.6) / 0.4
            x = (1 - b) * xr0 + b * xr1
            tg = (PointTarget(RL, 0, x, soft=True), PointTarget(RR, 0, x, soft=True))
            out.append(KnotSpec(s, (T, T, G, G), tg))
        return out
    if phase == 3 and high:
        if segment == 0:
            return _lift(2, p, (T, T, G, G), height, wall_x, params, 0.0, 0.5, REAR_SEAT)
        if segment == 1:  # RR rolls towards the wall before its weight shift
            x0, x1 = float(p[RR, 0]), wall_x - r - REAR_APPROACH_GAP
            progress = np.linspace(0.5, 0.6, HIGH_ROLL_KNOTS + 1)[1:]
            xs = x0 + (x1 - x0) * np.arange(1, HIGH_ROLL_KNOTS + 1) / HIGH_ROLL_KNOTS
            return [
                KnotSpec(float(sv), (T, T, T, G), (PointTarget(RR, 0, float(x), soft=True),))
                for sv, x in zip(progress, xs, strict=True)
            ]
        return _lift(3, p, (T, T, T, G), height, wall_x, params, 0.6, 1.0, REAR_SEAT)
    if phase == 3:
        if segment == 0:
            return _lift(3, p, (T, T, G, G), height, wall_x, params, 0.0, 0.5, REAR_SEAT)
        return _lift(2, p, (T, T, G, T), height, wall_x, params, 0.5, 1.0, REAR_SEAT)
    return [KnotSpec(s, (T, T, T, T), (), s) for s in (0.25, 0.5, 0.75, 1.0)]


def knot_surfaces_of_phase(
    phase: int, height: float = 0.1, high_step: bool | None = None
) -> tuple[tuple[int, int, int, int], ...]:
    """Support surfaces (Surface values) of each knot of a phase, in order, at step height
    ``height`` [m] (the default: the sequence of every step below HIGH_STEP_HEIGHT;
    ``high_step``: see :func:`is_high_step`).

    The surfaces depend only on the phase's structure and on which side of HIGH_STEP_HEIGHT
    the step is, so a receiver of a plan message can restore them from the phase index.
    """
    dummy = np.zeros((9, 3))
    out: list[tuple[int, int, int, int]] = []
    for seg in range(phase_segments(phase, height, high_step)):
        for spec in phase_knots(phase, dummy, height, 0.0, DEFAULT_PARAMS, seg, high_step):
            out.append(tuple(int(s) for s in spec.surfaces))  # type: ignore[arg-type]
    return tuple(out)


def support_configuration_targets(
    phase: ContactPhase, height: float, wall_x: float, params: TrussParams = DEFAULT_PARAMS
) -> KnotSpec:
    """Wall-support configurations of the feasibility analysis: both wheels of an axle pressed
    on the wall face half-way between the ground and the edge (front or rear)."""
    r = params.wheel_radius
    z = r + 0.5 * max(height - r, 0.0)
    if phase == ContactPhase.FRONT_WALL:
        return KnotSpec(1.0, (W, W, G, G), (PointTarget(FL, 2, z), PointTarget(FR, 2, z)))
    if phase == ContactPhase.REAR_WALL:
        return KnotSpec(1.0, (T, T, W, W), (PointTarget(RL, 2, z), PointTarget(RR, 2, z)))
    raise ValueError(f"only the wall phases are solved separately, not {phase!r}")
