"""Read a recording with ``rosbags`` and with ``mcap`` + ``mcap_ros2`` only (subprocess helper).

Imports of ``geotruss_msgs`` (and rclpy and our own packages) are refused before anything is
loaded, so both readers can only use the schemas embedded in the file.  Prints one JSON object:
per reader, the message count and decoded type per topic, plus the refused import attempts.
"""

from __future__ import annotations

import importlib.abc
import json
import sys
from typing import Any

BLOCKED = (
    "geotruss_msgs",
    "geotruss_recording",
    "geotruss_rclpy",
    "geotruss_core",
    "rclpy",
    "rosidl_runtime_py",
)
attempts: list[str] = []


class _Refuse(importlib.abc.MetaPathFinder):
    def find_spec(self, name: str, path: Any, target: Any = None) -> None:
        if name.split(".")[0] in BLOCKED:
            attempts.append(name)
            raise ImportError(f"{name} is deliberately not importable here")
        return None


sys.meta_path.insert(0, _Refuse())


def main(path_str: str) -> dict[str, Any]:
    from pathlib import Path

    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader

    path = Path(path_str)
    out: dict[str, Any] = {}
    counts: dict[str, int] = {}
    types: dict[str, str] = {}
    samples: dict[str, Any] = {}
    with AnyReader([path]) as reader:
        for conn in reader.connections:
            types[conn.topic] = conn.msgtype
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == "/truss_state" and conn.topic not in samples:
                samples[conn.topic] = [msg.nodes[0].x, len(msg.lengths), int(msg.header.stamp.sec)]
    out["rosbags"] = {"counts": counts, "types": types, "samples": samples}
    counts, types, samples = {}, {}, {}
    with open(path, "rb") as f:
        reader2 = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader2.get_summary()
        assert summary is not None
        for ch in summary.channels.values():
            types[ch.topic] = summary.schemas[ch.schema_id].name
        for _, channel, _, msg in reader2.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == "/truss_state" and channel.topic not in samples:
                samples[channel.topic] = [msg.nodes[0].x, len(msg.lengths), msg.header.stamp.sec]
    out["mcap_ros2"] = {"counts": counts, "types": types, "samples": samples}
    out["refused_imports"] = attempts
    out["loaded"] = sorted(m for m in sys.modules if m.split(".")[0] in BLOCKED)
    return out


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1])))
