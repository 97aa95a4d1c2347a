"""ROS-free MCAP writer for CDR-serialised ROS 2 messages (the recorder's core).

Profile ``ros2``, message encoding ``cdr``, schema encoding ``ros2msg`` with dependencies
concatenated (see :mod:`.schema`).  Chunked and compressed (zstd by default, lz4 or none).

Crash tolerance: a chunk is closed and written through to the OS whenever it exceeds
``chunk_size`` bytes or ``flush_period_s`` seconds have passed since the last flush (checked on
every message and by :meth:`McapRunWriter.maybe_flush`, which the recorder calls from a timer).
A process killed with SIGKILL therefore leaves a file that is readable, by a tolerant reader
(:mod:`.mcap_reader`), up to its last complete chunk: at most ``flush_period_s`` of data is lost.
The file only gets its summary section (statistics, indexes) from :meth:`McapRunWriter.close`.

With ``bag_dir``, :meth:`McapRunWriter.close` also writes the rosbag2 ``metadata.yaml`` there
(:mod:`.bag`), so that the run opens as a bag directory.  Each channel carries rosbag2's channel
metadata: ``offered_qos_profiles`` and ``topic_type_hash`` (RIHS01, from the installed interface
files).  After SIGKILL there is no ``metadata.yaml`` and no summary: ``geotruss-bag-recover``
(:mod:`.bag_recover`) rewrites the file from its complete chunks and writes both.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from mcap.exceptions import McapError
from mcap.writer import CompressionType, Writer

from .bag import TopicRecord, write_metadata
from .errors import McapFileError, SchemaError
from .schema import MessageDefinitions, normalize_type_name

PROFILE = "ros2"
MESSAGE_ENCODING = "cdr"
SCHEMA_ENCODING = "ros2msg"
LIBRARY = "geotruss_recording"

_COMPRESSION = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
}

# rosbag2 (Jazzy, metadata version 9) style QoS description, stored in channel metadata
# ``offered_qos_profiles`` so players (Foxglove, rosbags, rosbag2) know a topic was latched.
_INF = "    sec: 9223372036\n    nsec: 854775807"


def offered_qos_yaml(
    *, reliable: bool = True, transient_local: bool = False, depth: int = 10
) -> str:
    """One-profile ``offered_qos_profiles`` YAML in rosbag2's Jazzy format."""
    return (
        f"- history: keep_last\n  depth: {depth}\n"
        f"  reliability: {'reliable' if reliable else 'best_effort'}\n"
        f"  durability: {'transient_local' if transient_local else 'volatile'}\n"
        f"  deadline:\n{_INF}\n  lifespan:\n{_INF}\n  liveliness: automatic\n"
        f"  liveliness_lease_duration:\n{_INF}\n  avoid_ros_namespace_conventions: false\n"
    )


@dataclass(frozen=True)
class WriterOptions:
    """How the file is chunked and compressed."""

    chunk_size: int = 256 * 1024  # bytes of uncompressed records per chunk
    compression: str = "zstd"  # "zstd" | "lz4" | "none"
    flush_period_s: float = 1.0  # close the open chunk at least this often [s]

    def __post_init__(self) -> None:
        if self.compression not in _COMPRESSION:
            raise McapFileError(
                f"compression must be one of {sorted(_COMPRESSION)}, got {self.compression!r}"
            )
        if self.chunk_size < 1024:
            raise McapFileError(f"chunk_size must be >= 1024 bytes, got {self.chunk_size}")
        if not self.flush_period_s > 0.0:
            raise McapFileError(f"flush_period_s must be > 0, got {self.flush_period_s}")


@dataclass(frozen=True)
class WriterSummary:
    """What :meth:`McapRunWriter.close` wrote."""

    path: Path
    message_counts: Mapping[str, int]
    bytes_written: int
    chunks_flushed: int
    duration_s: float  # from the first to the last message log time [s]
    bag_dir: Path | None = None  # where metadata.yaml was written (None: a bare .mcap)

    @property
    def total_messages(self) -> int:
        return sum(self.message_counts.values())


@dataclass
class _Channel:
    channel_id: int
    type_name: str
    type_hash: str = ""
    offered_qos_profiles: str = ""
    count: int = 0


@dataclass
class _State:
    channels: dict[str, _Channel] = field(default_factory=dict)
    schemas: dict[str, int] = field(default_factory=dict)
    first_log_ns: int | None = None
    last_log_ns: int = 0
    last_flush: float = 0.0
    flushes: int = 0
    closed: bool = False


class McapRunWriter:
    """Writes one run: channels registered on demand, messages as raw CDR bytes.

    Not thread-safe: call from one thread (the recorder's single-threaded executor) or lock.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        options: WriterOptions | None = None,
        definitions: MessageDefinitions | None = None,
        bag_dir: str | Path | None = None,
    ) -> None:
        self._options = options or WriterOptions()
        self._definitions = definitions or MessageDefinitions()
        self._path = Path(path)
        self._bag_dir = None if bag_dir is None else Path(bag_dir)
        try:
            self._path.parent.mkdir(parents=True, exist_ok=True)
            self._stream: IO[bytes] = open(self._path, "wb")  # noqa: SIM115 - closed in close()
        except OSError as err:
            raise McapFileError(f"cannot create recording {self._path}: {err}") from err
        try:
            self._writer = Writer(
                self._stream,
                chunk_size=self._options.chunk_size,
                compression=_COMPRESSION[self._options.compression],
            )
            self._writer.start(profile=PROFILE, library=LIBRARY)
        except (McapError, OSError) as err:
            self._stream.close()
            raise McapFileError(f"cannot start MCAP writer on {self._path}: {err}") from err
        self._state = _State(last_flush=time.monotonic())
        self._stream.flush()

    # --- registration -------------------------------------------------------------------------
    @property
    def path(self) -> Path:
        return self._path

    @property
    def closed(self) -> bool:
        return self._state.closed

    def has_channel(self, topic: str) -> bool:
        return topic in self._state.channels

    def add_channel(
        self,
        topic: str,
        type_name: str,
        *,
        offered_qos_profiles: str = "",
        schema_text: str = "",
        type_hash: str = "",
        metadata: Mapping[str, str] | None = None,
    ) -> int:
        """Register ``topic`` with message type ``type_name`` (``pkg/msg/Type``); idempotent.

        The schema text and the type hash come from the installed interface files unless given.
        ``metadata``: further channel metadata (kept by the recovery).
        """
        self._check_open()
        type_name = normalize_type_name(type_name)
        existing = self._state.channels.get(topic)
        if existing is not None:
            if existing.type_name != type_name:
                raise McapFileError(
                    f"topic {topic} already registered as {existing.type_name}, not {type_name}"
                )
            return existing.channel_id
        schema_id = self._state.schemas.get(type_name)
        if schema_id is None:
            text = schema_text or self._definitions.schema_text(type_name)
            schema_id = self._writer.register_schema(
                name=type_name, encoding=SCHEMA_ENCODING, data=text.encode("utf-8")
            )
            self._state.schemas[type_name] = schema_id
        if not type_hash:
            try:
                type_hash = self._definitions.type_hash(type_name)
            except SchemaError:
                type_hash = ""  # a schema given as text may have no installed definition
        meta = dict(metadata or {})
        if offered_qos_profiles:
            meta["offered_qos_profiles"] = offered_qos_profiles
        if type_hash:
            meta["topic_type_hash"] = type_hash
        channel_id = self._writer.register_channel(
            topic=topic, message_encoding=MESSAGE_ENCODING, schema_id=schema_id, metadata=meta
        )
        self._state.channels[topic] = _Channel(
            channel_id, type_name, type_hash, offered_qos_profiles
        )
        return channel_id

    # --- data ---------------------------------------------------------------------------------
    def write(
        self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None
    ) -> None:
        """Append one CDR-serialised message on a registered topic."""
        self._check_open()
        channel = self._state.channels.get(topic)
        if channel is None:
            raise McapFileError(f"topic {topic} is not registered; call add_channel first")
        publish = log_time_ns if publish_time_ns is None else publish_time_ns
        try:
            self._writer.add_message(
                channel_id=channel.channel_id,
                log_time=int(log_time_ns),
                data=bytes(data),
                publish_time=int(publish),
                sequence=channel.count,
            )
        except (McapError, OSError, ValueError) as err:
            raise McapFileError(f"cannot write message on {topic} to {self._path}: {err}") from err
        channel.count += 1
        st = self._state
        st.first_log_ns = (
            log_time_ns if st.first_log_ns is None else min(st.first_log_ns, log_time_ns)
        )
        st.last_log_ns = max(st.last_log_ns, log_time_ns)
        self.maybe_flush()

    def add_metadata(self, name: str, data: Mapping[str, Any]) -> None:
        """Write a metadata record; values are converted with ``str``."""
        self._check_open()
        try:
            self._writer.add_metadata(name, {str(k): str(v) for k, v in data.items()})
            self._stream.flush()
        except (McapError, OSError) as err:
            raise McapFileError(f"cannot write metadata {name!r} to {self._path}: {err}") from err

    def maybe_flush(self, now: float | None = None) -> bool:
        """Flush if ``flush_period_s`` has passed since the last flush; True if it flushed."""
        if self._state.closed:
            return False
        now = time.monotonic() if now is None else now
        if now - self._state.last_flush < self._options.flush_period_s:
            return False
        self.flush()
        return True

    def flush(self) -> None:
        """Close the open chunk (if it holds messages) and push everything to the OS."""
        self._check_open()
        try:
            self._writer.flush()
        except (McapError, OSError) as err:
            raise McapFileError(f"cannot flush {self._path}: {err}") from err
        self._state.last_flush = time.monotonic()
        self._state.flushes += 1

    @property
    def duration_s(self) -> float:
        """Time from the first to the last message log time so far [s]."""
        st = self._state
        return (
            0.0 if st.first_log_ns is None else max(0.0, (st.last_log_ns - st.first_log_ns) * 1e-9)
        )

    @property
    def message_counts(self) -> dict[str, int]:
        return {topic: ch.count for topic, ch in self._state.channels.items()}

    def topic_records(self) -> list[TopicRecord]:
        """The topics so far, as the bag's ``metadata.yaml`` lists them."""
        return [
            TopicRecord(topic, ch.type_name, ch.type_hash, ch.offered_qos_profiles, ch.count)
            for topic, ch in self._state.channels.items()
        ]

    def close(self, final_metadata: Mapping[str, Mapping[str, Any]] | None = None) -> WriterSummary:
        """Write ``final_metadata`` records, the summary section and the footer; idempotent."""
        st = self._state
        if not st.closed:
            try:
                for name, data in (final_metadata or {}).items():
                    self._writer.add_metadata(name, {str(k): str(v) for k, v in data.items()})
                self._writer.finish()
            except (McapError, OSError) as err:
                raise McapFileError(f"cannot finish {self._path}: {err}") from err
            finally:
                st.closed = True
                self._stream.close()
            if self._bag_dir is not None:
                first = st.first_log_ns or 0
                write_metadata(
                    self._bag_dir, self._path, self.topic_records(), first, st.last_log_ns
                )
        size = self._path.stat().st_size if self._path.exists() else 0
        return WriterSummary(
            path=self._path,
            message_counts=self.message_counts,
            bytes_written=size,
            chunks_flushed=st.flushes,
            duration_s=self.duration_s,
            bag_dir=self._bag_dir,
        )

    def __enter__(self) -> McapRunWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _check_open(self) -> None:
        if self._state.closed:
            raise McapFileError(f"recording {self._path} is already closed")
