"""The squaring knots turn a yawed robot square to the wall by motions its wheels can roll."""

from __future__ import annotations

import math

import numpy as np
import pytest

from geotruss_control.squaring import squaring_knots, wheel_yaw
from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    FL,
    FR,
    MEMBERS,
    RL,
    RR,
    WHEEL_NODES,
    nominal_nodes,
)


def _yawed(nodes: np.ndarray, yaw_deg: float, shift: tuple[float, float]) -> np.ndarray:
    p = np.array(nodes, dtype=float)
    c = p[list(WHEEL_NODES)].mean(axis=0)
    a = math.radians(yaw_deg)
    rz = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    p[:, :2] = (p[:, :2] - c[:2]) @ rz.T + c[:2]
    p[:, 0] += shift[0]
    p[:, 1] += shift[1]
    return p


def _lengths(p: np.ndarray) -> np.ndarray:
    return np.linalg.norm(p[MEMBERS[:, 0]] - p[MEMBERS[:, 1]], axis=1)


def _rigid_yaw_centre(a: np.ndarray, b: np.ndarray) -> tuple[float, np.ndarray]:
    """(yaw, fixed point (2,)) of the planar rigid motion taking nodes a onto nodes b."""
    ca, cb = a[:, :2].mean(axis=0), b[:, :2].mean(axis=0)
    h = (a[:, :2] - ca).T @ (b[:, :2] - cb)
    yaw = math.atan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1])
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, -s], [s, c]])
    t = b[0, :2] - rot @ a[0, :2]
    return yaw, np.linalg.solve(np.eye(2) - rot, t)


def _on_line(x: np.ndarray, p: np.ndarray, q: np.ndarray) -> float:
    d = (q - p) / np.linalg.norm(q - p)
    r = x - p
    return abs(r[0] * d[1] - r[1] * d[0])


@pytest.mark.parametrize("yaw_deg", [3.0, -3.0, 5.0])
def test_squaring_knots_end_square_and_every_wheel_moves_along_its_rolling_direction(
    yaw_deg: float,
) -> None:
    start = nominal_nodes(DEFAULT_PARAMS)
    measured = _yawed(start, yaw_deg, (-0.02, 0.02))
    knots = squaring_knots(start, measured, yaw_threshold=math.radians(0.5))
    assert [k.name for k in knots][-3:] == ["steer", "arc", "unsteer"]
    last = knots[-1]
    # square to the wall, in the start morphology, every knot inside the stroke
    assert abs(wheel_yaw(last.nodes, start)) < 1e-9
    assert np.allclose(last.lengths, _lengths(start), atol=1e-9)
    for k in knots:
        assert np.all(k.lengths >= DEFAULT_PARAMS.length_min)
        assert np.all(k.lengths <= DEFAULT_PARAMS.length_max)
    prev = measured
    for k in knots:
        p = k.nodes
        moved = [w for w in WHEEL_NODES if np.linalg.norm(p[w] - prev[w]) > 1e-9]
        if k.name == "back-up":  # straight along the heading: perpendicular to both axles
            d = (p - prev)[FL, :2]
            for i, j in ((FL, FR), (RL, RR)):
                a = prev[i, :2] - prev[j, :2]
                assert abs(d @ a) / np.linalg.norm(a) < 1e-9
        elif k.name in ("steer", "unsteer"):
            # one axle triangle turns about its axle midpoint: its wheels move perpendicular
            # to their axle, the other axle stands still
            assert len(moved) == 2
            i, j = moved
            _, centre = _rigid_yaw_centre(prev[[i, j]], p[[i, j]])
            assert np.allclose(centre, 0.5 * (prev[i, :2] + prev[j, :2]), atol=1e-9)
            assert np.allclose(_lengths(p)[0], _lengths(prev)[0]) and np.allclose(
                _lengths(p)[6], _lengths(prev)[6]
            )
        else:  # the arc: members held, a rotation about a point on both axle lines
            assert np.allclose(k.lengths, _lengths(prev), atol=1e-9)
            yaw, centre = _rigid_yaw_centre(prev, p)
            assert yaw == pytest.approx(-math.radians(yaw_deg), abs=1e-9)
            assert _on_line(centre, prev[FL, :2], prev[FR, :2]) < 1e-6
            assert _on_line(centre, prev[RL, :2], prev[RR, :2]) < 1e-6
            # backwards: away from the wall ahead
            assert p[list(WHEEL_NODES), 0].mean() < prev[list(WHEEL_NODES), 0].mean()
        prev = p


def test_no_squaring_within_the_threshold() -> None:
    start = nominal_nodes(DEFAULT_PARAMS)
    measured = _yawed(start, 0.3, (0.01, -0.02))
    assert squaring_knots(start, measured, yaw_threshold=math.radians(0.5)) == []
