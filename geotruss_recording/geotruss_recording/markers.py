"""``visualization_msgs/MarkerArray`` of the truss, for Foxglove / RViz and for the recording.

:func:`build_truss_markers` turns a ``geotruss_msgs/TrussState`` (and optionally the active
``StepPlan``) into markers, in the state's frame (``world`` when empty):

- ``members``: one ``LINE_LIST`` (or 21 ``CYLINDER`` markers with ``member_style="cylinder"``),
  coloured by the signed length change against a reference, as the paper's primitive figures:
  blue = contracted, red = extended, light grey = unchanged; saturated at ``color_scale_m``.
  Reference, in order: ``reference_lengths`` (e.g. the previous configuration), the plan's
  nominal morphology, the model's nominal morphology.
- ``nodes``: one ``SPHERE_LIST`` of the 9 node centres;
- ``wheels``: 4 ``CYLINDER`` markers (radius 0.0925 m) on the wheel nodes, axle along their
  bottom member, coloured by the surface they touch (grey ground, orange wall, green top,
  dark none);
- ``step``: a ``CUBE`` of height ``plan.target_height`` whose wall is at ``plan.step_distance``;
- ``label``: the contact phase as text above the truss.

The message objects are any with the ``TrussState`` / ``StepPlan`` attributes (rclpy messages,
``mcap_ros2`` decoded messages ...).  The colour and orientation maths are ROS-free functions.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from geotruss_core.truss.geometry import (
    MEMBERS,
    N_MEMBERS,
    N_NODES,
    WHEEL_AXLE_MEMBER,
    WHEEL_NODES,
    WHEEL_RADIUS,
    nominal_nodes,
)

PHASE_NAMES = {
    0: "GROUND",
    1: "FRONT_WALL",
    2: "FRONT_TOP",
    3: "REAR_WALL",
    4: "TOP",
    255: "UNKNOWN",
}
SURFACE_RGBA = {
    0: (0.15, 0.15, 0.15, 1.0),  # none
    1: (0.45, 0.45, 0.45, 1.0),  # ground
    2: (0.95, 0.55, 0.10, 1.0),  # wall
    3: (0.10, 0.75, 0.25, 1.0),  # top
}
NEUTRAL_RGBA = (0.85, 0.85, 0.85, 1.0)
CONTRACT_RGBA = (0.10, 0.30, 0.95, 1.0)
EXTEND_RGBA = (0.95, 0.15, 0.10, 1.0)
NODE_RGBA = (0.20, 0.20, 0.25, 1.0)
STEP_RGBA = (0.70, 0.60, 0.45, 0.85)
WHEEL_WIDTH = 0.04  # m, visual only
STEP_DEPTH = 1.5  # m, how far the step top extends beyond the wall (visual only)
STEP_WIDTH = 2.0  # m


def nominal_lengths() -> NDArray[np.float64]:
    """Member lengths of the model's nominal morphology, shape (21,) [m]."""
    p = nominal_nodes()
    return np.linalg.norm(p[MEMBERS[:, 0]] - p[MEMBERS[:, 1]], axis=1)


def length_change_rgba(delta: ArrayLike, scale: float) -> NDArray[np.float64]:
    """RGBA (n, 4) for signed length changes: grey at 0, blue at -scale, red at +scale."""
    d = np.asarray(delta, dtype=np.float64).reshape(-1)
    s = np.clip(np.nan_to_num(d / max(scale, 1e-9)), -1.0, 1.0)[:, None]
    neutral, blue, red = (np.asarray(c) for c in (NEUTRAL_RGBA, CONTRACT_RGBA, EXTEND_RGBA))
    return np.where(s < 0.0, neutral + (-s) * (blue - neutral), neutral + s * (red - neutral))


def z_to_direction_quaternion(direction: ArrayLike) -> tuple[float, float, float, float]:
    """Unit quaternion ``(x, y, z, w)`` rotating +z onto ``direction`` (shortest arc)."""
    v = np.asarray(direction, dtype=np.float64)
    n = float(np.linalg.norm(v))
    if n < 1e-12:
        return (0.0, 0.0, 0.0, 1.0)
    v = v / n
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, v))
    if c < -1.0 + 1e-9:
        return (1.0, 0.0, 0.0, 0.0)  # 180 deg about x
    axis = np.cross(z, v)
    w = 1.0 + c
    q = np.array([axis[0], axis[1], axis[2], w])
    q /= np.linalg.norm(q)
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def _points(nodes_field: Sequence[Any]) -> NDArray[np.float64]:
    p = np.array([[n.x, n.y, n.z] for n in nodes_field], dtype=np.float64)
    if p.shape != (N_NODES, 3):
        raise ValueError(f"truss state must carry {N_NODES} nodes, got {len(nodes_field)}")
    return p


def _plan_reference(plan: Any) -> NDArray[np.float64] | None:
    try:
        ref = np.asarray(plan.nominal.lengths, dtype=np.float64).reshape(-1)
    except (AttributeError, TypeError, ValueError):
        return None
    if ref.size != N_MEMBERS or not np.all(np.isfinite(ref)) or not np.any(ref > 0.0):
        return None
    return ref


def build_truss_markers(
    state_msg: Any,
    plan_msg: Any | None = None,
    stamp: Any | None = None,
    *,
    reference_lengths: ArrayLike | None = None,
    frame_id: str | None = None,
    member_style: str = "line_list",
    color_scale_m: float = 0.05,
    member_width_m: float = 0.015,
    node_diameter_m: float = 0.04,
) -> Any:
    """``MarkerArray`` for one truss state (see the module docstring).

    ``stamp`` (a ``builtin_interfaces/Time``) defaults to the state's header stamp.
    """
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import Point
    from std_msgs.msg import ColorRGBA
    from visualization_msgs.msg import Marker, MarkerArray

    if member_style not in ("line_list", "cylinder"):
        raise ValueError(f"member_style must be 'line_list' or 'cylinder', got {member_style!r}")
    p = _points(state_msg.nodes)
    lengths = np.asarray(state_msg.lengths, dtype=np.float64).reshape(-1)
    if lengths.size != N_MEMBERS:
        raise ValueError(f"truss state must carry {N_MEMBERS} lengths, got {lengths.size}")
    if reference_lengths is not None:
        ref = np.asarray(reference_lengths, dtype=np.float64).reshape(N_MEMBERS)
    else:
        plan_ref = _plan_reference(plan_msg) if plan_msg is not None else None
        ref = plan_ref if plan_ref is not None else nominal_lengths()
    colors = length_change_rgba(lengths - ref, color_scale_m)

    header_stamp = stamp if stamp is not None else getattr(state_msg.header, "stamp", None)
    if header_stamp is None or not hasattr(header_stamp, "sec"):
        header_stamp = Time()
    elif not isinstance(header_stamp, Time):
        header_stamp = Time(sec=int(header_stamp.sec), nanosec=int(header_stamp.nanosec))
    frame = frame_id or getattr(state_msg.header, "frame_id", "") or "world"

    def marker(ns: str, mid: int, mtype: int) -> Any:
        m = Marker()
        m.header.stamp = header_stamp
        m.header.frame_id = frame
        m.ns = ns
        m.id = mid
        m.type = mtype
        m.action = Marker.ADD
        m.pose.orientation.w = 1.0
        m.frame_locked = False
        return m

    def rgba(c: Sequence[float]) -> Any:
        return ColorRGBA(r=float(c[0]), g=float(c[1]), b=float(c[2]), a=float(c[3]))

    def point(v: Sequence[float]) -> Any:
        return Point(x=float(v[0]), y=float(v[1]), z=float(v[2]))

    out = MarkerArray()
    if member_style == "line_list":
        m = marker("members", 0, Marker.LINE_LIST)
        m.scale.x = member_width_m
        m.color = rgba(NEUTRAL_RGBA)
        for j, (a, b) in enumerate(MEMBERS):
            m.points.extend([point(p[a]), point(p[b])])
            m.colors.extend([rgba(colors[j]), rgba(colors[j])])
        out.markers.append(m)
    else:
        for j, (a, b) in enumerate(MEMBERS):
            m = marker("members", j, Marker.CYLINDER)
            mid = 0.5 * (p[a] + p[b])
            m.pose.position = point(mid)
            qx, qy, qz, qw = z_to_direction_quaternion(p[b] - p[a])
            m.pose.orientation.x, m.pose.orientation.y = qx, qy
            m.pose.orientation.z, m.pose.orientation.w = qz, qw
            m.scale.x = m.scale.y = member_width_m
            m.scale.z = float(np.linalg.norm(p[b] - p[a]))
            m.color = rgba(colors[j])
            out.markers.append(m)

    m = marker("nodes", 0, Marker.SPHERE_LIST)
    m.scale.x = m.scale.y = m.scale.z = node_diameter_m
    m.color = rgba(NODE_RGBA)
    m.points.extend(point(v) for v in p)
    out.markers.append(m)

    surfaces = list(getattr(state_msg, "wheel_surface", [1] * 4))
    for w, node in enumerate(WHEEL_NODES):
        m = marker("wheels", w, Marker.CYLINDER)
        a, b = MEMBERS[WHEEL_AXLE_MEMBER[w]]
        m.pose.position = point(p[node])
        qx, qy, qz, qw = z_to_direction_quaternion(p[b] - p[a])
        m.pose.orientation.x, m.pose.orientation.y = qx, qy
        m.pose.orientation.z, m.pose.orientation.w = qz, qw
        m.scale.x = m.scale.y = 2.0 * WHEEL_RADIUS
        m.scale.z = WHEEL_WIDTH
        surface = int(surfaces[w]) if w < len(surfaces) else 0
        m.color = rgba(SURFACE_RGBA.get(surface, SURFACE_RGBA[0]))
        out.markers.append(m)

    if plan_msg is not None:
        height = float(getattr(plan_msg, "target_height", 0.0))
        wall_x = float(getattr(plan_msg, "step_distance", 0.0))
        if height > 0.0 and np.isfinite(height) and np.isfinite(wall_x):
            m = marker("step", 0, Marker.CUBE)
            m.pose.position = point((wall_x + 0.5 * STEP_DEPTH, 0.0, 0.5 * height))
            m.scale.x, m.scale.y, m.scale.z = STEP_DEPTH, STEP_WIDTH, height
            m.color = rgba(STEP_RGBA)
            out.markers.append(m)

    m = marker("label", 0, Marker.TEXT_VIEW_FACING)
    top = p.mean(axis=0)
    m.pose.position = point((top[0], top[1], float(p[:, 2].max()) + 0.15))
    m.scale.z = 0.06
    m.color = rgba((1.0, 1.0, 1.0, 1.0))
    m.text = f"phase {PHASE_NAMES.get(int(getattr(state_msg, 'phase', 255)), '?')}"
    out.markers.append(m)
    return out
