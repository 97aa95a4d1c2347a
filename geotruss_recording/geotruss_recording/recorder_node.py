"""``geotruss-recorder-node``: records the graph's topics to one rosbag2 bag directory per run
(``metadata.yaml`` plus one MCAP file; :mod:`.bag`).

- Raw subscriptions (``raw=True``): the CDR bytes are written as received, with the receive time
  as log time and the publisher's source timestamp as publish time (as rosbag2 does).
- QoS: reliable, keep-last ``qos_depth``; transient-local for ``transient_local_topics``
  (``/step_plan``, latched); best-effort for ``best_effort_topics`` (``/clock``).
- Every configured topic gets its channel (and ``ros2msg`` schema) when the file is opened, so the
  file lists it even if nothing was published on it.
- ``publish_markers``: the node publishes ``/truss_markers`` (see :mod:`.markers`) from the
  received ``/truss_state`` and writes them to the file directly: one marker array per
  ``1 / marker_rate_hz`` of *state stamp* time (sim time in the sim graph, so a faster-than-real-
  time run still gets 10 markers per simulated second), but never more than
  ``marker_max_wall_hz`` per wall-clock second (a marker array costs ~1 ms to build).
  Unstamped states are decimated on wall-clock time.
- Flushing and logging run on steady-clock timers, so they work under ``use_sim_time`` whether
  or not ``/clock`` is running.
- Metadata records: see :mod:`.run_metadata`.  A ``geotruss.plan`` record per received plan.
- Spun by :func:`geotruss_rclpy.spin_wait.spin`: the subscriptions are waited on directly
  (the executor's per-message cost, 0.1-0.2 ms, at five messages per 20 ms sim period of a
  faster-than-real-time run, competed with the simulation for the CPU); timers, services and
  parameters go through the executor every 50 ms of wall time.
- SIGINT / SIGTERM (:class:`geotruss_rclpy.stop_signals.StopSignals`): the spin ends, the
  messages already delivered are taken (:func:`geotruss_rclpy.spin_wait.drain`), then the
  file is finished (summary, counts metadata, footer) and ``metadata.yaml`` written.  After
  SIGKILL the file is readable up to its last complete chunk (``flush_period_s``) by
  :mod:`.mcap_reader`; ``geotruss-bag-recover RUN`` turns it into a valid bag for every reader.

Parameters: :data:`geotruss_recording.config.SCHEMA`, defaults in
``geotruss_recording/config/recorder.yaml``.
"""

from __future__ import annotations

import importlib
import struct
import sys
import time
from collections.abc import Callable
from typing import Any, cast

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.signals import SignalHandlerOptions

from geotruss_core.param_schema import ParamError
from geotruss_rclpy import spin_wait
from geotruss_rclpy.node_parameters import declare_parameters
from geotruss_rclpy.stop_signals import StopSignals

from . import run_metadata as rmd
from .config import SCHEMA, RecorderConfig, TopicSpec, config_from_values
from .errors import ConfigError, RecordingError
from .markers import build_truss_markers
from .mcap_writer import McapRunWriter, WriterSummary, offered_qos_yaml
from .schema import MessageDefinitions, split_type_name


def import_message_type(type_name: str) -> type:
    """``pkg/msg/Type`` -> the generated Python class; raises :class:`ConfigError`."""
    pkg, name = split_type_name(type_name)
    try:
        module = importlib.import_module(f"{pkg}.msg")
        cls: type = getattr(module, name)
        return cls
    except (ImportError, AttributeError) as err:
        raise ConfigError(
            f"message type {type_name} is not importable ({err}); is {pkg} built and installed?"
        ) from err


def cdr_header_stamp(data: bytes) -> float | None:
    """``header.stamp`` [s] of a CDR message whose first field is a ``std_msgs/Header``."""
    if len(data) < 12 or data[1] not in (0, 1):  # encapsulation: CDR big / little endian
        return None
    sec, nsec = struct.unpack_from(">iI" if data[1] == 0 else "<iI", data, 4)
    return float(sec) + 1e-9 * float(nsec)


def subscription_qos(spec: TopicSpec, depth: int) -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.BEST_EFFORT
        if spec.best_effort
        else ReliabilityPolicy.RELIABLE,
        durability=(
            DurabilityPolicy.TRANSIENT_LOCAL if spec.transient_local else DurabilityPolicy.VOLATILE
        ),
    )


class RecorderNode(Node):
    """Records the configured topics; call :meth:`close` (idempotent) before destroying it."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(SCHEMA.node_name, **kwargs)
        try:
            self._values = declare_parameters(self, SCHEMA)
        except ParamError as err:
            raise ConfigError(str(err)) from err
        self.cfg: RecorderConfig = config_from_values(self._values)
        self._types = {t.topic: import_message_type(t.type_name) for t in self.cfg.topics}
        self.bag_dir, self.path = self.cfg.resolve_bag()
        self.writer = McapRunWriter(
            self.path,
            options=self.cfg.writer,
            definitions=MessageDefinitions(),
            bag_dir=self.bag_dir,
        )
        try:
            self._start()
        except BaseException:  # a start cut short (SIGINT, an error) still leaves a valid bag
            self.writer.close()
            raise

    def _start(self) -> None:
        """Channels, metadata, subscriptions, publisher and timers of the open recording."""
        self._summary: WriterSummary | None = None
        self._plans = 0
        self._plan: Any = None
        self._last_marker_stamp: float | None = None
        self._last_marker_wall = -1e9
        self._marker_errors = 0
        # the bag holds resolved names: a relative topic takes this node's namespace
        self._recorded_name = {
            name: self.resolve_topic_name(name)
            for name in [*(t.topic for t in self.cfg.topics), self.cfg.marker_topic]
        }

        for spec in self.cfg.topics:
            self.writer.add_channel(
                self._recorded_name[spec.topic],
                spec.type_name,
                offered_qos_profiles=offered_qos_yaml(
                    reliable=not spec.best_effort,
                    transient_local=spec.transient_local,
                    depth=1 if spec.transient_local else 10,
                ),
            )
        self.writer.add_metadata(
            rmd.RUN,
            rmd.run_metadata(
                git_dir=self.cfg.git_dir,
                step_height=self.cfg.step_height,
                scenario=self.cfg.scenario,
                run_label=self.cfg.run_label,
                output=self.path,
            ),
        )
        self.writer.add_metadata(rmd.PARAMETERS, rmd.parameters_metadata(self._values))

        self._subs = []
        for spec in self.cfg.recorded_by_subscription:
            self._subs.append(
                self.create_subscription(
                    self._types[spec.topic],
                    spec.topic,
                    cast(Any, self._make_callback(spec.topic)),  # rclpy passes (msg, info)
                    subscription_qos(spec, self.cfg.qos_depth),
                    raw=True,
                )
            )
        self._marker_pub = None
        if self.cfg.publish_markers:
            marker_type = self._types.get(self.cfg.marker_topic) or import_message_type(
                "visualization_msgs/msg/MarkerArray"
            )
            marker_name = self._recorded_name[self.cfg.marker_topic]
            if not self.writer.has_channel(marker_name):
                self.writer.add_channel(marker_name, "visualization_msgs/msg/MarkerArray")
            self._marker_pub = self.create_publisher(marker_type, self.cfg.marker_topic, 10)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        period = min(0.25, self.cfg.writer.flush_period_s / 2.0)
        self.create_timer(period, self._flush_tick, clock=steady)
        if self.cfg.log_period_s > 0.0:
            self.create_timer(self.cfg.log_period_s, self._log_counts, clock=steady)
        self.get_logger().info(
            f"recording {len(self.cfg.topics)} topics to {self.path} "
            f"({self.cfg.writer.compression}, {self.cfg.writer.chunk_size // 1024} KiB chunks, "
            f"flush every {self.cfg.writer.flush_period_s:g} s)"
        )

    # --- callbacks ---------------------------------------------------------------------------
    def _make_callback(self, topic: str) -> Callable[[bytes, Any], None]:
        def callback(data: bytes, info: Any) -> None:
            self._on_message(topic, data, info)

        return callback

    def _on_message(self, topic: str, data: bytes, info: Any) -> None:
        if self.writer.closed:
            return
        now = time.time_ns()
        recv = int(info.get("received_timestamp", 0) or 0) if isinstance(info, dict) else 0
        src = int(info.get("source_timestamp", 0) or 0) if isinstance(info, dict) else 0
        log_time = recv or now
        self.writer.write(self._recorded_name[topic], data, log_time, src or log_time)
        if topic == self.cfg.state_topic:
            self._maybe_publish_markers(data)
        elif topic == self.cfg.plan_topic:
            self._on_plan(data)

    def _on_plan(self, data: bytes) -> None:
        plan_type = self._types.get(self.cfg.plan_topic)
        if plan_type is None:
            return
        try:
            self._plan = deserialize_message(data, plan_type)
            self.writer.add_metadata(rmd.PLAN, rmd.plan_metadata(self._plan, self._plans))
        except Exception as err:  # a malformed plan must not stop the recording
            self.get_logger().warning(f"cannot read the step plan for metadata: {err}")
        self._plans += 1

    def _maybe_publish_markers(self, data: bytes) -> None:
        if self._marker_pub is None:
            return
        wall = time.monotonic()
        if wall - self._last_marker_wall < 1.0 / self.cfg.marker_max_wall_hz:
            return
        stamp = cdr_header_stamp(data)
        if stamp is None or stamp == 0.0:
            stamp = wall
        last = self._last_marker_stamp
        if last is not None and 0.0 <= stamp - last < 1.0 / self.cfg.marker_rate_hz:
            return
        self._last_marker_stamp = stamp
        self._last_marker_wall = wall
        state_type = self._types[self.cfg.state_topic]
        try:
            state = deserialize_message(data, state_type)
            markers = build_truss_markers(state, self._plan)
        except Exception as err:  # keep recording even if a state cannot be drawn
            self._marker_errors += 1
            if self._marker_errors <= 3:
                self.get_logger().warning(f"cannot build truss markers: {err}")
            return
        self._marker_pub.publish(markers)
        now = time.time_ns()
        self.writer.write(
            self._recorded_name[self.cfg.marker_topic], serialize_message(markers), now, now
        )

    def busy_entities(self) -> tuple[list[Any], list[Any]]:
        """For :func:`geotruss_rclpy.spin_wait.spin`: every subscription (the recorded ones
        and, under use_sim_time, /clock), no timer (flush and log run on the executor's pass)."""
        return list(self.subscriptions), []

    def _flush_tick(self) -> None:
        if not self.writer.closed:
            self.writer.maybe_flush()

    def _log_counts(self) -> None:
        counts = self.writer.message_counts
        text = ", ".join(f"{t}={n}" for t, n in counts.items())
        self.get_logger().info(f"recorded {sum(counts.values())} messages: {text}")

    # --- closing -----------------------------------------------------------------------------
    def close(self) -> WriterSummary:
        """Finish the file (counts metadata, summary, footer); idempotent."""
        if self._summary is None:
            counts = self.writer.message_counts
            self._summary = self.writer.close(
                {rmd.COUNTS: rmd.counts_metadata(counts, self.writer.duration_s)}
            )
        return self._summary


def _log_summary(summary: WriterSummary) -> str:
    counts = ", ".join(f"{t}={n}" for t, n in summary.message_counts.items())
    return (
        f"closed {summary.path}: {summary.total_messages} messages ({counts}), "
        f"{summary.bytes_written} bytes, {summary.duration_s:.1f} s"
    )


def main(args: list[str] | None = None) -> int:
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopSignals().install()
    node: RecorderNode | None = None
    code = 0
    try:
        node = RecorderNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        spin_wait.spin_then_drain(node, executor, node.busy_entities, stop)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RecordingError as err:
        print(f"geotruss-recorder-node: error: {err}", file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            try:
                summary = node.close()
                print(f"geotruss-recorder-node: {_log_summary(summary)}", file=sys.stderr)
            except RecordingError as err:
                print(f"geotruss-recorder-node: error closing: {err}", file=sys.stderr)
                code = 1
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
