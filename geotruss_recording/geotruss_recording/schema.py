"""``ros2msg`` schema text and RIHS01 type hashes for MCAP channels and rosbag2 metadata, from
the installed interface files.

The text follows rosbag2's "complete message definition" (``docs/message_definition_encoding.md``
of rosbag2): the top-level definition first, then every dependency, recursively, once each, each
preceded by a line of 80 ``=`` and a line ``MSG: pkg/msg/Type``.  Decoders (``mcap_ros2``,
``rosbags``, Foxglove, PlotJuggler) then need no copy of our message package.

Definitions are the installed ``<root>/<pkg>/msg/<Type>.msg`` files, parsed by ``rosbags``'
``.msg`` parser (the field types that make the dependencies); the type hash is the one rosidl
installed beside them (``<Type>.json``), or, for a source tree without one, ``rosbags``' RIHS01
hash of the same definitions.  The default roots are the ``share`` directories of every prefix
on ``AMENT_PREFIX_PATH`` and of the running interpreter's prefix (the venv the ROS wheels and
``geotruss_msgs`` are installed into).  A source tree laid out the same way (the repository root,
which holds ``geotruss_msgs/msg/*.msg``) works as a root too.  ROS-free: no rclpy import.
"""

from __future__ import annotations

import json
import os
import re
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rosbags.typesys import Stores, TypesysError, get_types_from_msg, get_typestore
from rosbags.typesys.base import Nodetype

from .errors import SchemaError

SEPARATOR = "=" * 80

_NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def normalize_type_name(type_name: str) -> str:
    """``pkg/Type`` or ``pkg/msg/Type`` -> ``pkg/msg/Type``; raises :class:`SchemaError`."""
    parts = type_name.strip().split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or parts[1] != "msg" or not all(_NAME_RE.match(p) for p in parts):
        raise SchemaError(
            f"bad message type name {type_name!r}: expected 'package/msg/Type' or 'package/Type'"
        )
    return "/".join(parts)


def split_type_name(type_name: str) -> tuple[str, str]:
    """``pkg/msg/Type`` (or ``pkg/Type``) -> ``(pkg, Type)``."""
    pkg, _, name = normalize_type_name(type_name).split("/")
    return pkg, name


def default_search_roots() -> tuple[Path, ...]:
    """``share`` dirs of ``AMENT_PREFIX_PATH`` entries, then of ``sys.prefix``, existing only."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    roots: list[Path] = []
    for prefix in prefixes:
        share = Path(prefix) / "share"
        if share.is_dir() and share not in roots:
            roots.append(share)
    return tuple(roots)


def _named_types(desc: Any) -> list[str]:
    """The message types a rosbags field description refers to (``[]`` for primitives)."""
    kind, rest = desc
    if kind == Nodetype.NAME:
        return [rest]
    if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        return _named_types(rest[0])
    return []


def field_type_dependencies(
    text: str, package: str, name: str = "Definition"
) -> list[tuple[str, str]]:
    """Non-primitive field types referenced by a ``.msg`` text, as ``(pkg, Type)``, in order.

    Parsed by rosbags (constants and primitives have no dependency; unqualified types resolve to
    ``package``, as rosidl does).  Raises :class:`SchemaError` on a text it cannot parse.
    """
    type_name = f"{package}/msg/{name}"
    try:
        parsed = get_types_from_msg(text, type_name)
    except (TypesysError, ValueError) as err:
        raise SchemaError(f"cannot parse the .msg definition of {type_name}: {err}") from err
    deps: list[tuple[str, str]] = []
    for _field_name, desc in parsed[type_name][1]:
        for ref in _named_types(desc):
            dep = split_type_name(ref)
            if dep not in deps:
                deps.append(dep)
    return deps


@dataclass(frozen=True)
class MessageDefinitions:
    """Finds ``.msg`` files under ``roots`` and builds concatenated ``ros2msg`` schemas.

    ``roots`` are searched in order; the first ``<root>/<pkg>/msg/<Type>.msg`` wins.
    """

    roots: tuple[Path, ...] = field(default_factory=default_search_roots)

    @classmethod
    def with_extra_roots(cls, extra: Iterable[str | Path]) -> MessageDefinitions:
        """Default roots with ``extra`` searched first."""
        return cls(tuple(Path(p) for p in extra) + default_search_roots())

    def find(self, package: str, name: str) -> Path:
        """Path of ``<pkg>/msg/<Type>.msg``; raises :class:`SchemaError` naming the roots."""
        for root in self.roots:
            candidate = root / package / "msg" / f"{name}.msg"
            if candidate.is_file():
                return candidate
        searched = ", ".join(str(r) for r in self.roots) or "(no roots)"
        raise SchemaError(
            f"message definition {package}/msg/{name}.msg not found under: {searched}; "
            "is the package installed into this prefix (or AMENT_PREFIX_PATH set)?"
        )

    def read(self, package: str, name: str) -> str:
        path = self.find(package, name)
        try:
            return path.read_text(encoding="utf-8")
        except OSError as err:
            raise SchemaError(f"cannot read {path}: {err}") from err

    def dependencies(self, type_name: str) -> list[str]:
        """Every type ``type_name`` depends on, recursively, depth-first, each once."""
        root = split_type_name(type_name)
        order: list[tuple[str, str]] = []
        seen = {root}
        stack: list[tuple[str, str]] = [root]
        while stack:
            pkg, name = stack.pop(0)
            text = self.read(pkg, name)
            deps = field_type_dependencies(text, pkg, name)
            children = [d for d in deps if d not in seen]
            seen.update(children)
            order.extend(children)
            stack = children + stack
        return [f"{p}/msg/{n}" for p, n in order]

    def schema_text(self, type_name: str) -> str:
        """Complete ``ros2msg`` definition of ``type_name`` (top level, then dependencies)."""
        pkg, name = split_type_name(type_name)
        parts = [self.read(pkg, name).rstrip("\n")]
        for dep in self.dependencies(type_name):
            dpkg, dname = split_type_name(dep)
            parts.append(f"{SEPARATOR}\nMSG: {dep}\n{self.read(dpkg, dname).rstrip(chr(10))}")
        return "\n".join(parts) + "\n"

    def type_hash(self, type_name: str) -> str:
        """RIHS01 type hash of ``type_name`` (what rosbag2 stores as ``topic_type_hash``).

        Read from the ``<Type>.json`` type description rosidl installs beside the ``.msg``;
        computed by rosbags from the definitions when there is none (a source tree).
        """
        pkg, name = split_type_name(type_name)
        full = f"{pkg}/msg/{name}"
        json_path = self.find(pkg, name).with_suffix(".json")
        if json_path.is_file():
            try:
                hashes = json.loads(json_path.read_text(encoding="utf-8"))["type_hashes"]
                return next(h["hash_string"] for h in hashes if h["type_name"] == full)
            except (OSError, ValueError, KeyError, StopIteration) as err:
                raise SchemaError(f"no type hash of {full} in {json_path}: {err}") from err
        store = get_typestore(Stores.EMPTY)
        try:
            store.register(get_types_from_msg(self.schema_text(full), full))
            return str(store.hash_rihs01(full))
        except (TypesysError, ValueError, KeyError) as err:
            raise SchemaError(f"cannot hash the definition of {full}: {err}") from err


def schema_names(schema_text: str) -> Sequence[str]:
    """The ``MSG:`` names embedded in a schema text (dependencies only, in order)."""
    return re.findall(r"^MSG:\s+(\S+)$", schema_text, flags=re.MULTILINE)
