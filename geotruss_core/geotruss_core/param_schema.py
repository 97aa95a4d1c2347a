"""Typed, range-checked node parameters shared by every GeoTrussRover node.

A node describes its parameters once, as a :class:`Schema`; the same schema is used

- by the launcher, to reject a bad ``config/*.yaml`` before any process starts;
- by the node, to declare its ROS parameters (defaults, descriptions) and to validate the values
  that came from ``--ros-args --params-file``;
- by the node's on-set-parameters callback, to refuse a bad ``ros2 param set``;
- by ROS-free tools (``geotruss-plan`` ...), to read the same YAML without rclpy.

Parameter files use the ROS 2 format ``{node_name: {ros__parameters: {...}}}``; the node key may
also be ``/node``, ``/ns/node``, ``/**`` or ``/**/node``. Nested mappings under
``ros__parameters`` are flattened to dotted names, as ROS does.

Example (in a package's ``<pkg>/params.py``, importable without rclpy)::

    from geotruss_core.param_schema import Param, Schema

    SCHEMA = Schema("controller", {
        "rate_hz": Param(float, 50.0, min=1.0, max=500.0, unit="Hz",
                         description="control loop rate"),
        "controller": Param(str, "pg", choices=("pg", "ps", "rf")),
        "member_rate_limit": Param(float, 0.0065, min=0.0, max=0.05, min_open=True, unit="m/s"),
        "weights": Param("float[]", [1.0, 1.0], length=2, min=0.0),
    })

and in the node, with :mod:`geotruss_rclpy.node_parameters` (this module never imports rclpy)::

    values = declare_parameters(self, SCHEMA)      # dict name -> value; raises ParamError
    self.add_on_set_parameters_callback(set_parameters_callback(SCHEMA, self._apply))

Errors are :class:`ParamError` with messages that name the file, the node, the key, what was
found and the valid range, e.g.::

    config/controller.yaml: controller.ros__parameters.rate_hz: 5000.0 is outside [1.0, 500.0] Hz
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import GeoTrussError

#: Parameters every rclpy node has or may be given, accepted without being in a schema.
STANDARD_PARAMS = ("use_sim_time", "start_type_description_service")
_STANDARD_PREFIXES = ("qos_overrides.",)

_SCALARS: dict[str, type] = {"bool": bool, "int": int, "float": float, "str": str}
_INT64 = (-(2**63), 2**63 - 1)


class ParamError(GeoTrussError, ValueError):
    """A parameter file or value that is missing, malformed, of the wrong type or out of range."""


def _type_name(value: Any) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "int"
    if isinstance(value, float):
        return "float"
    if isinstance(value, str):
        return "str"
    if isinstance(value, (list, tuple)):
        return "list"
    if value is None:
        return "null"
    return type(value).__name__


def _fmt(x: float | int) -> str:
    return repr(x)


@dataclass(frozen=True)
class Param:
    """One parameter: its type, default and the values it may take.

    ``kind``: ``bool``, ``int``, ``float``, ``str`` (the types or their names), or an array
    ``"bool[]"``, ``"int[]"``, ``"float[]"``, ``"str[]"``. ``min``/``max`` bound numbers (each
    element of a numeric array); ``min_open``/``max_open`` make a bound exclusive. ``choices``
    restricts str/int values. ``length`` fixes an array's length. Floats must be finite unless
    ``allow_nonfinite``. An int written where a float is expected is an error, because rclpy
    rejects it too (write ``50.0``, not ``50``).
    """

    kind: type | str
    default: Any
    description: str = ""
    unit: str = ""
    min: float | int | None = None
    max: float | int | None = None
    min_open: bool = False
    max_open: bool = False
    choices: tuple[Any, ...] | None = None
    length: int | None = None
    read_only: bool = False
    allow_nonfinite: bool = False

    def __post_init__(self) -> None:
        name = self.kind.__name__ if isinstance(self.kind, type) else str(self.kind)
        base = name[:-2] if name.endswith("[]") else name
        if base not in _SCALARS:
            raise TypeError(
                f"Param kind {self.kind!r} is not one of bool, int, float, str, "
                "or an array of them ('float[]' ...)"
            )
        object.__setattr__(self, "kind", name)
        if self.choices is not None:
            object.__setattr__(self, "choices", tuple(self.choices))

    @property
    def is_array(self) -> bool:
        return str(self.kind).endswith("[]")

    @property
    def base(self) -> str:
        k = str(self.kind)
        return k[:-2] if k.endswith("[]") else k

    def valid_range(self) -> str:
        """Human-readable description of the valid values, e.g. ``float in (0.0, 0.5] m``."""
        parts = [str(self.kind)]
        if self.length is not None:
            parts.append(f"of length {self.length}")
        if self.choices is not None:
            parts.append("one of " + ", ".join(repr(c) for c in self.choices))
        if self.min is not None or self.max is not None:
            lo = "-inf" if self.min is None else _fmt(self.min)
            hi = "inf" if self.max is None else _fmt(self.max)
            lb = "(" if self.min is None or self.min_open else "["
            rb = ")" if self.max is None or self.max_open else "]"
            parts.append(f"in {lb}{lo}, {hi}{rb}")
        text = " ".join(parts)
        return f"{text} {self.unit}".rstrip() if self.unit else text

    # -- checking ----------------------------------------------------------------------------------

    def _check_scalar(self, v: Any, where: str) -> Any:
        base = self.base
        got = _type_name(v)
        if base == "float":
            if got == "int":
                raise ParamError(
                    f"{where}: expected float, got int {v!r} "
                    f"(write {float(v)!r}; valid: {self.valid_range()})"
                )
            if got != "float":
                raise ParamError(
                    f"{where}: expected float, got {got} {v!r} (valid: {self.valid_range()})"
                )
            if not self.allow_nonfinite and not math.isfinite(v):
                raise ParamError(f"{where}: {v!r} is not finite (valid: {self.valid_range()})")
        elif got != base:
            raise ParamError(
                f"{where}: expected {base}, got {got} {v!r} (valid: {self.valid_range()})"
            )
        if base == "int" and not _INT64[0] <= v <= _INT64[1]:
            raise ParamError(f"{where}: {v!r} does not fit in a 64-bit integer")
        if base in ("int", "float"):
            too_low = self.min is not None and (v <= self.min if self.min_open else v < self.min)
            too_high = self.max is not None and (v >= self.max if self.max_open else v > self.max)
            if too_low or too_high:
                raise ParamError(
                    f"{where}: {v!r} is outside the valid range ({self.valid_range()})"
                )
        if self.choices is not None and v not in self.choices:
            raise ParamError(f"{where}: {v!r} is not valid ({self.valid_range()})")
        return v

    def check(self, value: Any, where: str = "value") -> Any:
        """Return ``value`` (lists for arrays) if valid, else raise :class:`ParamError`."""
        if self.is_array:
            if isinstance(value, tuple) or _is_array_like(value):
                value = list(value)
            if not isinstance(value, list):
                raise ParamError(
                    f"{where}: expected {self.kind}, got {_type_name(value)} "
                    f"{value!r} (valid: {self.valid_range()})"
                )
            if self.length is not None and len(value) != self.length:
                raise ParamError(
                    f"{where}: expected {self.length} elements, got {len(value)} "
                    f"(valid: {self.valid_range()})"
                )
            return [self._check_scalar(_py(v), f"{where}[{i}]") for i, v in enumerate(value)]
        return self._check_scalar(value, where)


def _is_array_like(value: Any) -> bool:
    # array.array('d') and numpy arrays, as rclpy hands back for array parameters
    return hasattr(value, "tolist") and not isinstance(value, (str, bytes))


def _py(v: Any) -> Any:
    """numpy scalars -> Python scalars (rclpy may hand back numpy types)."""
    if hasattr(v, "item") and not isinstance(v, (bool, int, float, str)):
        return v.item()
    return v


def _is_standard(name: str) -> bool:
    return name in STANDARD_PARAMS or name.startswith(_STANDARD_PREFIXES)


# --- parameter files ---


def _flatten(prefix: str, d: Mapping[str, Any], out: dict[str, Any], where: str) -> None:
    for k, v in d.items():
        if not isinstance(k, str) or not k:
            raise ParamError(f"{where}: parameter name {k!r} is not a non-empty string")
        name = f"{prefix}{k}"
        if isinstance(v, Mapping):
            if not v:
                raise ParamError(f"{where}.{name}: empty mapping (no parameter value)")
            _flatten(f"{name}.", v, out, where)
        else:
            check_ros_value(v, f"{where}.{name}")
            out[name] = v


def check_ros_value(v: Any, where: str) -> None:
    """Values ROS 2 can hold: bool, int, float, str, or a homogeneous non-empty list of them."""
    if isinstance(v, (bool, int, float, str)):
        return
    if isinstance(v, list):
        if not v:
            raise ParamError(f"{where}: empty list (ROS cannot infer its type; give elements)")
        kinds = {_type_name(x) for x in v}
        if len(kinds) != 1 or not kinds <= {"bool", "int", "float", "str"}:
            raise ParamError(
                f"{where}: list elements must all be one of bool, int, float or str "
                f"(got {', '.join(sorted(kinds))})"
            )
        return
    raise ParamError(
        f"{where}: {_type_name(v)} {v!r} is not a ROS parameter value "
        "(bool, int, float, str or a list of one of them)"
    )


def read_params_file(path: str | Path) -> dict[str, dict[str, Any]]:
    """Read a ROS 2 params file: ``{node_key: {name: value}}`` with names flattened.

    Raises :class:`ParamError` naming the file when it is missing, is not valid YAML, or does not
    have the ``{node: {ros__parameters: {...}}}`` shape.
    """
    import yaml

    p = Path(path)
    if not p.is_file():
        raise ParamError(f"{p}: parameter file not found")
    try:
        data = yaml.safe_load(p.read_text())
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ParamError(f"{p}: malformed YAML{at}: {problem}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ParamError(f"{p}: cannot read: {exc}") from None
    if not isinstance(data, Mapping) or not data:
        raise ParamError(
            f"{p}: expected a mapping '<node_name>: {{ros__parameters: {{...}}}}', "
            f"got {_type_name(data)}"
        )
    out: dict[str, dict[str, Any]] = {}
    for node_key, body in data.items():
        where = f"{p}: {node_key}"
        if not isinstance(node_key, str):
            raise ParamError(f"{where}: node name must be a string")
        if not isinstance(body, Mapping) or "ros__parameters" not in body:
            raise ParamError(f"{where}: expected a mapping with a 'ros__parameters' key")
        extra = set(body) - {"ros__parameters"}
        if extra:
            raise ParamError(f"{where}: unexpected key(s) {sorted(extra)} next to ros__parameters")
        params = body["ros__parameters"]
        if params is None:
            params = {}
        if not isinstance(params, Mapping):
            raise ParamError(
                f"{where}.ros__parameters: expected a mapping, got {_type_name(params)}"
            )
        flat: dict[str, Any] = {}
        _flatten("", params, flat, f"{where}.ros__parameters")
        out[node_key] = flat
    return out


def node_key_matches(key: str, node_name: str, namespace: str = "/") -> bool:
    """Whether a params-file node key applies to node ``namespace/node_name`` (ROS rules)."""
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    fq = f"{ns}/{node_name}"
    k = key if key.startswith("/") else "/" + key  # rcl reads 'node' as '/node'
    if "*" not in k:
        return k == fq
    # as rcl: '/**' is zero or more name tokens ('/**/node' matches '/node'), '/*' exactly one
    pattern = re.escape(k).replace(r"/\*\*", "(?:/[^/]+)*").replace(r"/\*", "/[^/]+")
    return re.fullmatch(pattern, fq) is not None


def params_for_node(
    files: Iterable[str | Path], node_name: str, namespace: str = "/", *, require_match: bool = True
) -> tuple[dict[str, Any], dict[str, str]]:
    """Merge the parameters for one node from several files, later files winning (as ROS does).

    Returns ``(values, origin)`` where ``origin[name]`` is ``"<file>: <node_key>"``. With
    ``require_match`` a file that holds no entry for the node is an error (a typo'd node name
    would otherwise be ignored silently by ROS).
    """
    values: dict[str, Any] = {}
    origin: dict[str, str] = {}
    for f in files:
        data = read_params_file(f)
        matched = False
        # wildcard keys first, then exact ones (a more specific key wins within a file)
        for key in sorted(data, key=lambda k: "*" not in k):
            if node_key_matches(key, node_name, namespace):
                matched = True
                for name, v in data[key].items():
                    values[name] = v
                    origin[name] = f"{f}: {key}.ros__parameters.{name}"
        if require_match and not matched:
            raise ParamError(
                f"{f}: no entry for node '{node_name}' "
                f"(node keys in the file: {', '.join(map(str, data))})"
            )
    return values, origin


# --- schema ---


@dataclass
class Schema:
    """The parameters of one node (``node_name`` is its default ROS node name)."""

    node_name: str
    params: Mapping[str, Param]
    #: extra parameter names accepted without checking (beyond use_sim_time and qos_overrides.*)
    allow: Sequence[str] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        for name, p in self.params.items():
            p.check(p.default, f"{self.node_name}: default of {name}")

    def defaults(self) -> dict[str, Any]:
        return {k: (list(p.default) if p.is_array else p.default) for k, p in self.params.items()}

    def check_value(self, name: str, value: Any, where: str | None = None) -> Any:
        """Check one value (e.g. from a set-parameters request); returns it normalised."""
        w = where or f"{self.node_name}.{name}"
        if name not in self.params:
            if _is_standard(name) or name in self.allow:
                return value
            raise ParamError(
                f"{w}: unknown parameter '{name}' for node '{self.node_name}' "
                f"(known: {', '.join(sorted(self.params))})"
            )
        return self.params[name].check(value, w)

    def check_values(
        self, values: Mapping[str, Any], origin: Mapping[str, str] | None = None
    ) -> dict[str, Any]:
        """Defaults overlaid with ``values``, every value checked; raises on the first error."""
        out = self.defaults()
        for name, v in values.items():
            where = (origin or {}).get(name) or f"{self.node_name}.ros__parameters.{name}"
            out[name] = self.check_value(name, v, where)
        return out

    def load(
        self, files: str | Path | Iterable[str | Path], node_name: str | None = None
    ) -> dict[str, Any]:
        """Read and check parameter file(s) without ROS: defaults overlaid with the files."""
        flist = [files] if isinstance(files, (str, Path)) else list(files)
        values, origin = params_for_node(flist, node_name or self.node_name)
        return self.check_values(values, origin)

    def table_markdown(self) -> str:
        """A Markdown table of the parameters, for the README's parameters section."""
        rows = ["| parameter | type / valid values | default | description |", "|---|---|---|---|"]
        for name, p in self.params.items():
            desc = f"{p.description} [{p.unit}]" if p.unit else p.description
            rows.append(f"| `{name}` | {p.valid_range()} | `{p.default!r}` | {desc} |")
        return "\n".join(rows)


def params_files_from_argv(argv: Sequence[str]) -> list[str]:
    files: list[str] = []
    for i, a in enumerate(argv):
        if a == "--params-file" and i + 1 < len(argv):
            files.append(argv[i + 1])
    return files


def requested_sched_priority(argv: list[str], node_name: str) -> int:
    """``sched_priority`` as node ``node_name`` will read it from ``--ros-args`` (params files,
    then ``-p``; a ``__node:=`` remap renames the node), read before ``rclpy.init`` so that
    SCHED_FIFO is set before the middleware starts its threads, which inherit it.  0 when
    absent, unreadable or outside 1..99 (the node itself reports bad parameters)."""
    name, files, prio = node_name, [], None
    for i, a in enumerate(argv):
        nxt = argv[i + 1] if i + 1 < len(argv) else ""
        if a == "--params-file" and nxt:
            files.append(nxt)
        elif a in ("-r", "--remap") and nxt.startswith("__node:="):
            name = nxt.split(":=", 1)[1]
        elif a in ("-p", "--param") and nxt.startswith("sched_priority:="):
            prio = nxt.split(":=", 1)[1]
    try:
        if prio is None and files:
            values, _ = params_for_node(files, name, require_match=False)
            prio = values.get("sched_priority", 0)
        p = int(prio or 0)
    except (ParamError, ValueError, TypeError):
        return 0
    return p if 0 < p <= 99 else 0
