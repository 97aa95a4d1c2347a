"""Contact flags (hysteresis) and the surface under a touching-down wheel from geometry and the
direction of its force."""

from __future__ import annotations

import numpy as np

from geotruss_core.truss.contact import ContactPhase, Step, Surface
from geotruss_core.truss.geometry import WHEEL_RADIUS
from geotruss_hw.state_estimation.contacts import choose_surface, contact_flag, contact_phase

STEP = Step(0.15, 0.0)
AXLE = np.array([0.0, 1.0, 0.0])
COV = np.eye(3) * 1.5**2


def _choose(point, force):
    return choose_surface(
        np.array(point), np.array(force), COV, AXLE, STEP, WHEEL_RADIUS, 0.8, 0.03, 8
    )


def test_hysteresis_keeps_its_state_inside_the_band():
    assert contact_flag(False, 3.5, 3.0, 1.5) and not contact_flag(True, 1.0, 3.0, 1.5)
    assert contact_flag(True, 2.0, 3.0, 1.5) and not contact_flag(False, 2.0, 3.0, 1.5)


def test_corner_is_decided_by_the_force_direction():
    """A wheel in the corner (on the ground, touching the wall) is equally close to both: a
    vertical force says ground, a force pushing it back (-x) says wall."""
    corner = (-WHEEL_RADIUS, 0.2, WHEEL_RADIUS)
    assert _choose(corner, (2.0, 0.0, 30.0)).surface == Surface.GROUND
    assert _choose(corner, (-30.0, 0.0, 3.0)).surface == Surface.WALL


def test_height_separates_ground_and_top():
    assert (
        _choose((0.1, 0.0, STEP.height + WHEEL_RADIUS + 0.002), (0, 0, 25)).surface == Surface.TOP
    )
    assert _choose((-0.3, 0.0, WHEEL_RADIUS - 0.001), (0, 0, 25)).surface == Surface.GROUND
    # half-way up the wall with a vertical force: only the wall is near, and its cone rejects
    # the force, but it is still the only candidate
    mid = _choose((-WHEEL_RADIUS, 0.0, 0.135), (0, 0, 25))
    assert mid.surface == Surface.WALL and mid.cone is not None and mid.cone.distance > 5.0


def test_far_from_every_surface_is_none():
    assert _choose((-0.3, 0.0, 0.2), (0, 0, 25)).surface == Surface.NONE


def test_phase_from_flags_and_surfaces():
    t, g = int(Surface.TOP), int(Surface.GROUND)
    on = np.ones(4, dtype=bool)
    assert contact_phase(on, np.array([t, t, g, g])) == ContactPhase.FRONT_TOP
    lifted = np.array([True, False, True, True])
    assert contact_phase(lifted, np.array([g, 0, g, g])) == ContactPhase.GROUND
    assert contact_phase(np.zeros(4, dtype=bool), np.zeros(4)) == 255
