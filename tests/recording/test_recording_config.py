"""Recorder parameters: the shipped YAML is valid, bad values are named."""

from __future__ import annotations

from datetime import UTC, datetime
from pathlib import Path

import pytest
from recording_support import REPO

from geotruss_recording.config import (
    DEFAULT_TOPICS,
    SCHEMA,
    config_from_values,
    load_config,
)
from geotruss_recording.errors import ConfigError

YAML = REPO / "geotruss_recording" / "config" / "recorder.yaml"


def test_shipped_yaml_matches_defaults() -> None:
    cfg = load_config(YAML)
    assert SCHEMA.load(YAML) == SCHEMA.defaults()
    assert [f"{t.topic}:{t.type_name}" for t in cfg.topics] == list(DEFAULT_TOPICS)
    assert cfg.topic("step_plan").transient_local  # type: ignore[union-attr]
    assert cfg.topic("/clock").best_effort  # type: ignore[union-attr]
    assert cfg.writer.compression == "zstd" and cfg.writer.chunk_size == 256 * 1024
    # the recorder writes its own markers: it does not subscribe to them
    assert "truss_markers" not in [t.topic for t in cfg.recorded_by_subscription]


def test_output_resolution() -> None:
    now = datetime(2025, 1, 2, 3, 4, 5, 6, tzinfo=UTC)
    cfg = config_from_values({"output": "/data/runs"})
    bag = Path("/data/runs/run_20250102T030405_000006Z")
    assert cfg.resolve_bag(now) == (bag, bag / "run_20250102T030405_000006Z_0.mcap")
    assert cfg.resolve_output(now) == bag / "run_20250102T030405_000006Z_0.mcap"
    assert config_from_values({"output": "x/y.mcap"}).resolve_bag() == (Path("x"), Path("x/y.mcap"))


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"topics": ["/truss_state"]}, "is not 'topic:package/msg/Type'"),
        ({"topics": ["truss state:geotruss_msgs/msg/TrussState"]}, "not a ROS topic name"),
        ({"topics": ["/:geotruss_msgs/msg/TrussState"]}, "not a ROS topic name"),
        ({"topics": ["/a:geotruss_msgs/srv/X"]}, "bad message type name"),
        ({"topics": ["/a:std_msgs/msg/Bool", "/a:std_msgs/msg/Bool"]}, "listed twice"),
        ({"compression": "gzip"}, "compression"),
        ({"qos_depth": 0}, "qos_depth"),
        ({"flush_period_s": 1}, "expected float, got int"),
        ({"output": "  "}, "output: empty"),
        ({"marker_rate_hz": 0.0}, "marker_rate_hz"),
        ({"best_effort_topics": ["step_plan"]}, "both transient-local and best-effort"),
        ({"no_such": 1}, "unknown parameter"),
    ],
)
def test_bad_values(values: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        config_from_values(values)


def test_bad_yaml_file(tmp_path: Path) -> None:
    bad = tmp_path / "r.yaml"
    bad.write_text("recorder:\n  ros__parameters:\n    qos_depth: many\n")
    with pytest.raises(ConfigError, match="qos_depth"):
        load_config(bad)
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "none.yaml")
