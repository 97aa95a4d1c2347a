"""Recorder parameters: the schema (shared with the launcher) and the validated configuration.

ROS-free.  ``geotruss_recording/config/recorder.yaml`` holds the defaults for the graphs.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from geotruss_core.param_schema import Param, ParamError, Schema

from .bag import bag_paths
from .errors import ConfigError, McapFileError, SchemaError
from .mcap_writer import WriterOptions
from .schema import normalize_type_name

NODE_NAME = "recorder"

#: the standard topics of geotruss-state-publisher, recorded in every run (sim, HIL, robot);
#: /tf and /tf_static are absolute by tf2 convention; /tf_static is transient-local (latched),
#: and has no publisher until a fixed frame exists
STANDARD_TOPICS: tuple[str, ...] = (
    "joint_states:sensor_msgs/msg/JointState",
    "/tf:tf2_msgs/msg/TFMessage",
    "/tf_static:tf2_msgs/msg/TFMessage",
)
STANDARD_TRANSIENT_LOCAL: tuple[str, ...] = ("/tf_static",)

DEFAULT_TOPICS: tuple[str, ...] = (
    "truss_state:geotruss_msgs/msg/TrussState",
    "actuator_command:geotruss_msgs/msg/ActuatorCommand",
    "controller_status:geotruss_msgs/msg/ControllerStatus",
    "step_plan:geotruss_msgs/msg/StepPlan",
    "/clock:rosgraph_msgs/msg/Clock",
    "truss_markers:visualization_msgs/msg/MarkerArray",
    "diagnostics:diagnostic_msgs/msg/DiagnosticArray",
    "/rosout:rcl_interfaces/msg/Log",
) + STANDARD_TOPICS

SCHEMA = Schema(
    NODE_NAME,
    {
        "output": Param(
            str,
            "runs",
            description=(
                "directory (each run is a rosbag2 bag directory run_<UTC stamp>/ inside it) or a "
                "full *.mcap path (its folder is the bag directory)"
            ),
        ),
        "topics": Param(
            "str[]",
            list(DEFAULT_TOPICS),
            description=(
                "recorded topics as 'topic:package/msg/Type' pairs (relative names take the "
                "node's namespace; the bag holds the resolved names)"
            ),
        ),
        "transient_local_topics": Param(
            "str[]",
            ["step_plan", "/rosout", *STANDARD_TRANSIENT_LOCAL],
            description=("topics subscribed with transient-local durability (latched publishers)"),
        ),
        "best_effort_topics": Param(
            "str[]",
            ["/clock"],
            description=("topics subscribed best-effort (publishers that may be best-effort)"),
        ),
        "qos_depth": Param(int, 1000, min=1, max=100000, description="subscription queue depth"),
        "compression": Param(
            str, "zstd", choices=("zstd", "lz4", "none"), description="chunk compression"
        ),
        "chunk_size_kib": Param(
            int,
            256,
            min=4,
            max=65536,
            unit="KiB",
            description="uncompressed chunk size before a chunk is closed",
        ),
        "flush_period_s": Param(
            float,
            1.0,
            min=0.05,
            max=60.0,
            unit="s",
            description=(
                "close the open chunk at least this often (bounds the data lost on a crash)"
            ),
        ),
        "publish_markers": Param(
            bool,
            True,
            description=("publish (and record) /truss_markers built from the received truss state"),
        ),
        "marker_rate_hz": Param(
            float,
            10.0,
            min=0.0,
            max=100.0,
            min_open=True,
            unit="Hz",
            description="markers per second of truss-state stamp time",
        ),
        "marker_max_wall_hz": Param(
            float,
            25.0,
            min=0.0,
            max=200.0,
            min_open=True,
            unit="Hz",
            description="cap on markers per wall-clock second",
        ),
        "marker_topic": Param(str, "truss_markers", description="topic of the markers"),
        "state_topic": Param(str, "truss_state", description="truss state topic (markers)"),
        "plan_topic": Param(str, "step_plan", description="step plan topic (plan metadata)"),
        "step_height": Param(
            float,
            0.0,
            min=0.0,
            max=2.0,
            unit="m",
            description=(
                "step height of the run, for the metadata (0: unknown, taken from the plan)"
            ),
        ),
        "scenario": Param(str, "", description="scenario name, for the metadata"),
        "run_label": Param(str, "", description="free text label, for the metadata"),
        "git_dir": Param(
            str,
            "",
            description=(
                "directory whose git revision is recorded (empty: this package's checkout)"
            ),
        ),
        "log_period_s": Param(
            float,
            10.0,
            min=0.0,
            unit="s",
            description=("period of the message-count log line (0: only at close)"),
        ),
    },
)


@dataclass(frozen=True)
class TopicSpec:
    topic: str
    type_name: str  # pkg/msg/Type
    transient_local: bool
    best_effort: bool


@dataclass(frozen=True)
class RecorderConfig:
    output: str
    topics: tuple[TopicSpec, ...]
    qos_depth: int
    writer: WriterOptions
    publish_markers: bool
    marker_rate_hz: float
    marker_max_wall_hz: float
    marker_topic: str
    state_topic: str
    plan_topic: str
    step_height: float
    scenario: str
    run_label: str
    git_dir: str
    log_period_s: float

    def topic(self, name: str) -> TopicSpec | None:
        return next((t for t in self.topics if t.topic == name), None)

    @property
    def recorded_by_subscription(self) -> tuple[TopicSpec, ...]:
        """Topics to subscribe to (the marker topic is written directly when we publish it)."""
        if not self.publish_markers:
            return self.topics
        return tuple(t for t in self.topics if t.topic != self.marker_topic)

    def resolve_output(self, now: datetime | None = None) -> Path:
        """The run's MCAP file: ``output`` itself if it ends in ``.mcap``, else
        ``output/run_<UTC stamp>/run_<UTC stamp>_0.mcap`` (see :func:`.bag.bag_paths`)."""
        return self.resolve_bag(now)[1]

    def resolve_bag(self, now: datetime | None = None) -> tuple[Path, Path]:
        """``(bag directory, MCAP file)`` of a run started at ``now`` (default: now, UTC)."""
        return bag_paths(self.output, now or datetime.now(UTC))


def _check_topic_name(name: str, where: str) -> str:
    """A ROS topic name, absolute (``/clock``) or relative (``truss_state``: resolved in the
    node's namespace when subscribed)."""
    if not name.strip("/~") or " " in name or name.endswith("/") or "//" in name:
        raise ConfigError(f"{where}: {name!r} is not a ROS topic name")
    return name


def parse_topic_pairs(
    pairs: Sequence[str], transient_local: Sequence[str], best_effort: Sequence[str]
) -> tuple[TopicSpec, ...]:
    """``['topic:pkg/msg/Type', ...]`` -> topic specs; raises :class:`ConfigError`."""
    tl = {t for t in transient_local if t}
    be = {t for t in best_effort if t}
    seen: dict[str, TopicSpec] = {}
    for i, pair in enumerate(pairs):
        where = f"{NODE_NAME}.topics[{i}]"
        topic, sep, type_name = pair.partition(":")
        if not sep or not topic or not type_name:
            raise ConfigError(f"{where}: {pair!r} is not 'topic:package/msg/Type'")
        topic = _check_topic_name(topic.strip(), where)
        try:
            norm = normalize_type_name(type_name)
        except SchemaError as err:
            raise ConfigError(f"{where}: {err}") from err
        if topic in seen:
            raise ConfigError(f"{where}: topic {topic} listed twice")
        seen[topic] = TopicSpec(topic, norm, topic in tl, topic in be)
    if not seen:
        raise ConfigError(f"{NODE_NAME}.topics: no topic to record")
    for name, group in (("transient_local_topics", tl), ("best_effort_topics", be)):
        for t in group:
            _check_topic_name(t, f"{NODE_NAME}.{name}")
    both = tl & be
    if both:
        raise ConfigError(f"{NODE_NAME}: {sorted(both)} both transient-local and best-effort")
    return tuple(seen.values())


def config_from_values(values: Mapping[str, Any]) -> RecorderConfig:
    """Build the configuration from parameter values (checked against :data:`SCHEMA`)."""
    try:
        v = SCHEMA.check_values(values)
    except ParamError as err:
        raise ConfigError(str(err)) from err
    if not str(v["output"]).strip():
        raise ConfigError(f"{NODE_NAME}.output: empty (give a directory or a *.mcap path)")
    for key in ("marker_topic", "state_topic", "plan_topic"):
        _check_topic_name(v[key], f"{NODE_NAME}.{key}")
    topics = parse_topic_pairs(v["topics"], v["transient_local_topics"], v["best_effort_topics"])
    try:
        writer = WriterOptions(
            chunk_size=int(v["chunk_size_kib"]) * 1024,
            compression=v["compression"],
            flush_period_s=float(v["flush_period_s"]),
        )
    except McapFileError as err:
        raise ConfigError(f"{NODE_NAME}: {err}") from err
    return RecorderConfig(
        output=str(v["output"]),
        topics=topics,
        qos_depth=int(v["qos_depth"]),
        writer=writer,
        publish_markers=bool(v["publish_markers"]),
        marker_rate_hz=float(v["marker_rate_hz"]),
        marker_max_wall_hz=float(v["marker_max_wall_hz"]),
        marker_topic=v["marker_topic"],
        state_topic=v["state_topic"],
        plan_topic=v["plan_topic"],
        step_height=float(v["step_height"]),
        scenario=v["scenario"],
        run_label=v["run_label"],
        git_dir=v["git_dir"],
        log_period_s=float(v["log_period_s"]),
    )


def load_config(files: str | Path | Sequence[str | Path]) -> RecorderConfig:
    """Read ROS 2 parameter file(s) for the ``recorder`` node, without ROS."""
    try:
        values = SCHEMA.load(files)
    except ParamError as err:
        raise ConfigError(str(err)) from err
    return config_from_values(values)
