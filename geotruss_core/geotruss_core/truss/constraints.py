"""Contact equalities c_{sigma,H}(q) = 0 and inequalities d_{sigma,H}(q) >= 0 (eq. morphology_set).

Written once over a generic array namespace so that the CasADi NLP (:mod:`.phase_solve`) and the
numeric membership test (:mod:`.morphology`) evaluate the very same expressions.  ``pos`` is a
(9, 3) array-like (numpy array or CasADi SX) indexable as ``pos[node, axis]``; ``fmax`` is the
element-wise maximum of the namespace (``np.maximum`` or ``casadi.fmax``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .contact import Surface
from .geometry import MEMBERS, N_NODES, N_WHEELS, WHEEL_AXLE_MEMBER, WHEEL_NODES

NODE_CLEARANCE = 0.04  # m, radius of a node hub for clearance
MEMBER_CLEARANCE = 0.02  # m, radius of a member tube for clearance
#: Fractions of each member checked for clearance: k / 24, k = 1..23.  Rows spaced closer than
#: the tube's diameter (0.68 m / 24 = 28 mm < 40 mm) keep the member's axis off the step corner
#: between two rows; with 7 rows the 0.195 m plan's RL-MB axis passed 0.4 mm beyond the edge
#: line and its climb held with that tube on the top (docs/RESULTS.md, "0.195 m with the step
#: corner and the cells kept").
MEMBER_SAMPLES = tuple(k / 24 for k in range(1, 24))
#: m kept from the step on top of MEMBER_CLEARANCE by every member but the two axle members, a
#: margin for the sim's tracking error (0: the planner's setting), and by the axle members (FL-FR,
#: RL-RR), whose position near the edge is that of their wheels on the lift path.
#: scripts/diag_step_corner.py measures both.
MEMBER_CLEARANCE_MARGIN = 0.0
AXLE_CLEARANCE_MARGIN = 0.0
#: m each outer node of a cell keeps from the shared triangle's plane (cell_side_rows; 0 = no
#: rows).  Without the rows, plans with the corner kept turned the rear cell through the shared
#: triangle, past a near-singular shape (sigma_21 down to 0.0004), and their climbs stopped
#: where the cell turned.  scripts/diag_step_corner.py measures it.
CELL_HEIGHT_MIN = 0.10
SHARED_TRIANGLE = (3, 4, 5)  # ML, MR, MB
#: outer nodes and their side of the shared triangle (+1: the front cell's FL, FR, FT)
CELL_OUTER_NODES = ((0, 1.0), (1, 1.0), (2, 1.0), (6, -1.0), (7, -1.0), (8, -1.0))
TOP_SEAT_MARGIN = 0.5  # a wheel on the top has its centre >= this * r beyond the edge
SMOOTH_MAX_WIDTH = 0.01  # m, rounding of the step corner in the NLP's smooth clearance
#: Whether clearance_inequalities adds the edge row of every member (edge_clearance).  Off: as
#: an NLP row it makes IPOPT report local infeasibility at knots where it is active (the 0.20 m
#: source's P4 at s = 0.72, the 0.195 m P3 at s = 0.60); scripts/plan_with_edge_clearance.py
#: plans with it.
MEMBER_EDGE_CLEARANCE = False
EDGE_CLEARANCE_CAP = 0.05  # m, edge clearance above which the row is constant (no gradient)
EDGE_SEGMENT_EPS = 1e-4  # m, regularises the edge distance of a member that is a point in x-z


def row_settings() -> tuple[Any, ...]:
    """The module settings that shape the rows of this module, as they are now: an NLP built
    under other settings has other rows (phase_solve keys its compiled problems by them)."""
    return (
        NODE_CLEARANCE,
        MEMBER_CLEARANCE,
        MEMBER_SAMPLES,
        MEMBER_CLEARANCE_MARGIN,
        AXLE_CLEARANCE_MARGIN,
        CELL_HEIGHT_MIN,
        TOP_SEAT_MARGIN,
        SMOOTH_MAX_WIDTH,
        MEMBER_EDGE_CLEARANCE,
        EDGE_CLEARANCE_CAP,
        EDGE_SEGMENT_EPS,
        FOLD_MARGIN,
        WHEEL_GAP,
    )


def member_clearance(e: int) -> float:
    """Clearance radius [m] member ``e`` keeps from the step block: its tube, plus
    AXLE_CLEARANCE_MARGIN for an axle member (FL-FR, RL-RR), else MEMBER_CLEARANCE_MARGIN."""
    axle = e in WHEEL_AXLE_MEMBER
    return MEMBER_CLEARANCE + (AXLE_CLEARANCE_MARGIN if axle else MEMBER_CLEARANCE_MARGIN)


def smooth_max_conservative(a: Any, b: Any, sqrt: Callable[[Any], Any]) -> Any:
    """A smooth lower bound of max(a, b): 1/2 (a + b + sqrt((a - b)^2 + w^2)) - w/2.

    It never exceeds max(a, b), so requiring it >= 0 implies max(a, b) >= 0: the NLP sees the
    step corner rounded by SMOOTH_MAX_WIDTH and keeps a little extra clearance there, while the
    membership test checks the exact max.
    """
    w = SMOOTH_MAX_WIDTH
    return 0.5 * (a + b + sqrt((a - b) ** 2 + w * w)) - 0.5 * w


def contact_equalities(
    pos: Any, surfaces: tuple[Surface, ...], height: Any, wall_x: Any, r: float
) -> list[tuple[str, Any]]:
    """Rim-on-surface equalities of the supporting wheels: [(label, expr)], expr = 0 [m]."""
    out = []
    for w in range(N_WHEELS):
        s = surfaces[w]
        n = WHEEL_NODES[w]
        if s == Surface.GROUND:
            out.append((f"wheel {w} on ground", pos[n, 2] - r))
        elif s == Surface.TOP:
            out.append((f"wheel {w} on top", pos[n, 2] - height - r))
        elif s == Surface.WALL:
            out.append((f"wheel {w} on wall", wall_x - r - pos[n, 0]))
    return out


def support_inequalities(
    pos: Any, surfaces: tuple[Surface, ...], height: Any, wall_x: Any, r: float
) -> list[tuple[str, Any]]:
    """Where on its surface a supporting wheel may be: [(label, expr)], expr >= 0 [m]."""
    out = []
    for w in range(N_WHEELS):
        s = surfaces[w]
        n = WHEEL_NODES[w]
        if s == Surface.TOP:
            out.append((f"wheel {w} over the top", pos[n, 0] - wall_x - TOP_SEAT_MARGIN * r))
        elif s == Surface.WALL:
            out.append((f"wheel {w} above ground on wall", pos[n, 2] - r))
            out.append((f"wheel {w} below edge on wall", height - pos[n, 2]))
    return out


FOLD_MARGIN = 0.15  # m: each triangle's centroid stays this far ahead of the next one (in x)
WHEEL_GAP = 0.02  # m between the rims of a front and a rear wheel (wheels as spheres of radius r)


def shape_inequalities(pos: Any, r: float) -> list[tuple[str, Any]]:
    """No folding and no wheel collision.

    The front, middle and rear triangles keep their order along the direction of travel:
    closure alone admits mirror-folded branches (a cell flipped through its shared triangle)
    that a continuation can jump to; they are not the robot's morphology.  A front and a rear
    wheel (radius ``r`` [m]) stay WHEEL_GAP apart: a compact rear recovery brings a front wheel
    back to the edge beside the rear ones (the wheels of one axle are a member length apart).
    Squared distances, so the expressions stay smooth for the NLP.
    """
    cx = [(pos[3 * k, 0] + pos[3 * k + 1, 0] + pos[3 * k + 2, 0]) / 3.0 for k in range(3)]
    out = [
        ("front cell ahead of middle", cx[0] - cx[1] - FOLD_MARGIN),
        ("middle cell ahead of rear", cx[1] - cx[2] - FOLD_MARGIN),
    ]
    if CELL_HEIGHT_MIN > 0.0:
        out += cell_side_rows(pos)
    front, rear = WHEEL_NODES[:2], WHEEL_NODES[2:]
    for i in front:
        for j in rear:
            d2 = sum((pos[i, a] - pos[j, a]) ** 2 for a in range(3))
            out.append((f"wheels {i} and {j} apart (m^2)", d2 - (2 * r + WHEEL_GAP) ** 2))
    return out


def cell_side_distances(pos: Any) -> list[Any]:
    """Signed distance [m] of each outer node (CELL_OUTER_NODES order) from the shared
    triangle's plane (ML, MR, MB), positive on its own side: front nodes ahead of the plane,
    rear nodes behind it, 0.40 m each in the nominal morphology."""
    a, b, c = (pos[k, :] for k in SHARED_TRIANGLE)
    u = [b[i] - a[i] for i in range(3)]
    v = [c[i] - a[i] for i in range(3)]
    n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
    norm = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]) ** 0.5
    return [
        side * sum(n[i] * (pos[node, i] - a[i]) for i in range(3)) / norm
        for node, side in CELL_OUTER_NODES
    ]


def cell_side_rows(pos: Any) -> list[tuple[str, Any]]:
    """Each outer node at least CELL_HEIGHT_MIN [m] on its own side of the shared triangle's
    plane (:func:`cell_side_distances`).  A cell turned through that plane is a mirror-folded
    branch of the closure that the cells' centroid order (FOLD_MARGIN) does not exclude once
    the shared triangle tilts, and the way there passes near a singular configuration, where
    the truss moves with its members held (:mod:`.conditioning` measures both)."""
    return [
        (f"node {node} on its side of the shared triangle", d - CELL_HEIGHT_MIN)
        for (node, _), d in zip(CELL_OUTER_NODES, cell_side_distances(pos), strict=True)
    ]


def edge_clearance(
    pos: Any, i: int, j: int, height: Any, wall_x: Any, fmax: Callable[[Any, Any], Any]
) -> Any:
    """Signed distance of member i-j's axis from the step edge, minus the tube radius [m].

    The step is a box extruded along y, so in the x-z plane its edge is the corner point
    C = (wall_x, H) and the member is the segment A-B between its end nodes' (x, z).  With both
    end nodes outside the block (the node constraints hold them there) the segment enters the
    block only if one end is in front of the wall below the top (x < wall_x, z <= H) and the
    other above the top (x >= wall_x, z > H), and it passes C on the block's side.  For such a
    member C projects inside the segment, and the distance is the signed distance of C from
    its line, positive when the line passes above C.  For every other member it is the
    distance from C to the segment (parameter clamped to [0, 1] with ``fmax``, the exact
    maximum).  The two agree where a member changes class (it passes above C there), so the
    expression is continuous with a continuous gradient; its sign tells the NLP on which side
    of C to move a member that cuts the corner, where an unsigned distance would push it
    further into the block.  Members along y (FL-FR, ML-MR, RL-RR) are points in x-z:
    EDGE_SEGMENT_EPS regularises the divisions.

    The value is capped at EDGE_CLEARANCE_CAP: a member farther from the edge gives a constant
    row with no gradient, so IPOPT's iterates, and the local solution a knot converges to, are
    those of the problem without the row wherever no member comes near the edge (the same
    feasible set: min(g, cap) >= 0 iff g >= 0).
    """
    ax, az = pos[i, 0], pos[i, 2]
    bx, bz = pos[j, 0], pos[j, 2]
    ux, uz = bx - ax, bz - az
    wx, wz = wall_x - ax, height - az
    eps2 = EDGE_SEGMENT_EPS**2
    uu = ux * ux + uz * uz + eps2
    t_raw = (wx * ux + wz * uz) / uu
    t = fmax(0.0 * t_raw, -fmax(-t_raw, -1.0 + 0.0 * t_raw))
    dx, dz = wx - t * ux, wz - t * uz
    dist = (dx * dx + dz * dz + eps2) ** 0.5
    front_i = 1.0 * (ax < wall_x) * (az <= height)
    front_j = 1.0 * (bx < wall_x) * (bz <= height)
    top_i = 1.0 * (ax >= wall_x) * (az > height)
    top_j = 1.0 * (bx >= wall_x) * (bz > height)
    orient = front_i * top_j - top_i * front_j  # +1: i in front, j above; -1: the reverse
    across = front_i * top_j + top_i * front_j
    signed = -(ux * wz - uz * wx) * orient / uu**0.5
    clear = signed + (1 - across) * dist - MEMBER_CLEARANCE
    return -fmax(-clear, -EDGE_CLEARANCE_CAP + 0.0 * clear)


def clearance_inequalities(
    pos: Any,
    surfaces: tuple[Surface, ...],
    height: Any,
    wall_x: Any,
    r: float,
    fmax: Callable[[Any, Any], Any],
    exact_max: Callable[[Any, Any], Any] | None = None,
) -> list[tuple[str, Any]]:
    """Nodes, wheels and member sample points (and, with MEMBER_EDGE_CLEARANCE, members near
    the edge) outside the step block and above the ground.

    The block is {x >= wall_x, z <= H}; a point of radius rho is clear of it when
    max(wall_x - x - rho, z - H - rho) >= 0, and clear of the ground when z - rho >= 0.
    A wheel supported on the wall or the top is placed by its contact equality and support
    inequality instead (its rim touches the block by definition).  With MEMBER_EDGE_CLEARANCE
    each member's tube also keeps rho from the step edge along its whole length
    (:func:`edge_clearance`, which clamps with ``exact_max``, default ``fmax``): the sample
    points alone let the segment between a sample above the top and the next one in front of
    the wall cut the corner.
    """
    clamp_max = fmax if exact_max is None else exact_max
    out = []
    wheel_nodes = set(WHEEL_NODES)
    on_block = {
        WHEEL_NODES[w] for w in range(N_WHEELS) if surfaces[w] in (Surface.WALL, Surface.TOP)
    }
    for n in range(N_NODES):
        rad = r if n in wheel_nodes else NODE_CLEARANCE
        if n not in on_block:
            out.append(
                (
                    f"node {n} clear of step",
                    fmax(wall_x - pos[n, 0] - rad, pos[n, 2] - height - rad),
                )
            )
        out.append((f"node {n} above ground", pos[n, 2] - rad))
    for e, (i, j) in enumerate(MEMBERS):
        if MEMBER_EDGE_CLEARANCE:
            edge = edge_clearance(pos, i, j, height, wall_x, clamp_max)
            out.append((f"member {e} clear of step edge", edge))
        rho = member_clearance(e)
        for f in MEMBER_SAMPLES:
            px = (1 - f) * pos[i, 0] + f * pos[j, 0]
            pz = (1 - f) * pos[i, 2] + f * pos[j, 2]
            clear = fmax(wall_x - px - rho, pz - height - rho)
            out.append((f"member {e} at {f:.2f} clear of step", clear))
            out.append((f"member {e} at {f:.2f} above ground", pz - MEMBER_CLEARANCE))
    return out
