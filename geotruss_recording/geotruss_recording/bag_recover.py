"""``geotruss-bag-recover RUN``: turn a recording cut short (SIGKILL, power loss) into a valid bag.

``RUN`` is the bag directory or its ``.mcap`` file.  A recorder killed mid-run leaves an MCAP
file without summary and footer, often ending inside a half-written chunk, and no
``metadata.yaml``: ``mcap_ros2``, the ``mcap`` library's indexed reader, ``rosbags`` and
``ros2 bag`` refuse it.  This command

1. reads the file sequentially up to its last complete chunk (:func:`.mcap_reader.read_recording`,
   chunk CRCs checked), keeping every complete message, schema, channel and metadata record;
2. renames the original to ``<name>.mcap.incomplete`` (kept, never deleted);
3. writes every message again, in log-time order, to ``<name>.mcap`` with summary, indexes and
   footer, plus a ``geotruss.recovery`` metadata record saying what was read;
4. writes the bag's ``metadata.yaml`` (:mod:`.bag`).

A complete file is left as it is (only a missing ``metadata.yaml`` is written).  Exit code 0 on
success, 2 when the input is missing or not an MCAP file.
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import dataclass
from pathlib import Path

from .bag import METADATA_FILE, TopicRecord, mcap_of, write_metadata
from .errors import RecordingError
from .mcap_reader import ReadReport, Recording, read_recording
from .mcap_writer import McapRunWriter, WriterOptions

RECOVERY = "geotruss.recovery"
INCOMPLETE_SUFFIX = ".incomplete"


@dataclass(frozen=True)
class RecoveryResult:
    """What :func:`recover` did."""

    bag_dir: Path
    mcap: Path
    original: Path | None  # the kept incomplete file (None: the file was complete)
    messages: int
    report: ReadReport

    def describe(self) -> str:
        if self.original is None:
            return f"{self.mcap} was complete: bag directory {self.bag_dir} ({self.messages} msgs)"
        return (
            f"recovered {self.messages} messages from {self.report.bytes_read} of "
            f"{self.report.file_bytes} bytes of {self.original.name} "
            f"({self.report.stop_reason}); bag directory {self.bag_dir}: {self.mcap.name} + "
            f"{METADATA_FILE}; the original is kept as {self.original}"
        )


def _topic_records(rec: Recording) -> list[TopicRecord]:
    return [
        TopicRecord(
            topic,
            ch.type_name,
            ch.metadata.get("topic_type_hash", ""),
            ch.metadata.get("offered_qos_profiles", ""),
            rec.count(topic),
        )
        for topic, ch in rec.channels.items()
    ]


def _time_span(rec: Recording) -> tuple[int, int]:
    times = [m.log_time_ns for msgs in rec.messages.values() for m in msgs]
    return (min(times), max(times)) if times else (0, 0)


def _rewrite(rec: Recording, target: Path, bag_dir: Path) -> int:
    """Write ``rec`` as a complete MCAP at ``target`` (and ``metadata.yaml``); message count."""
    writer = McapRunWriter(target, options=WriterOptions(compression="zstd"), bag_dir=bag_dir)
    try:
        for topic, ch in rec.channels.items():
            schema = rec.schemas.get(ch.type_name)
            extra = {k: v for k, v in ch.metadata.items() if k != "offered_qos_profiles"}
            writer.add_channel(
                topic,
                ch.type_name,
                offered_qos_profiles=ch.metadata.get("offered_qos_profiles", ""),
                schema_text=schema.data.decode("utf-8") if schema is not None else "",
                type_hash=ch.metadata.get("topic_type_hash", ""),
                metadata=extra,
            )
        for name, records in rec.metadata.items():
            for data in records:
                writer.add_metadata(name, data)
        ordered = sorted(
            (m for msgs in rec.messages.values() for m in msgs), key=lambda m: m.log_time_ns
        )
        for m in ordered:
            writer.write(m.topic, m.data, m.log_time_ns, m.publish_time_ns)
        r = rec.report
        recovery = {
            "source_file": f"{target.name}{INCOMPLETE_SUFFIX}",
            "source_bytes": r.file_bytes,
            "bytes_read": r.bytes_read,
            "messages": len(ordered),
            "stop_reason": r.stop_reason,
        }
        writer.close({RECOVERY: recovery})
    finally:
        if not writer.closed:
            writer.close()
    return len(ordered)


def recover(run: str | Path) -> RecoveryResult:
    """Recover the run at ``run`` (bag directory or ``.mcap``) in place; see the module doc."""
    mcap = mcap_of(run)
    bag_dir = mcap.parent
    rec = read_recording(mcap)
    if rec.report.complete:
        if not (bag_dir / METADATA_FILE).is_file():
            start, end = _time_span(rec)
            write_metadata(bag_dir, mcap, _topic_records(rec), start, end)
        return RecoveryResult(bag_dir, mcap, None, sum(rec.counts.values()), rec.report)
    original = mcap.with_name(mcap.name + INCOMPLETE_SUFFIX)
    os.replace(mcap, original)
    n = _rewrite(rec, mcap, bag_dir)
    return RecoveryResult(bag_dir, mcap, original, n, rec.report)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="geotruss-bag-recover",
        description="Turn a recording cut short (SIGKILL, power loss) into a valid rosbag2 "
        "bag directory that mcap_ros2, rosbags and ros2 bag open, keeping every complete message.",
    )
    ap.add_argument("run", help="the bag directory or its .mcap file")
    args = ap.parse_args(argv)
    try:
        result = recover(args.run)
    except RecordingError as err:
        print(f"geotruss-bag-recover: error: {err}", file=sys.stderr)
        return 2
    print(f"geotruss-bag-recover: {result.describe()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
