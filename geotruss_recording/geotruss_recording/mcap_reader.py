"""ROS-free, crash-tolerant reading of a recording.

The file is read sequentially, record by record (``mcap.stream_reader.StreamReader``), so a file
whose writer was killed (no summary, no footer, a half-written last chunk) is read up to its last
complete record.  :class:`ReadReport` says how much was read.  Chunk CRCs are checked: a chunk
whose CRC does not match ends the read like a truncation does.

Messages are decoded with ``mcap_ros2``'s dynamic decoder from the schemas embedded in the file,
so neither rclpy nor ``geotruss_msgs`` is needed.
"""

from __future__ import annotations

import struct
from collections import defaultdict
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.exceptions import EndOfFile, InvalidMagic, McapError
from mcap.records import Channel, Chunk, DataEnd, Footer, Message, Metadata, Schema, Statistics
from mcap.stream_reader import StreamReader, breakup_chunk

from .bag import mcap_of
from .errors import McapFileError

MAGIC = bytes((137, 77, 67, 65, 80, 48, 13, 10))


@dataclass(frozen=True)
class ReadReport:
    """How much of a recording was read."""

    path: Path
    file_bytes: int
    bytes_read: int  # end offset of the last complete record read
    messages_read: int
    complete: bool  # footer reached: the writer closed the file cleanly
    stop_reason: str  # "" when complete, else why reading stopped early
    expected_messages: int | None = None  # from the statistics record (complete files only)

    @property
    def percent_read(self) -> float:
        return 100.0 * self.bytes_read / self.file_bytes if self.file_bytes else 0.0

    def warning(self) -> str:
        """Human-readable warning for an incomplete file; empty for a complete one."""
        if self.complete:
            return ""
        return (
            f"WARNING: {self.path} is truncated or was not closed ({self.stop_reason}); "
            f"read {self.messages_read} messages from {self.bytes_read} of {self.file_bytes} "
            f"bytes ({self.percent_read:.1f}%), up to the last complete chunk"
        )


@dataclass(frozen=True)
class RawMessage:
    topic: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes


@dataclass(frozen=True)
class ChannelInfo:
    topic: str
    type_name: str  # schema name, pkg/msg/Type
    message_encoding: str
    schema_encoding: str
    metadata: Mapping[str, str]


@dataclass(frozen=True)
class Recording:
    """Everything read from a file: channels, schemas, messages per topic, metadata records."""

    report: ReadReport
    profile: str
    channels: Mapping[str, ChannelInfo]
    schemas: Mapping[str, Schema]  # by type name
    messages: Mapping[str, tuple[RawMessage, ...]]  # by topic, in file order (kept topics)
    counts: Mapping[str, int]  # messages read per topic (all topics, kept or not)
    metadata: Mapping[str, tuple[Mapping[str, str], ...]]  # by record name, in file order
    _decoders: dict[str, Callable[[bytes], Any]] = field(default_factory=dict, repr=False)

    def count(self, topic: str) -> int:
        return self.counts.get(topic, 0)

    def last_metadata(self, name: str) -> Mapping[str, str] | None:
        records = self.metadata.get(name, ())
        return records[-1] if records else None

    def decoder(self, topic: str) -> Callable[[bytes], Any]:
        """``mcap_ros2`` decoder for a topic, built from the embedded schema."""
        if topic in self._decoders:
            return self._decoders[topic]
        info = self.channels.get(topic)
        if info is None:
            raise McapFileError(f"topic {topic} is not in {self.report.path}")
        schema = self.schemas.get(info.type_name)
        if schema is None or info.message_encoding != "cdr" or schema.encoding != "ros2msg":
            raise McapFileError(f"topic {topic}: no ros2msg schema / cdr encoding to decode with")
        from mcap_ros2.decoder import DecoderFactory

        try:
            fn = DecoderFactory().decoder_for("cdr", schema)
        except (McapError, ValueError, KeyError) as err:
            raise McapFileError(
                f"cannot build a decoder for {topic} ({schema.name}): {err}"
            ) from err
        if fn is None:
            raise McapFileError(f"no decoder for {topic} ({schema.name})")
        self._decoders[topic] = fn
        return fn

    def decoded(self, topic: str) -> list[tuple[int, Any]]:
        """``(log_time_ns, message)`` pairs of a topic, decoded; empty when the topic is absent."""
        if topic not in self.channels or not self.messages.get(topic):
            return []
        fn = self.decoder(topic)
        out: list[tuple[int, Any]] = []
        for m in self.messages[topic]:
            try:
                out.append((m.log_time_ns, fn(m.data)))
            except Exception as err:  # noqa: BLE001 - any decoder failure is a file problem
                raise McapFileError(
                    f"cannot decode a {self.channels[topic].type_name} message on {topic} "
                    f"(log time {m.log_time_ns}): {err}"
                ) from err
        return out


def check_mcap_file(path: str | Path) -> Path:
    """Raise :class:`McapFileError` for a missing file, a directory or a non-MCAP file."""
    p = Path(path)
    if not p.exists():
        raise McapFileError(f"recording {p} does not exist")
    if not p.is_file():
        raise McapFileError(f"recording {p} is not a regular file")
    try:
        with open(p, "rb") as f:
            head = f.read(len(MAGIC))
    except OSError as err:
        raise McapFileError(f"cannot read {p}: {err}") from err
    if head != MAGIC:
        raise McapFileError(f"{p} is not an MCAP file (bad magic bytes {head[:8]!r})")
    return p


def read_recording(path: str | Path, topics: Iterable[str] | None = None) -> Recording:
    """Read a recording, tolerating truncation; keep message payloads of ``topics`` (all if None).

    ``path``: the ``.mcap`` file or the run's bag directory (:func:`.bag.mcap_of`).
    Raises :class:`McapFileError` for a missing or non-MCAP file.
    """
    p = check_mcap_file(mcap_of(path))
    keep = None if topics is None else set(topics)
    file_bytes = p.stat().st_size
    schemas_by_id: dict[int, Schema] = {}
    channels_by_id: dict[int, Channel] = {}
    messages: dict[str, list[RawMessage]] = defaultdict(list)
    counts: dict[str, int] = defaultdict(int)
    metadata: dict[str, list[Mapping[str, str]]] = defaultdict(list)
    profile = ""
    bytes_read = 0
    n_read = 0
    complete = False
    stop_reason = ""
    expected: int | None = None

    def take(record: object) -> None:
        nonlocal n_read
        if isinstance(record, Schema):
            schemas_by_id.setdefault(record.id, record)
        elif isinstance(record, Channel):
            channels_by_id.setdefault(record.id, record)
        elif isinstance(record, Message):
            n_read += 1
            ch = channels_by_id.get(record.channel_id)
            if ch is None:
                return
            counts[ch.topic] += 1
            if keep is None or ch.topic in keep:
                messages[ch.topic].append(
                    RawMessage(ch.topic, record.log_time, record.publish_time, record.data)
                )

    try:
        with open(p, "rb") as f:
            reader = StreamReader(f, emit_chunks=True, validate_crcs=False)
            in_summary = False
            for record in reader.records:
                if isinstance(record, Chunk):
                    # decode fully before accepting any of it: a bad chunk ends the read
                    inner = breakup_chunk(record, validate_crc=True)
                    for r in inner:
                        take(r)
                elif isinstance(record, Metadata):
                    metadata[record.name].append(dict(record.metadata))
                elif isinstance(record, Statistics):
                    expected = record.message_count
                elif isinstance(record, DataEnd):
                    in_summary = True
                elif isinstance(record, Footer):
                    complete = True
                elif not in_summary:
                    take(record)
                elif isinstance(record, (Schema, Channel)):
                    take(record)
                if hasattr(record, "profile"):
                    profile = str(record.profile)
                bytes_read = f.tell()
            if complete:
                bytes_read = file_bytes
    except InvalidMagic as err:  # trailing magic missing or damaged
        stop_reason = f"bad trailing magic: {err}"
    except (EndOfFile, struct.error, EOFError):
        stop_reason = "file ends inside a record (the writer did not close it)"
    except (McapError, ValueError, MemoryError) as err:
        # CRC mismatch, zstd/lz4 errors on a damaged chunk, a bad record length ...
        stop_reason = f"{type(err).__name__}: {err}"
    except Exception as err:  # decompressors raise their own error types
        stop_reason = f"{type(err).__name__}: {err}"
    if not complete and not stop_reason:
        stop_reason = "no footer"
    if not complete and bytes_read == file_bytes:
        stop_reason = (
            "no summary or footer after the last complete chunk (the writer did not close it)"
        )

    channels: dict[str, ChannelInfo] = {}
    schemas: dict[str, Schema] = {}
    for ch in channels_by_id.values():
        schema = schemas_by_id.get(ch.schema_id)
        type_name = schema.name if schema is not None else ""
        if schema is not None:
            schemas[type_name] = schema
        channels[ch.topic] = ChannelInfo(
            ch.topic,
            type_name,
            ch.message_encoding,
            schema.encoding if schema is not None else "",
            dict(ch.metadata),
        )
    report = ReadReport(
        path=p,
        file_bytes=file_bytes,
        bytes_read=bytes_read,
        messages_read=n_read,
        complete=complete,
        stop_reason="" if complete else stop_reason,
        expected_messages=expected,
    )
    return Recording(
        report=report,
        profile=profile,
        channels=channels,
        schemas=schemas,
        messages={k: tuple(v) for k, v in messages.items()},
        counts={t: counts.get(t, 0) for t in channels},
        metadata={k: tuple(v) for k, v in metadata.items()},
    )
