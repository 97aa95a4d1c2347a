"""MCAP recording of GeoTrussRover runs: writer, recorder node, markers, analyzer and replay.

ROS-free modules (importable without rclpy): :mod:`.errors`, :mod:`.schema`,
:mod:`.mcap_writer`, :mod:`.mcap_reader`, :mod:`.verdict`, :mod:`.config`, :mod:`.analyze`.
ROS modules: :mod:`.recorder_node`, :mod:`.markers`, :mod:`.replay`.
"""

from __future__ import annotations

from .errors import ConfigError, McapFileError, RecordingError, SchemaError

__all__ = ["ConfigError", "McapFileError", "RecordingError", "SchemaError"]
