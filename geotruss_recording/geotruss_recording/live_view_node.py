"""``geotruss-live-view-node``: serves the running graph to Foxglove over a WebSocket.

Subscribes (relative names, so a namespace applies) to ``truss_state``, ``step_plan``
(transient-local, as the planner latches it) and ``controller_status``, and logs them to the
channels of :mod:`.live_foxglove` (the 3D scene ``/truss_scene``, ``/truss_state`` and
``/controller_status`` as JSON).  At most ``max_rate_hz`` scenes per wall-clock second (a
faster-than-real-time sim publishes hundreds of states per second; a scene costs ~1 ms);
statuses likewise.  Log times are the messages' header stamps (sim time in the sim graph), or
the wall clock for unstamped ones.

Prints ``live view: ws://HOST:PORT`` once the server listens (port 0 picks a free port).
In Foxglove: *Open connection* -> *Foxglove WebSocket* -> that URL, then
*Layout* -> *Import from file* -> ``docs/foxglove/geotruss_run.json``.

Parameters: :data:`geotruss_recording.live_view_params.SCHEMA`, defaults in
``geotruss_recording/config/live_view.yaml``.
"""

from __future__ import annotations

import sys
import time
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from geotruss_msgs.msg import ControllerStatus, StepPlan, TrussState
from geotruss_rclpy.node_parameters import declare_parameters

from .live_foxglove import LiveServer, status_record
from .live_scene import build_scene, state_record
from .live_view_params import SCHEMA

LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


def _stamp_ns(msg: Any) -> int:
    s = msg.header.stamp
    ns = int(s.sec) * 1_000_000_000 + int(s.nanosec)
    return ns if ns > 0 else time.time_ns()


class LiveViewNode(Node):
    """The live view; call :meth:`close` before destroying it."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(SCHEMA.node_name, **kwargs)
        self._values = declare_parameters(self, SCHEMA)
        self._period_s = 1.0 / float(self._values["max_rate_hz"])
        self._force_scale = float(self._values["force_scale_n"])
        self._plan: Any = None
        self._last_scene = -1e9
        self._last_status = -1e9
        self._errors = 0
        self.scenes = 0
        ns = self.get_namespace()
        self.live = LiveServer(
            self._values["host"],
            int(self._values["port"]),
            name=f"geotruss live view {ns}",
        )
        self.create_subscription(TrussState, self._values["state_topic"], self._on_state, 10)
        self.create_subscription(StepPlan, self._values["plan_topic"], self._on_plan, LATCHED)
        self.create_subscription(
            ControllerStatus, self._values["status_topic"], self._on_status, 10
        )
        url = f"ws://{self._values['host']}:{self.live.port}"
        self.get_logger().info(
            f"live view: {url} (state {self.resolve_topic_name(self._values['state_topic'])})"
        )
        print(f"live view: {url}", flush=True)

    def _on_plan(self, msg: Any) -> None:
        self._plan = msg

    def _on_state(self, msg: Any) -> None:
        wall = time.monotonic()
        if wall - self._last_scene < self._period_s:
            return
        self._last_scene = wall
        try:
            scene = build_scene(msg, self._plan, force_scale_n=self._force_scale)
            record = state_record(msg)
        except (ValueError, TypeError) as err:  # a malformed state must not stop the view
            self._errors += 1
            if self._errors <= 3:
                self.get_logger().warning(f"cannot draw the truss state: {err}")
            return
        self.live.log_scene(scene, record, _stamp_ns(msg))
        self.scenes += 1

    def _on_status(self, msg: Any) -> None:
        wall = time.monotonic()
        if wall - self._last_status < self._period_s:
            return
        self._last_status = wall
        self.live.log_status(status_record(msg), _stamp_ns(msg))

    def close(self) -> None:
        self.live.stop()


def main(args: list[str] | None = None) -> int:
    rclpy.init(args=args)
    node: LiveViewNode | None = None
    code = 0
    try:
        node = LiveViewNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as err:  # noqa: BLE001 - bad parameters, a port in use: say so, exit 2
        print(f"geotruss-live-view-node: error: {err}", file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
