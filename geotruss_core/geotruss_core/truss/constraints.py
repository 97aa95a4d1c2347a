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
from .geometry import MEMBERS, N_NODES, N_WHEELS, WHEEL_NODES

NODE_CLEARANCE = 0.04  # m, radius of a node hub for clearance
MEMBER_CLEARANCE = 0.02  # m, radius of a member tube for clearance
MEMBER_SAMPLES = (0.125, 0.25, 0.375, 0.5, 0.625, 0.75, 0.875)  # fractions checked for clearance
TOP_SEAT_MARGIN = 0.5  # a wheel on the top has its centre >= this * r beyond the edge
SMOOTH_MAX_WIDTH = 0.01  # m, rounding of the step corner in the NLP's smooth clearance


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
    front, rear = WHEEL_NODES[:2], WHEEL_NODES[2:]
    for i in front:
        for j in rear:
            d2 = sum((pos[i, a] - pos[j, a]) ** 2 for a in range(3))
            out.append((f"wheels {i} and {j} apart (m^2)", d2 - (2 * r + WHEEL_GAP) ** 2))
    return out


def clearance_inequalities(
    pos: Any,
    surfaces: tuple[Surface, ...],
    height: Any,
    wall_x: Any,
    r: float,
    fmax: Callable[[Any, Any], Any],
) -> list[tuple[str, Any]]:
    """Nodes, wheels and member sample points outside the step block and above the ground.

    The block is {x >= wall_x, z <= H}; a point of radius rho is clear of it when
    max(wall_x - x - rho, z - H - rho) >= 0, and clear of the ground when z - rho >= 0.
    A wheel supported on the wall or the top is placed by its contact equality and support
    inequality instead (its rim touches the block by definition).
    """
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
        for f in MEMBER_SAMPLES:
            px = (1 - f) * pos[i, 0] + f * pos[j, 0]
            pz = (1 - f) * pos[i, 2] + f * pos[j, 2]
            clear = fmax(wall_x - px - MEMBER_CLEARANCE, pz - height - MEMBER_CLEARANCE)
            out.append((f"member {e} at {f:.2f} clear of step", clear))
            out.append((f"member {e} at {f:.2f} above ground", pz - MEMBER_CLEARANCE))
    return out
