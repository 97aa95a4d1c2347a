"""The live view's picture of one truss state, ROS-free (the node, :mod:`.live_view_node`, turns
it into Foxglove messages).

:func:`build_scene` takes any object with the ``geotruss_msgs/TrussState`` attributes (an rclpy
message, an ``mcap_ros2`` decoded one) and optionally a ``StepPlan`` one, and returns a
:class:`TrussScene`, in the state's world frame [m]:

- members: 21 segments between their node centres, coloured by axial force: grey at 0 N, red
  towards ``+force_scale_n`` (tension), blue towards ``-force_scale_n`` (compression),
  saturated beyond (the 54 N actuator thrust limit by default, ``geotruss_core`` ``TrussParams``);
- hubs: the 9 node centres;
- wheels: 4 discs (radius ``WHEEL_RADIUS``) on the wheel nodes, axle along the wheel's bottom
  member, coloured by the surface they touch (as :mod:`.markers`);
- step: a box of the plan's ``target_height`` whose wall is at its ``step_distance``;
- the phase, wheel normal forces, axle loads and member forces, for the plots
  (:func:`state_record`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    MEMBERS,
    N_MEMBERS,
    N_NODES,
    N_WHEELS,
    WHEEL_AXLE_MEMBER,
    WHEEL_NODES,
)

from .markers import (
    CONTRACT_RGBA,
    EXTEND_RGBA,
    NEUTRAL_RGBA,
    PHASE_NAMES,
    STEP_DEPTH,
    STEP_WIDTH,
    SURFACE_RGBA,
    z_to_direction_quaternion,
)

F = NDArray[np.float64]
DEFAULT_FORCE_SCALE_N = float(DEFAULT_PARAMS.member_force_max)
TENSION_RGBA = EXTEND_RGBA
COMPRESSION_RGBA = CONTRACT_RGBA


@dataclass(frozen=True)
class StepBox:
    """The step as a box: centre (3,) [m] and size (3,) [m] along world x, y, z."""

    centre: F
    size: F


@dataclass(frozen=True)
class TrussScene:
    """One truss state as 3D primitives, world frame ``frame_id`` [m].

    ``member_ends`` (21, 2, 3) node centres of each member's ends; ``member_rgba`` (21, 4);
    ``member_forces`` (21,) [N], + tension; ``hubs`` (9, 3); ``wheel_centres`` (4, 3);
    ``wheel_axles`` (4, 3) unit axle directions; ``wheel_rgba`` (4, 4); ``step`` the step box
    (None without a plan); ``stamp_s`` the state's header stamp [s].
    """

    stamp_s: float
    frame_id: str
    member_ends: F
    member_rgba: F
    member_forces: F
    hubs: F
    wheel_centres: F
    wheel_axles: F
    wheel_rgba: F
    step: StepBox | None
    phase: int
    phase_name: str

    @property
    def member_lengths(self) -> F:
        """Centre-to-centre member lengths (21,) [m]."""
        return np.asarray(
            np.linalg.norm(self.member_ends[:, 1] - self.member_ends[:, 0], axis=1), dtype=float
        )


def force_rgba(forces: ArrayLike, scale_n: float) -> F:
    """RGBA (n, 4) for axial forces [N]: grey at 0, red at ``+scale_n`` (tension), blue at
    ``-scale_n`` (compression), saturated beyond; a non-finite force is grey."""
    if not scale_n > 0.0:
        raise ValueError(f"force colour scale must be > 0 N, got {scale_n}")
    f = np.asarray(forces, dtype=np.float64).reshape(-1)
    s = np.clip(np.nan_to_num(f / scale_n, nan=0.0, posinf=1.0, neginf=-1.0), -1.0, 1.0)[:, None]
    grey, red, blue = (np.asarray(c) for c in (NEUTRAL_RGBA, TENSION_RGBA, COMPRESSION_RGBA))
    return np.where(s < 0.0, grey + (-s) * (blue - grey), grey + s * (red - grey))


def _stamp_s(header: Any) -> float:
    stamp = getattr(header, "stamp", None)
    if stamp is None:
        return 0.0
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def _array(values: Any, n: int, what: str) -> F:
    a = np.asarray(list(values), dtype=np.float64).reshape(-1)
    if a.size != n:
        raise ValueError(f"truss state must carry {n} {what}, got {a.size}")
    return a


def node_points(state: Any) -> F:
    """The 9 node centres (9, 3) [m] of a TrussState-like object; raises ValueError."""
    p = np.array([[n.x, n.y, n.z] for n in state.nodes], dtype=np.float64)
    if p.shape != (N_NODES, 3):
        raise ValueError(f"truss state must carry {N_NODES} nodes, got {len(state.nodes)}")
    if not np.all(np.isfinite(p)):
        raise ValueError("truss state has non-finite node positions")
    return p


def step_box(plan: Any | None) -> StepBox | None:
    """The step of a StepPlan-like object (None without a plan or with height <= 0)."""
    if plan is None:
        return None
    height = float(getattr(plan, "target_height", 0.0))
    wall_x = float(getattr(plan, "step_distance", 0.0))
    if not (height > 0.0 and math.isfinite(height) and math.isfinite(wall_x)):
        return None
    return StepBox(
        centre=np.array([wall_x + 0.5 * STEP_DEPTH, 0.0, 0.5 * height]),
        size=np.array([STEP_DEPTH, STEP_WIDTH, height]),
    )


def build_scene(
    state: Any, plan: Any | None = None, *, force_scale_n: float = DEFAULT_FORCE_SCALE_N
) -> TrussScene:
    """:class:`TrussScene` of one TrussState-like ``state`` (see the module docstring)."""
    p = node_points(state)
    forces = _array(state.forces, N_MEMBERS, "member forces")
    ends = np.stack([p[MEMBERS[:, 0]], p[MEMBERS[:, 1]]], axis=1)
    axles = np.empty((N_WHEELS, 3))
    for w in range(N_WHEELS):
        a, b = MEMBERS[WHEEL_AXLE_MEMBER[w]]
        d = p[b] - p[a]
        axles[w] = d / max(float(np.linalg.norm(d)), 1e-12)
    surfaces = list(getattr(state, "wheel_surface", [0] * N_WHEELS))
    wheel_rgba = np.array(
        [
            SURFACE_RGBA.get(int(surfaces[w]) if w < len(surfaces) else 0, SURFACE_RGBA[0])
            for w in range(N_WHEELS)
        ]
    )
    phase = int(getattr(state, "phase", 255))
    return TrussScene(
        stamp_s=_stamp_s(getattr(state, "header", None)),
        frame_id=str(getattr(getattr(state, "header", None), "frame_id", "") or "world"),
        member_ends=ends,
        member_rgba=force_rgba(forces, force_scale_n),
        member_forces=forces,
        hubs=p,
        wheel_centres=p[list(WHEEL_NODES)],
        wheel_axles=axles,
        wheel_rgba=wheel_rgba,
        step=step_box(plan),
        phase=phase,
        phase_name=PHASE_NAMES.get(phase, "UNKNOWN"),
    )


def segment_pose(a: Sequence[float], b: Sequence[float]) -> tuple[F, tuple[float, ...], float]:
    """Centre (3,), orientation quaternion (x, y, z, w) taking +z along ``a -> b``, and the
    length [m] of a cylinder drawn from ``a`` to ``b``."""
    pa, pb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return 0.5 * (pa + pb), z_to_direction_quaternion(pb - pa), float(np.linalg.norm(pb - pa))


def state_record(state: Any) -> dict[str, Any]:
    """The plotted fields of one TrussState-like ``state`` as a JSON-able dict, under the
    TrussState field names (so that one Foxglove layout plots the live view's ``/truss_state``
    channel and a recorded run's ``/truss_state`` topic alike)."""
    phase = int(getattr(state, "phase", 255))
    return {
        "header": {
            "stamp": {
                "sec": int(state.header.stamp.sec),
                "nanosec": int(state.header.stamp.nanosec),
            },
            "frame_id": str(state.header.frame_id),
        },
        "phase": phase,
        "phase_name": PHASE_NAMES.get(phase, "UNKNOWN"),
        "forces": _finite_list(_array(state.forces, N_MEMBERS, "member forces")),
        "lengths": _finite_list(_array(state.lengths, N_MEMBERS, "member lengths")),
        "wheel_normal_forces": _finite_list(
            _array(state.wheel_normal_forces, N_WHEELS, "wheel normal forces")
        ),
        "axle_loads": _finite_list(_array(state.axle_loads, 2, "axle loads")),
        "wheel_surface": [int(s) for s in state.wheel_surface],
        "wheel_contact": [bool(c) for c in state.wheel_contact],
    }


def _finite_list(a: F) -> list[float | None]:
    """JSON has no NaN: a non-finite value is null (a gap in a plot)."""
    return [float(x) if math.isfinite(x) else None for x in a]
