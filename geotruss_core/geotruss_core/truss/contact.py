"""Contact phases of a step climb: which wheel touches which surface, contact Jacobians, rolling.

The world frame has the ground at z = 0 for x < ``wall_x``, the vertical wall at x = ``wall_x``
for 0 <= z <= H, and the step top at z = H for x > ``wall_x``.  Wheels are centred on their
nodes (see :mod:`.geometry`), so a wheel on a surface has its node one wheel radius off it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from .geometry import (
    DEFAULT_PARAMS,
    MEMBERS,
    N_COORDS,
    N_WHEELS,
    WHEEL_AXLE_MEMBER,
    WHEEL_NODES,
    FloatArray,
    TrussModelError,
    TrussParams,
)
from .kinematics import as_nodes

#: Highest step the geometry could ever reach: front axle raised by the longest chain of two
#: fully extended members above a wheel on the ground, less a wheel radius.  Heights beyond it
#: are rejected before any solve.
GEOMETRIC_HEIGHT_LIMIT = 0.70  # m


class Surface(IntEnum):
    """Surface a wheel touches (values match geotruss_msgs/TrussState SURFACE_*)."""

    NONE = 0
    GROUND = 1
    WALL = 2
    TOP = 3


class ContactPhase(IntEnum):
    """The five support phases of a step climb (values match TrussState PHASE_*)."""

    GROUND = 0
    FRONT_WALL = 1
    FRONT_TOP = 2
    REAR_WALL = 3
    TOP = 4


#: Phase value of a state whose wheel contacts match no support phase (TrussState.PHASE_UNKNOWN).
PHASE_UNKNOWN = 255

G, W, T, N = Surface.GROUND, Surface.WALL, Surface.TOP, Surface.NONE

#: Surface under each wheel (FL, FR, RL, RR) in each support phase.
PHASE_SURFACES: dict[ContactPhase, tuple[Surface, Surface, Surface, Surface]] = {
    ContactPhase.GROUND: (G, G, G, G),
    ContactPhase.FRONT_WALL: (W, W, G, G),
    ContactPhase.FRONT_TOP: (T, T, G, G),
    ContactPhase.REAR_WALL: (T, T, W, W),
    ContactPhase.TOP: (T, T, T, T),
}

PHASE_NAMES: dict[ContactPhase, str] = {
    ContactPhase.GROUND: "all wheels on ground",
    ContactPhase.FRONT_WALL: "front wheels on wall",
    ContactPhase.FRONT_TOP: "front wheels on top",
    ContactPhase.REAR_WALL: "rear wheels on wall",
    ContactPhase.TOP: "all wheels on top",
}


@dataclass(frozen=True)
class Step:
    """A vertical step.  height: H [m] in (0, GEOMETRIC_HEIGHT_LIMIT]; wall_x: wall x [m]."""

    height: float
    wall_x: float = 0.0

    def __post_init__(self) -> None:
        check_height(self.height)
        if not math.isfinite(self.wall_x):
            raise TrussModelError(f"step wall_x must be finite, got {self.wall_x!r}")


def check_height(height: float, limit: float = GEOMETRIC_HEIGHT_LIMIT) -> float:
    """Validate a step height [m]; returns it as float or raises with the valid range."""
    try:
        h = float(height)
    except (TypeError, ValueError) as err:
        raise TrussModelError(
            f"step height must be a number in (0, {limit}] m, got {height!r}"
        ) from err
    if not math.isfinite(h) or h <= 0.0 or h > limit:
        raise TrussModelError(f"step height must be finite and in (0, {limit:.3f}] m, got {h!r}")
    return h


def surface_normal(surface: Surface) -> FloatArray:
    """Outward unit normal of a surface (pointing from the terrain into free space)."""
    if surface in (Surface.GROUND, Surface.TOP):
        return np.array([0.0, 0.0, 1.0])
    if surface == Surface.WALL:
        return np.array([-1.0, 0.0, 0.0])
    raise TrussModelError(f"surface {surface!r} has no normal")


def wheel_surface_gap(
    nodes: FloatArray,
    wheel: int,
    surface: Surface,
    step: Step,
    params: TrussParams = DEFAULT_PARAMS,
) -> float:
    """Signed distance from the wheel rim to a surface [m]: 0 in contact, > 0 clear of it."""
    c = as_nodes(nodes)[WHEEL_NODES[wheel]]
    r = params.wheel_radius
    if surface == Surface.GROUND:
        return float(c[2] - r)
    if surface == Surface.TOP:
        return float(c[2] - step.height - r)
    if surface == Surface.WALL:
        return float(step.wall_x - r - c[0])
    raise TrussModelError(f"surface {surface!r} has no gap")


def axle_direction(nodes: FloatArray, wheel: int) -> FloatArray:
    """Unit axle direction of a wheel (along its bottom member, pointing left, +y)."""
    p = as_nodes(nodes)
    i, j = MEMBERS[WHEEL_AXLE_MEMBER[wheel]]
    a = p[i] - p[j]  # FL - FR or RL - RR: points left
    return a / np.linalg.norm(a)


@dataclass(frozen=True)
class ContactFrame:
    """Frame of one wheel contact: normal n, rolling direction t, lateral direction l (unit)."""

    wheel: int
    node: int
    surface: Surface
    normal: FloatArray
    rolling: FloatArray
    lateral: FloatArray


def contact_frames(nodes: FloatArray, surfaces: tuple[Surface, ...]) -> list[ContactFrame]:
    """Contact frames of the wheels whose surface is not NONE.

    The rolling direction is axle x normal (forward on the ground and the top, upward on the
    wall), the lateral direction completes the right-handed frame (t, l, n).
    """
    if len(surfaces) != N_WHEELS:
        raise TrussModelError(f"need one surface per wheel (4), got {len(surfaces)}")
    frames = []
    for w, s in enumerate(surfaces):
        if s == Surface.NONE:
            continue
        n = surface_normal(s)
        a = axle_direction(nodes, w)
        t = np.cross(a, n)
        nt = np.linalg.norm(t)
        if nt < 1e-6:
            raise TrussModelError(f"wheel {w} axle is normal to its contact surface: cannot roll")
        t /= nt
        lat = np.cross(n, t)
        frames.append(ContactFrame(w, WHEEL_NODES[w], s, n, t, lat))
    return frames


def contact_jacobian(nodes: FloatArray, surfaces: tuple[Surface, ...]) -> FloatArray:
    """Contact Jacobian J_c, shape (3 nc, 27): rows (n, t, l) of each active contact.

    ``J_c @ qdot`` gives the contact-point velocity in contact coordinates; ``J_c.T @ lam`` maps
    contact forces (normal, rolling, lateral) [N] to nodal forces.
    """
    frames = contact_frames(nodes, surfaces)
    jac = np.zeros((3 * len(frames), N_COORDS))
    for k, f in enumerate(frames):
        sl = slice(3 * f.node, 3 * f.node + 3)
        jac[3 * k, sl] = f.normal
        jac[3 * k + 1, sl] = f.rolling
        jac[3 * k + 2, sl] = f.lateral
    return jac


def rolling_constraints(
    nodes: FloatArray, surfaces: tuple[Surface, ...], params: TrussParams = DEFAULT_PARAMS
) -> tuple[FloatArray, FloatArray]:
    """Rolling without slip: ``A @ qdot = B @ omega`` for every wheel in contact.

    Per contact: no motion along the normal, rolling speed r*omega along t, no lateral slip.
    Returns A (3 nc, 27) and B (3 nc, 4) [m].
    """
    frames = contact_frames(nodes, surfaces)
    a = contact_jacobian(nodes, surfaces)
    b = np.zeros((3 * len(frames), N_WHEELS))
    for k, f in enumerate(frames):
        b[3 * k + 1, f.wheel] = params.wheel_radius
    return a, b


def classify_phase(surfaces: tuple[Surface, ...]) -> ContactPhase | None:
    """Support phase matching a wheel-surface assignment, or None if it is none of the five.

    A wheel touching nothing (lifted) takes the surface of its axle partner, so a phase is
    recognised while one wheel of an axle is in the air.  An axle in transition (one wheel on
    the top, the other on the ground or the wall) counts as that axle's wall phase: the front
    axle engaging the step is FRONT_WALL, the rear axle recovering is REAR_WALL.
    """
    s = list(surfaces)
    for a, b in ((0, 1), (2, 3)):
        if s[a] == Surface.NONE:
            s[a] = s[b]
        if s[b] == Surface.NONE:
            s[b] = s[a]
    front, rear = {s[0], s[1]}, {s[2], s[3]}
    if len(front) == 2 and Surface.TOP in front and rear <= {Surface.GROUND, Surface.WALL}:
        return ContactPhase.FRONT_WALL
    if front == {Surface.TOP} and len(rear) == 2 and Surface.TOP in rear:
        return ContactPhase.REAR_WALL
    for phase, ref in PHASE_SURFACES.items():
        if tuple(s) == ref:
            return phase
    return None
