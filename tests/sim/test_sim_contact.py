"""Wheel contact flags, surfaces (GROUND / WALL / TOP from the contact geom) and support phases."""

from __future__ import annotations

import numpy as np
import pytest

from geotruss_core.step_plan import ActuatorCommandSample
from geotruss_core.truss.contact import ContactPhase, Surface
from geotruss_core.truss.geometry import WHEEL_NODES
from geotruss_sim.scenarios import get_scenario
from geotruss_sim.sim import TrussSim

G, W, T, N = (int(s) for s in (Surface.GROUND, Surface.WALL, Surface.TOP, Surface.NONE))


def _pitched(sim: TrussSim, front_z: float, rear: tuple[float, float]) -> np.ndarray:
    """The start morphology rotated rigidly about y so that the rear wheel centres sit at
    ``rear`` (x, z) and the front wheel centres at height ``front_z``."""
    p = sim.start_nodes.copy()
    fl, rl = WHEEL_NODES[0], WHEEL_NODES[2]
    base = p[fl] - p[rl]
    wb = float(np.hypot(base[0], base[2]))
    theta = np.arcsin((front_z - rear[1]) / wb)
    c, s = np.cos(theta), np.sin(theta)
    rot = np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])
    q = (p - p[rl]) @ rot.T
    q[:, 0] += rear[0]
    q[:, 2] += rear[1]
    return q


def _state_at(sim: TrussSim, nodes: np.ndarray, settle: float = 0.0):  # noqa: ANN202
    sim.place(nodes)
    if settle:
        sim.settle(settle)
    return sim.state()


def test_all_wheels_on_the_ground_at_the_start() -> None:
    sim = TrussSim(get_scenario("source"))
    s = sim.reset()
    assert list(s.wheel_surface) == [G, G, G, G]
    assert s.wheel_contact.all()
    assert s.phase == int(ContactPhase.GROUND)
    w = sim.params.total_mass * sim.params.gravity
    assert s.wheel_normal_forces.sum() == pytest.approx(w, rel=0.01)
    assert s.axle_loads.sum() == pytest.approx(w, rel=0.01)


def test_front_wheels_driven_into_the_wall_touch_it() -> None:
    sim = TrussSim(get_scenario("source"))
    sim.reset()
    for _ in range(50):
        sim.step(ActuatorCommandSample(sim.time, np.zeros(21), np.full(4, 1.0)), 0.02)
    s = sim.state()
    assert list(s.wheel_surface) == [W, W, G, G]
    assert s.phase == int(ContactPhase.FRONT_WALL)
    assert s.wheel_normal_forces[:2].min() > 1.0


def test_front_on_top_rear_on_the_ground() -> None:
    sc = get_scenario("projected")
    sim = TrussSim(sc)
    r = sim.params.wheel_radius
    nodes = _pitched(sim, sc.height + r, (sc.wall_x - 0.75, r))
    s = _state_at(sim, nodes, settle=0.5)
    assert list(s.wheel_surface) == [T, T, G, G]
    assert s.phase == int(ContactPhase.FRONT_TOP)


def test_rear_wheels_on_the_wall_front_on_top() -> None:
    sc = get_scenario("enhanced")
    sim = TrussSim(sc)
    r = sim.params.wheel_radius
    nodes = _pitched(sim, sc.height + r, (sc.wall_x - r, r + 0.06))
    s = _state_at(sim, nodes)
    assert list(s.wheel_surface) == [T, T, W, W]
    assert s.phase == int(ContactPhase.REAR_WALL)


def test_all_on_top_and_a_lifted_wheel() -> None:
    sc = get_scenario("source")
    sim = TrussSim(sc)
    r = sim.params.wheel_radius
    p = sim.start_nodes.copy()
    p[:, 0] += 1.2
    p[:, 2] += sc.height
    s = _state_at(sim, p, settle=0.5)
    assert list(s.wheel_surface) == [T, T, T, T]
    assert s.phase == int(ContactPhase.TOP)
    p2 = p.copy()
    p2[:, 2] += 0.05  # everything in the air
    s = _state_at(sim, p2)
    assert list(s.wheel_surface) == [N, N, N, N]
    assert not s.wheel_contact.any()
    assert s.phase == 255
    assert r > 0


def test_surfaces_do_not_flicker_while_pushing_into_the_wall() -> None:
    sim = TrussSim(get_scenario("source"))
    sim.reset()
    flags = []
    for _ in range(150):
        sim.step(ActuatorCommandSample(sim.time, np.zeros(21), np.full(4, 2.0)), 0.02)
        flags.append(sim.state().wheel_contact.copy())
    assert np.array(flags)[20:].all()
