"""Contact flags, the surface under each wheel and the contact phase.

Flags: hysteresis on the estimated normal force (on above ``contact_on``, off below
``contact_off``), so that force noise near a light contact does not toggle them every period.

Surface: a wheel that touches down takes the surface that best explains both the geometry and
the force: its rim must be within ``surface_gate`` of the surface in odom (ground only before
the wall, top only past the edge, wall only below the edge), and its force must fit that
surface's friction cone.  The ground/top cone (about +z) and the wall cone (about -x) are
90 degrees apart and each only 2 atan(mu) = 77 degrees wide at mu = 0.8, so the force direction
separates the wall from the horizontal surfaces even with several degrees of attitude error;
ground and top differ only in height, which the geometry separates (the step is at least
several centimetres).  A wheel keeps its surface while it stays in contact (the pose solve
keeps using it); it is *reported* on the highest-priority surface it touches
(:func:`reported_surface`: top > wall > ground, as TrussState states), so a wheel in the corner
of the ground and the wall, or on the edge of a step lower than the wheel radius, is on the wall.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from geotruss_core.truss.contact import ContactPhase, Step, Surface, classify_phase
from geotruss_core.truss.geometry import FloatArray

from .loads import ConeFit, fit_cone
from .pose import surface_gap
from .types import PHASE_UNKNOWN

CANDIDATES = (Surface.GROUND, Surface.TOP, Surface.WALL)


def contact_flag(previous: bool, normal: float, on: float, off: float) -> bool:
    """Hysteresis: set above ``on`` [N], clear below ``off`` [N], else keep ``previous``."""
    if normal >= on:
        return True
    if normal <= off:
        return False
    return previous


def surface_allowed(point: FloatArray, surface: Surface, step: Step, r: float, gate: float) -> bool:
    """Whether a wheel centred at ``point`` (3,) odom can touch ``surface`` of ``step``."""
    x, z = float(point[0]), float(point[2])
    if surface == Surface.GROUND:
        return x <= step.wall_x - r + gate
    if surface == Surface.TOP:
        return x >= step.wall_x - gate
    if surface == Surface.WALL:
        return z <= step.height + gate
    return False


@dataclass(frozen=True)
class SurfaceChoice:
    """surface (NONE if no candidate passes the gate), gap [m], cone fit, score [-]."""

    surface: Surface
    gap: float
    cone: ConeFit | None
    score: float


def choose_surface(
    point: FloatArray,
    force: FloatArray,
    covariance: FloatArray,
    axle: FloatArray,
    step: Step,
    r: float,
    mu: float,
    gate: float,
    n_facets: int,
) -> SurfaceChoice:
    """The surface a touching-down wheel is on: smallest (gap / (gate / 3))^2 + cone distance^2
    over the surfaces whose gap is within ``gate`` [m] (odom point (3,) m, force (3,) N,
    covariance (3, 3) N^2, axle (3,) unit)."""
    best = SurfaceChoice(Surface.NONE, float("nan"), None, float("inf"))
    for s in CANDIDATES:
        if not surface_allowed(point, s, step, r, gate):
            continue
        gap = surface_gap(point, s, step, r)
        if abs(gap) > gate:
            continue
        cone = fit_cone(force, covariance, s, axle, mu, n_facets)
        score = (gap / (gate / 3.0)) ** 2 + cone.distance**2
        if score < best.score:
            best = SurfaceChoice(s, gap, cone, score)
    return best


#: surfaces in the order a TrussState reports them when a wheel touches several (the message's
#: "highest-priority one"): top, then wall, then ground
PRIORITY = (Surface.TOP, Surface.WALL, Surface.GROUND)


def step_touch(point: FloatArray, step: Step, r: float, touch_gap: float) -> Surface:
    """The step surface a rim centred at ``point`` (3,) odom touches, or NONE: the step is the
    solid x >= wall_x, 0 <= z <= height; a rim within ``touch_gap`` [m] of it touches its top
    where the nearest point lies more above than beside the centre, else its wall (so a wheel
    on the edge of a step lower than its radius is on the wall, as the sim reports it)."""
    x, z = float(point[0]), float(point[2])
    near_x, near_z = max(x, step.wall_x), min(max(z, 0.0), step.height)
    dx, dz = x - near_x, z - near_z
    if math.hypot(dx, dz) - r > touch_gap:
        return Surface.NONE
    return Surface.TOP if abs(dz) >= abs(dx) else Surface.WALL


def reported_surface(
    point: FloatArray, surface: Surface, step: Step, r: float, touch_gap: float
) -> Surface:
    """The surface a contact on ``surface`` is reported on: the highest-priority one of it and
    the step surface the rim touches (:func:`step_touch`): a wheel in the corner of the ground
    and the wall, or on a low step's edge, is on the wall."""
    touched = step_touch(point, step, r, touch_gap)
    if touched != Surface.NONE and PRIORITY.index(touched) < PRIORITY.index(surface):
        return touched
    return surface


def contact_phase(contact: np.ndarray, surface: np.ndarray) -> int:
    """ContactPhase value of the flagged wheels' surfaces, or PHASE_UNKNOWN (255)."""
    surfs = tuple(
        Surface(int(s)) if c else Surface.NONE for c, s in zip(contact, surface, strict=True)
    )
    if all(s == Surface.NONE for s in surfs):
        return PHASE_UNKNOWN
    phase: ContactPhase | None = classify_phase(surfs)
    return PHASE_UNKNOWN if phase is None else int(phase)
