"""``ros2msg`` schema text for MCAP channels, built from the installed ``.msg`` files.

The text follows rosbag2's "complete message definition" (``docs/message_definition_encoding.md``
of rosbag2): the top-level definition first, then every dependency, recursively, once each, each
preceded by a line of 80 ``=`` and a line ``MSG: pkg/msg/Type``.  Decoders (``mcap_ros2``,
``rosbags``, Foxglove, PlotJuggler) then need no copy of our message package.

Definitions are looked up as ``<root>/<pkg>/msg/<Type>.msg``.  The default roots are the
``share`` directories of every prefix on ``AMENT_PREFIX_PATH`` and of the running interpreter's
prefix (the venv the ROS wheels and ``geotruss_msgs`` are installed into).  A source tree laid out
the same way (the repository root, which holds ``geotruss_msgs/msg/*.msg``) works as a root too.
ROS-free: no rclpy import.
"""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from .errors import SchemaError

SEPARATOR = "=" * 80

#: Built-in field types of the ROS 2 ``.msg`` language (no dependency to resolve).
PRIMITIVE_TYPES: frozenset[str] = frozenset(
    {
        "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
        "int32", "uint32", "int64", "uint64", "string", "wstring",
    }
)  # fmt: skip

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


def field_type_dependencies(text: str, package: str) -> list[tuple[str, str]]:
    """Non-primitive field types referenced by a ``.msg`` text, as ``(pkg, Type)``, in order.

    Constants (``TYPE NAME=VALUE``) are skipped: they are always primitive.  Unqualified types
    resolve to ``package`` (the package of the text), as rosidl does.
    """
    deps: list[tuple[str, str]] = []
    for raw_line in text.splitlines():
        line = raw_line.split("#", 1)[0].strip()
        if not line:
            continue
        tokens = line.split()
        if len(tokens) < 2:
            raise SchemaError(f"cannot parse .msg line {raw_line!r} (package {package})")
        type_token = tokens[0]
        if "=" in tokens[1] or (len(tokens) > 2 and tokens[2].startswith("=")):
            continue  # constant
        base = type_token.split("[", 1)[0].split("<=", 1)[0]
        if base in PRIMITIVE_TYPES:
            continue
        if "/" in base:
            dep = split_type_name(base)
        else:
            if not _NAME_RE.match(base):
                raise SchemaError(f"bad field type {type_token!r} in package {package}")
            dep = (package, base)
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
            children = [d for d in field_type_dependencies(text, pkg) if d not in seen]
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


def schema_names(schema_text: str) -> Sequence[str]:
    """The ``MSG:`` names embedded in a schema text (dependencies only, in order)."""
    return re.findall(r"^MSG:\s+(\S+)$", schema_text, flags=re.MULTILINE)
