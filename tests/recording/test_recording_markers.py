"""MarkerArray of the truss: members coloured by signed length change, wheels, nodes, step."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from geotruss_core.truss.geometry import MEMBERS, WHEEL_RADIUS, nominal_nodes
from geotruss_recording.markers import (
    CONTRACT_RGBA,
    EXTEND_RGBA,
    NEUTRAL_RGBA,
    build_truss_markers,
    length_change_rgba,
    nominal_lengths,
    z_to_direction_quaternion,
)

pytest.importorskip("visualization_msgs.msg")


def _state(lengths: np.ndarray, surfaces: list[int] | None = None) -> SimpleNamespace:
    p = nominal_nodes()
    stamp = SimpleNamespace(sec=12, nanosec=500)
    return SimpleNamespace(
        header=SimpleNamespace(stamp=stamp, frame_id=""),
        nodes=[SimpleNamespace(x=x, y=y, z=z) for x, y, z in p],
        lengths=list(lengths),
        wheel_surface=surfaces or [1, 1, 3, 3],
        phase=2,
    )


def test_colour_scale() -> None:
    c = length_change_rgba([-1.0, -0.025, 0.0, 0.025, 1.0], 0.05)
    assert np.allclose(c[0], CONTRACT_RGBA) and np.allclose(c[-1], EXTEND_RGBA)
    assert np.allclose(c[2], NEUTRAL_RGBA)
    assert c[1][2] > c[1][0] and c[3][0] > c[3][2]  # half blue, half red


@pytest.mark.parametrize("d", [(0, 0, 1), (1, 0, 0), (0, 1, 1), (0, 0, -1), (0.3, -0.2, 0.1)])
def test_quaternion_maps_z_to_direction(d: tuple[float, float, float]) -> None:
    x, y, z, w = z_to_direction_quaternion(d)
    q = np.array([w, x, y, z])
    assert np.linalg.norm(q) == pytest.approx(1.0)
    # rotate e_z by q
    vz = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])
    assert vz == pytest.approx(np.asarray(d) / np.linalg.norm(d), abs=1e-9)


def test_markers_from_state_and_plan() -> None:
    from visualization_msgs.msg import Marker, MarkerArray

    ref = nominal_lengths()
    lengths = ref.copy()
    lengths[0] -= 0.05  # contracted -> blue
    lengths[1] += 0.05  # extended -> red
    plan = SimpleNamespace(
        target_height=0.1, step_distance=0.9, nominal=SimpleNamespace(lengths=list(ref))
    )
    arr = build_truss_markers(_state(lengths), plan)
    assert isinstance(arr, MarkerArray)
    by_ns = {}
    for m in arr.markers:
        by_ns.setdefault(m.ns, []).append(m)
        assert m.header.frame_id == "world" and m.header.stamp.sec == 12
    members = by_ns["members"][0]
    assert members.type == Marker.LINE_LIST and len(members.points) == 2 * len(MEMBERS)
    assert members.colors[0].b > 0.9 and members.colors[2].r > 0.9
    assert members.colors[4].r == pytest.approx(NEUTRAL_RGBA[0])
    assert len(by_ns["nodes"][0].points) == 9
    wheels = by_ns["wheels"]
    assert len(wheels) == 4 and all(w.scale.x == pytest.approx(2 * WHEEL_RADIUS) for w in wheels)
    assert wheels[0].color.g < 0.5 < wheels[2].color.g  # ground grey, top green
    step = by_ns["step"][0]
    assert step.type == Marker.CUBE and step.scale.z == pytest.approx(0.1)
    assert step.pose.position.x - step.scale.x / 2 == pytest.approx(0.9)
    assert "FRONT_TOP" in by_ns["label"][0].text


def test_cylinder_members_and_no_plan() -> None:
    from visualization_msgs.msg import Marker

    arr = build_truss_markers(_state(nominal_lengths()), None, member_style="cylinder")
    cyl = [m for m in arr.markers if m.ns == "members"]
    assert len(cyl) == 21 and all(m.type == Marker.CYLINDER for m in cyl)
    p = nominal_nodes()
    a, b = MEMBERS[5]
    assert cyl[5].scale.z == pytest.approx(np.linalg.norm(p[a] - p[b]))
    assert not [m for m in arr.markers if m.ns == "step"]
    with pytest.raises(ValueError):
        build_truss_markers(_state(nominal_lengths()[:20]), None)
