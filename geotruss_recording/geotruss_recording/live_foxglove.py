"""The live view's Foxglove side, ROS-free: a :class:`.live_scene.TrussScene` as a Foxglove
``SceneUpdate``, and the WebSocket server with its channels (``foxglove-sdk``).

Channels (one server per robot, so the names carry no namespace):

- ``/truss_scene`` (``foxglove.SceneUpdate``): entities ``members`` (21 cylinders coloured by
  axial force), ``hubs`` (9 spheres), ``wheels`` (4 discs), ``step`` (a box, once a plan is
  known) and ``phase`` (a text label);
- ``/truss_state`` (JSON, :func:`.live_scene.state_record`): TrussState's plotted fields under
  their TrussState names, so the layout ``docs/foxglove/geotruss_run.json`` plots the live
  channel and a recorded run's ``/truss_state`` topic alike;
- ``/controller_status`` (JSON): the controller's phase, progress, fault and note.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import foxglove
import numpy as np
from foxglove.channels import SceneUpdateChannel
from foxglove.messages import (
    Color,
    CubePrimitive,
    CylinderPrimitive,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    TextPrimitive,
    Timestamp,
    Vector3,
)

from geotruss_core.truss.geometry import WHEEL_RADIUS

from .live_scene import TrussScene, segment_pose
from .markers import NODE_RGBA, STEP_RGBA, WHEEL_WIDTH

Vec = Sequence[float] | np.ndarray  # 3 (or 4) numbers

SCENE_TOPIC = "/truss_scene"
STATE_TOPIC = "/truss_state"
STATUS_TOPIC = "/controller_status"
MEMBER_DIAMETER_M = 0.02  # visual only
HUB_DIAMETER_M = 0.05  # visual only

_NUMBERS = {"type": "array", "items": {"type": ["number", "null"]}}
STATE_SCHEMA: dict[str, Any] = {
    "title": "geotruss.TrussStatePlot",
    "type": "object",
    "properties": {
        "header": {"type": "object"},
        "phase": {"type": "integer"},
        "phase_name": {"type": "string"},
        "forces": _NUMBERS,
        "lengths": _NUMBERS,
        "wheel_normal_forces": _NUMBERS,
        "axle_loads": _NUMBERS,
        "wheel_surface": {"type": "array", "items": {"type": "integer"}},
        "wheel_contact": {"type": "array", "items": {"type": "boolean"}},
    },
}
STATUS_SCHEMA: dict[str, Any] = {
    "title": "geotruss.ControllerStatusPlot",
    "type": "object",
    "properties": {
        "controller": {"type": "string"},
        "contact_phase": {"type": "integer"},
        "plan_phase": {"type": "integer"},
        "progress": {"type": "number"},
        "tracking_error": {"type": "number"},
        "fault_code": {"type": "integer"},
        "fault_text": {"type": "string"},
        "note": {"type": "string"},
    },
}


def _color(c: Sequence[float]) -> Color:
    return Color(r=float(c[0]), g=float(c[1]), b=float(c[2]), a=float(c[3]))


def _vec(v: Vec) -> Vector3:
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _pose(position: Vec, q: Vec = (0.0, 0.0, 0.0, 1.0)) -> Pose:
    return Pose(
        position=_vec(position),
        orientation=Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])),
    )


def timestamp(stamp_s: float) -> Timestamp:
    """A Foxglove timestamp of ``stamp_s`` >= 0 [s]."""
    ns = max(0, round(stamp_s * 1e9))
    return Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def scene_update(scene: TrussScene) -> SceneUpdate:
    """The ``SceneUpdate`` of one scene: entities ``members``, ``hubs``, ``wheels``, ``phase``
    and, with a plan, ``step`` (each replaces its previous version: same id)."""
    ts = timestamp(scene.stamp_s)
    frame = scene.frame_id

    def entity(eid: str, **primitives: Any) -> SceneEntity:
        return SceneEntity(timestamp=ts, frame_id=frame, id=eid, **primitives)

    members = []
    for (a, b), rgba in zip(scene.member_ends, scene.member_rgba, strict=True):
        centre, q, length = segment_pose(a, b)
        members.append(
            CylinderPrimitive(
                pose=_pose(centre, q),
                size=_vec((MEMBER_DIAMETER_M, MEMBER_DIAMETER_M, length)),
                bottom_scale=1.0,
                top_scale=1.0,
                color=_color(rgba),
            )
        )
    hubs = [
        SpherePrimitive(pose=_pose(p), size=_vec((HUB_DIAMETER_M,) * 3), color=_color(NODE_RGBA))
        for p in scene.hubs
    ]
    wheels = []
    for centre, axle, rgba in zip(
        scene.wheel_centres, scene.wheel_axles, scene.wheel_rgba, strict=True
    ):
        half = 0.5 * WHEEL_WIDTH * axle
        c, q, width = segment_pose(centre - half, centre + half)
        d = 2.0 * float(WHEEL_RADIUS)
        wheels.append(
            CylinderPrimitive(
                pose=_pose(c, q),
                size=_vec((d, d, width)),
                bottom_scale=1.0,
                top_scale=1.0,
                color=_color(rgba),
            )
        )
    top = scene.hubs.mean(axis=0)
    label = TextPrimitive(
        pose=_pose((top[0], top[1], float(scene.hubs[:, 2].max()) + 0.15)),
        billboard=True,
        font_size=14.0,
        scale_invariant=True,
        color=_color((1.0, 1.0, 1.0, 1.0)),
        text=f"phase {scene.phase_name}",
    )
    entities = [
        entity("members", cylinders=members),
        entity("hubs", spheres=hubs),
        entity("wheels", cylinders=wheels),
        entity("phase", texts=[label]),
    ]
    if scene.step is not None:
        entities.append(
            entity(
                "step",
                cubes=[
                    CubePrimitive(
                        pose=_pose(scene.step.centre),
                        size=_vec(scene.step.size),
                        color=_color(STEP_RGBA),
                    )
                ],
            )
        )
    return SceneUpdate(entities=entities)


class LiveChannels:
    """The live view's three channels, in ``context`` (None: the global one, which the
    WebSocket server serves; a :class:`foxglove.Context` of its own for an MCAP file)."""

    def __init__(self, context: foxglove.Context | None = None) -> None:
        self.scene = SceneUpdateChannel(SCENE_TOPIC, context=context)
        self.state = foxglove.Channel(STATE_TOPIC, schema=STATE_SCHEMA, context=context)
        self.status = foxglove.Channel(STATUS_TOPIC, schema=STATUS_SCHEMA, context=context)

    def log_scene(self, scene: TrussScene, record: dict[str, Any], log_time_ns: int) -> None:
        self.scene.log(scene_update(scene), log_time=log_time_ns)
        self.state.log(record, log_time=log_time_ns)

    def log_status(self, record: dict[str, Any], log_time_ns: int) -> None:
        self.status.log(record, log_time=log_time_ns)

    def close(self) -> None:
        for ch in (self.scene, self.state, self.status):
            ch.close()


def status_record(msg: Any) -> dict[str, Any]:
    """The plotted fields of a ControllerStatus-like ``msg`` as a JSON-able dict."""
    return {
        "controller": str(msg.controller),
        "contact_phase": int(msg.contact_phase),
        "plan_phase": int(msg.plan_phase),
        "progress": float(msg.progress),
        "tracking_error": float(msg.tracking_error),
        "fault_code": int(msg.fault_code),
        "fault_text": str(msg.fault_text),
        "note": str(msg.note),
    }


class LiveServer(LiveChannels):
    """The Foxglove WebSocket server on ``host:port`` (0: a free port) and the channels."""

    def __init__(self, host: str, port: int, name: str = "geotruss live view") -> None:
        self.server = foxglove.start_server(name=name, host=host, port=port)
        super().__init__()

    @property
    def port(self) -> int:
        """The port the server listens on (the free one chosen for port 0)."""
        return int(self.server.port)

    def stop(self) -> None:
        self.close()
        self.server.stop()
