"""A run as a rosbag2 bag directory: ``metadata.yaml`` beside the run's ``.mcap``.

rosbag2 (``ros2 bag info`` / ``ros2 bag play``, Jazzy) and ``rosbags`` open a directory whose
``metadata.yaml`` (format version 9, storage ``mcap``) lists the storage files, the topics with
their types, ``type_description_hash`` (RIHS01), offered QoS profiles and message counts, and the
time span.  :func:`write_metadata` writes it from what the recorder or the recovery read.

Where the run lives (:func:`bag_paths`):

- a directory ``D`` (the recorder's default ``runs``): the bag directory ``D/run_<stamp>/``
  holding ``run_<stamp>_0.mcap`` (rosbag2's own naming);
- a path ``D/NAME.mcap``: that file, and its folder ``D`` is the bag directory (one recording
  per folder; ``metadata.yaml`` is written beside the file).

ROS-free.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

import yaml

from .errors import McapFileError

METADATA_FILE = "metadata.yaml"
METADATA_VERSION = 9  # rosbag2 Jazzy
STORAGE = "mcap"
ROS_DISTRO = "jazzy"


@dataclass(frozen=True)
class TopicRecord:
    """One topic of a bag, as metadata.yaml lists it."""

    name: str
    type_name: str  # pkg/msg/Type
    type_hash: str  # RIHS01_... ("" when unknown)
    offered_qos_profiles: str  # rosbag2's YAML text of a list of profiles ("" when unknown)
    message_count: int
    serialization_format: str = "cdr"


def bag_paths(output: str | Path, stamp: datetime) -> tuple[Path, Path]:
    """``(bag directory, mcap file)`` for the recorder's ``output`` parameter (see module doc)."""
    out = Path(output).expanduser()
    if out.suffix == ".mcap":
        return out.parent, out
    name = f"run_{stamp.strftime('%Y%m%dT%H%M%S_%fZ')}"
    return out / name, out / name / f"{name}_0.mcap"


def mcap_of(path: str | Path) -> Path:
    """The MCAP file of a run given as the file itself or as its bag directory.

    A bag directory's file is the one its ``metadata.yaml`` lists, else its only ``*.mcap``.
    Raises :class:`McapFileError` naming what was found.
    """
    p = Path(path)
    if not p.is_dir():
        return p
    meta = p / METADATA_FILE
    if meta.is_file():
        try:
            info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
            files = [str(f) for f in info.get("relative_file_paths") or []]
        except (OSError, yaml.YAMLError, KeyError, TypeError) as err:
            raise McapFileError(f"{meta}: not a rosbag2 metadata file ({err})") from err
        mcaps = [p / f for f in files if f.endswith(".mcap")]
        if len(mcaps) == 1:
            return mcaps[0]
        raise McapFileError(f"{meta} lists {files}: expected one .mcap storage file")
    found = sorted(p.glob("*.mcap"))
    if len(found) == 1:
        return found[0]
    names = ", ".join(f.name for f in found) or "none"
    raise McapFileError(f"{p} is not a bag directory: no {METADATA_FILE}, *.mcap files: {names}")


def _qos_list(text: str) -> list[Any]:
    if not text:
        return []
    loaded = yaml.safe_load(text)
    return loaded if isinstance(loaded, list) else []


def metadata_document(
    mcap_name: str,
    topics: Sequence[TopicRecord],
    start_ns: int,
    end_ns: int,
    custom_data: Mapping[str, str] | None = None,
) -> dict[str, Any]:
    """The ``metadata.yaml`` content (a dict) of a one-file MCAP bag."""
    count = sum(t.message_count for t in topics)
    duration = max(0, end_ns - start_ns) if count else 0
    start = start_ns if count else 0
    return {
        "rosbag2_bagfile_information": {
            "version": METADATA_VERSION,
            "storage_identifier": STORAGE,
            "relative_file_paths": [mcap_name],
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.type_name,
                        "serialization_format": t.serialization_format,
                        "offered_qos_profiles": _qos_list(t.offered_qos_profiles),
                        "type_description_hash": t.type_hash,
                    },
                    "message_count": t.message_count,
                }
                for t in topics
            ],
            "compression_format": "",
            "compression_mode": "",
            "files": [
                {
                    "path": mcap_name,
                    "starting_time": {"nanoseconds_since_epoch": start},
                    "duration": {"nanoseconds": duration},
                    "message_count": count,
                }
            ],
            "custom_data": dict(custom_data) if custom_data else None,
            "ros_distro": ROS_DISTRO,
        }
    }


def write_metadata(
    bag_dir: Path,
    mcap_file: Path,
    topics: Sequence[TopicRecord],
    start_ns: int,
    end_ns: int,
    custom_data: Mapping[str, str] | None = None,
) -> Path:
    """Write ``bag_dir/metadata.yaml`` atomically (a temporary file renamed); returns its path."""
    doc = metadata_document(mcap_file.name, topics, start_ns, end_ns, custom_data)
    path = bag_dir / METADATA_FILE
    tmp = path.with_suffix(".yaml.tmp")
    try:
        tmp.write_text(yaml.safe_dump(doc, sort_keys=False, default_flow_style=False))
        os.replace(tmp, path)
    except OSError as err:
        raise McapFileError(f"cannot write {path}: {err}") from err
    return path
