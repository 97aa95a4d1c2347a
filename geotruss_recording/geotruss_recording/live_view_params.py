"""Parameters of the live view (``geotruss-live-view-node``, node name ``live_view``): the
schema, shared with the launcher.  ROS-free; defaults in
``geotruss_recording/config/live_view.yaml``."""

from __future__ import annotations

from geotruss_core.param_schema import Param, Schema

from .live_scene import DEFAULT_FORCE_SCALE_N

NODE_NAME = "live_view"

SCHEMA = Schema(
    NODE_NAME,
    {
        "host": Param(
            str,
            "127.0.0.1",
            description="address the Foxglove WebSocket server binds to (0.0.0.0: every interface)",
        ),
        "port": Param(
            int,
            8765,
            min=0,
            max=65535,
            description="port of the WebSocket server (0: any free port, printed at start)",
        ),
        "state_topic": Param(str, "truss_state", description="truss state topic (relative)"),
        "plan_topic": Param(str, "step_plan", description="step plan topic (the step's box)"),
        "status_topic": Param(
            str, "controller_status", description="controller status topic (plan phase, progress)"
        ),
        "max_rate_hz": Param(
            float,
            25.0,
            min=0.0,
            max=200.0,
            min_open=True,
            unit="Hz",
            description="cap on scene and state messages per wall-clock second",
        ),
        "force_scale_n": Param(
            float,
            DEFAULT_FORCE_SCALE_N,
            min=0.0,
            min_open=True,
            unit="N",
            description="member force drawn fully red (tension) or blue (compression)",
        ),
    },
)
