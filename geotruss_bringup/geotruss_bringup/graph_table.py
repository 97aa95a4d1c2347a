"""The graph table of ``geotruss-launch``: reading ``config/graphs.yaml``, finding each node's
executable and parameter files, and resolving a node into a checked command line.

The file format (``geotruss_bringup/config/graphs.yaml``, or ``--graph-file``)::

    params_dir: config            # optional, relative to this file: where relative params live
    graphs:
      sim:
        description: planner, controller, sim bridge, recorder
        stop_timeout_s: 5.0       # optional: SIGINT -> wait -> SIGTERM -> 2 s -> SIGKILL
        nodes:
          - name: planner                       # the node's ROS name (its params-file key)
            package: geotruss_planner           # its config/ dir holds the params files
            executable: geotruss-planner-node   # console script (or `command: [...]`, see below)
            params: [planner.yaml]              # each passed as --params-file
            parameters: {use_sim_time: true}    # optional inline overrides (-p name:=value)
            schema: geotruss_planner.planner_params:SCHEMA  # optional params.Schema to check with
            args: []                            # optional arguments before --ros-args
            env: {}                             # optional extra environment variables
            remap_name: false                   # optional: true adds -r __node:=<name>

``name`` must be the name the node gives itself in its code: by default the launcher does not
rename nodes, because ``-r __node:=<name>`` renames *every* rclpy node of the process (a node
with a helper node inside would get two nodes of the same name). ``remap_name: true`` renames.
``command: ["{python}", "{graph_dir}/nodes/talker.py"]`` replaces ``executable`` for nodes that
are not console scripts (tests); ``{python}`` is this interpreter, ``{graph_dir}`` the graph
file's folder. In a string value of ``parameters``, ``{run_stamp}`` is the UTC time the graph
file was read (``20261219T223000_123456Z``, one value for every node of the file), so that nodes
can write into one run directory (the robot graph's recorder and CAN log). A relative params
file is looked up in ``--params-dir`` first, then in the node package's ``config/`` directory
(the source tree when installed editable, else the package's share directory), then in the
graph file's ``params_dir``.

Everything is checked before the first process starts: graph structure, executables, each params
file (exists, valid YAML, ``{node: {ros__parameters: {...}}}`` shape, an entry for the node,
ROS-representable values) and, when the node names a schema, every value's type and range.

Each node runs in its own process group with the DDS rule of :mod:`geotruss_core.ros_environment`
(discovery LOCALHOST unless ``--discovery-range`` says otherwise). SIGINT/SIGTERM/SIGHUP are
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import os
import shutil
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from geotruss_core.errors import GeoTrussError
from geotruss_core.param_schema import ParamError, check_ros_value, params_for_node

PROG = "geotruss-launch"
EXIT_OK, EXIT_NODE_DIED, EXIT_BAD_INPUT = 0, 1, 2
DEFAULT_STOP_TIMEOUT_S = 5.0
KILL_GRACE_S = 2.0
_NODE_KEYS = {
    "name",
    "package",
    "executable",
    "command",
    "args",
    "params",
    "parameters",
    "schema",
    "env",
    "remap_name",
}
_GRAPH_KEYS = {"description", "nodes", "stop_timeout_s"}
RUN_STAMP = "{run_stamp}"


def run_stamp(now: datetime | None = None) -> str:
    """The ``{run_stamp}`` text for ``now`` (default: now, UTC), the recorder's run-name format."""
    return (now or datetime.now(UTC)).strftime("%Y%m%dT%H%M%S_%fZ")


def _with_run_stamp(parameters: Mapping[str, Any], stamp: str) -> dict[str, Any]:
    return {
        k: v.replace(RUN_STAMP, stamp) if isinstance(v, str) else v for k, v in parameters.items()
    }


class GraphError(GeoTrussError):
    """Bad input: the graph file, a params file or a parameter value. Exit code 2."""


def log(msg: str) -> None:
    print(f"[{PROG}] {msg}", file=sys.stderr, flush=True)


# --- where things are ---

_REPO_ROOT = Path(__file__).resolve().parents[2]


def package_config_dir(package: str) -> Path | None:
    """``<package>/config``: in the source tree if this module runs from it (editable install),
    else ``share/<package>/config`` found through the ament index."""
    src = _REPO_ROOT / package
    if (src / "package.xml").is_file() and (src / "config").is_dir():
        return src / "config"
    try:
        from ament_index_python.packages import (
            PackageNotFoundError,
            get_package_share_directory,
        )
    except ImportError:
        return None
    try:
        share = Path(get_package_share_directory(package)) / "config"
    except (PackageNotFoundError, ValueError, LookupError):
        return None
    return share if share.is_dir() else None


def default_graph_file() -> Path:
    d = package_config_dir("geotruss_bringup")
    return (d or _REPO_ROOT / "geotruss_bringup" / "config") / "graphs.yaml"


def find_executable(name: str, package: str | None) -> str | None:
    """A console script: the venv's bin dir first, then ``<prefix>/lib/<package>`` (colcon
    installs ament_python scripts there), then PATH."""
    cands = [Path(sys.executable).parent / name]
    if package:
        for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
            if prefix:
                cands.append(Path(prefix) / "lib" / package / name)
    for c in cands:
        if c.is_file() and os.access(c, os.X_OK):
            return str(c)
    return shutil.which(name)


# --- graph file ---


@dataclass
class NodeSpec:
    name: str
    package: str | None = None
    executable: str | None = None
    command: list[str] | None = None
    args: list[str] = field(default_factory=list)
    params: list[str] = field(default_factory=list)
    parameters: dict[str, Any] = field(default_factory=dict)
    schema: str | None = None
    env: dict[str, str] = field(default_factory=dict)
    remap_name: bool = False


@dataclass
class Graph:
    name: str
    description: str
    nodes: list[NodeSpec]
    file: Path
    params_dir: Path
    stop_timeout_s: float = DEFAULT_STOP_TIMEOUT_S


def _str_list(v: Any, where: str) -> list[str]:
    if v is None:
        return []
    if isinstance(v, str):
        return [v]
    if not isinstance(v, list) or not all(isinstance(x, (str, int, float)) for x in v):
        raise GraphError(f"{where}: expected a list of strings, got {v!r}")
    return [str(x) for x in v]


def load_graphs(path: str | Path) -> dict[str, Graph]:
    """Parse and check a graph file; raises :class:`GraphError` naming the file and the key."""
    import yaml

    p = Path(path)
    if not p.is_file():
        raise GraphError(f"{p}: graph file not found")
    try:
        data = yaml.safe_load(p.read_text())
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise GraphError(f"{p}: malformed YAML{at}: {problem}") from None
    if (
        not isinstance(data, Mapping)
        or not isinstance(data.get("graphs"), Mapping)
        or not data["graphs"]
    ):
        raise GraphError(f"{p}: expected a top-level 'graphs:' mapping of graph name -> graph")
    params_dir = (p.parent / str(data.get("params_dir", "."))).resolve()
    stamp = run_stamp()
    graphs: dict[str, Graph] = {}
    for gname, g in data["graphs"].items():
        where = f"{p}: graphs.{gname}"
        if not isinstance(g, Mapping):
            raise GraphError(f"{where}: expected a mapping with 'nodes'")
        unknown = set(g) - _GRAPH_KEYS
        if unknown:
            raise GraphError(
                f"{where}: unknown key(s) {sorted(unknown)} (valid: {sorted(_GRAPH_KEYS)})"
            )
        nodes_raw = g.get("nodes")
        if not isinstance(nodes_raw, list) or not nodes_raw:
            raise GraphError(f"{where}.nodes: expected a non-empty list of nodes")
        stop = g.get("stop_timeout_s", DEFAULT_STOP_TIMEOUT_S)
        if isinstance(stop, bool) or not isinstance(stop, (int, float)) or not 0 < stop <= 120:
            raise GraphError(f"{where}.stop_timeout_s: {stop!r} is not a number in (0, 120] s")
        nodes: list[NodeSpec] = []
        for i, n in enumerate(nodes_raw):
            nw = f"{where}.nodes[{i}]"
            if not isinstance(n, Mapping) or not isinstance(n.get("name"), str) or not n["name"]:
                raise GraphError(f"{nw}: expected a mapping with a 'name'")
            nw = f"{where}.nodes[{i}] ({n['name']})"
            unknown = set(n) - _NODE_KEYS
            if unknown:
                raise GraphError(
                    f"{nw}: unknown key(s) {sorted(unknown)} (valid: {sorted(_NODE_KEYS)})"
                )
            if ("executable" in n) == ("command" in n):
                raise GraphError(f"{nw}: give exactly one of 'executable' or 'command'")
            if "executable" in n and not isinstance(n["executable"], str):
                raise GraphError(f"{nw}.executable: expected a string")
            parameters = n.get("parameters") or {}
            if not isinstance(parameters, Mapping):
                raise GraphError(f"{nw}.parameters: expected a mapping of name -> value")
            env = n.get("env") or {}
            if not isinstance(env, Mapping):
                raise GraphError(f"{nw}.env: expected a mapping of NAME -> value")
            spec = NodeSpec(
                name=n["name"],
                package=n.get("package"),
                executable=n.get("executable"),
                command=_str_list(n["command"], f"{nw}.command") if "command" in n else None,
                args=_str_list(n.get("args"), f"{nw}.args"),
                params=_str_list(n.get("params"), f"{nw}.params"),
                parameters=_with_run_stamp(parameters, stamp),
                schema=n.get("schema"),
                env={str(k): str(v) for k, v in env.items()},
                remap_name=bool(n.get("remap_name", False)),
            )
            if spec.command is not None and not spec.command:
                raise GraphError(f"{nw}.command: empty")
            if any(s.name == spec.name for s in nodes):
                raise GraphError(f"{nw}: duplicate node name '{spec.name}'")
            nodes.append(spec)
        graphs[str(gname)] = Graph(
            str(gname), str(g.get("description", "")), nodes, p.resolve(), params_dir, float(stop)
        )
    return graphs


# --- resolving a node: command line, params, checks ---


@dataclass
class ResolvedNode:
    spec: NodeSpec
    argv: list[str]
    params_files: list[Path]
    env: dict[str, str]


def resolve_params_file(f: str, spec: NodeSpec, graph: Graph, params_dir: Path | None) -> Path:
    p = Path(f)
    if p.is_absolute():
        return p
    tried: list[Path] = []
    if params_dir is not None:
        tried.append(params_dir / p)
    if spec.package:
        d = package_config_dir(spec.package)
        if d is not None:
            tried.append(d / p)
    tried.append(graph.params_dir / p)
    tried = list(dict.fromkeys(tried))
    for c in tried:
        if c.is_file():
            return c
    raise GraphError(
        f"node '{spec.name}': parameter file '{f}' not found "
        f"(looked in: {', '.join(str(t.parent) for t in tried)})"
    )


def load_schema(ref: str, graph: Graph, spec: NodeSpec) -> Any:
    mod_name, _, attr = ref.partition(":")
    if not attr:
        raise GraphError(
            f"{graph.file}: node '{spec.name}': schema {ref!r} must be "
            "'module:ATTRIBUTE' or 'file.py:ATTRIBUTE'"
        )
    try:
        if mod_name.endswith(".py"):
            path = (graph.file.parent / mod_name).resolve()
            modspec = importlib.util.spec_from_file_location(f"_geotruss_schema_{spec.name}", path)
            if modspec is None or modspec.loader is None or not path.is_file():
                raise ImportError(f"no such file {path}")
            module = importlib.util.module_from_spec(modspec)
            modspec.loader.exec_module(module)
        else:
            module = importlib.import_module(mod_name)
        schema = getattr(module, attr)
    except (ImportError, AttributeError, SyntaxError) as exc:
        raise GraphError(
            f"{graph.file}: node '{spec.name}': cannot load schema {ref!r}: {exc}"
        ) from None
    if not hasattr(schema, "check_values"):
        raise GraphError(
            f"{graph.file}: node '{spec.name}': schema {ref!r} is not a "
            "geotruss_core.param_schema.Schema"
        )
    return schema


def substitute(arg: str, graph: Graph) -> str:
    return arg.replace("{python}", sys.executable).replace("{graph_dir}", str(graph.file.parent))


def _ros_arg_value(v: Any) -> str:
    """A value for ``-p name:=value`` (rcl parses it as YAML)."""
    import yaml

    return (
        yaml.safe_dump(v, default_flow_style=True, width=10**6).strip().removesuffix("...").strip()
    )


def check_namespace(text: str) -> str:
    """A ROS namespace for every node of a graph: ``robot_a`` or ``/robot_a/arm`` ->
    ``/robot_a/arm`` ("" or "/": the root namespace, "")."""
    ns = "/" + text.strip().strip("/")
    if ns == "/":
        return ""
    for token in ns[1:].split("/"):
        if (
            not token
            or not (token[0].isalpha() or token[0] == "_")
            or not all(c.isalnum() or c == "_" for c in token)
        ):
            raise GraphError(
                f"namespace {text!r}: each '/'-separated part must be letters, digits and '_', "
                "not starting with a digit (e.g. robot_a or /fleet/robot_a)"
            )
    return ns


def resolve_node(
    spec: NodeSpec,
    graph: Graph,
    params_dir: Path | None,
    base_env: Mapping[str, str],
    namespace: str = "",
) -> ResolvedNode:
    """The node's checked command line; ``namespace`` (see :func:`check_namespace`) is given to
    the node as ``-r __ns:=`` and its params-file keys must match it (``/**/name`` does)."""
    errors: list[str] = []
    argv: list[str] = []
    if spec.command is not None:
        argv = [substitute(a, graph) for a in spec.command]
    else:
        assert spec.executable is not None
        exe = find_executable(spec.executable, spec.package)
        if exe is None:
            owner = f" in {spec.package}/setup.py" if spec.package else ""
            errors.append(
                f"node '{spec.name}': executable '{spec.executable}' not found in "
                f"{Path(sys.executable).parent} or on PATH (is its console_scripts entry point "
                f"registered{owner}, and was scripts/setup.sh re-run?)"
            )
        else:
            argv = [exe]
    argv += spec.args
    files: list[Path] = []
    for f in spec.params:
        try:
            files.append(resolve_params_file(f, spec, graph, params_dir))
        except GraphError as exc:
            errors.append(str(exc))
    if errors:
        raise GraphError("\n  ".join(errors))
    try:
        values, origin = params_for_node(files, spec.name, namespace or "/")
        for k, v in spec.parameters.items():
            where = f"{graph.file}: graphs.{graph.name} node '{spec.name}' parameters.{k}"
            check_ros_value(v, where)
            values[k] = v
            origin[k] = where
        if spec.schema:
            load_schema(spec.schema, graph, spec).check_values(values, origin)
    except ParamError as exc:
        raise GraphError(str(exc)) from None
    ros_args = ["--ros-args"]
    if namespace:
        ros_args += ["-r", f"__ns:={namespace}"]
    if spec.remap_name:
        ros_args += ["-r", f"__node:={spec.name}"]
    for pf in files:
        ros_args += ["--params-file", str(pf)]
    for k, v in spec.parameters.items():
        ros_args += ["-p", f"{k}:={_ros_arg_value(v)}"]
    env = dict(base_env)
    env.update(spec.env)
    env.setdefault("PYTHONUNBUFFERED", "1")
    return ResolvedNode(spec, argv + ros_args, files, env)


def resolve_graph(
    graph: Graph, params_dir: Path | None, base_env: Mapping[str, str], namespace: str = ""
) -> list[ResolvedNode]:
    """Resolve every node (all in ``namespace``, "" = root); all problems are collected and
    raised together."""
    out, errors = [], []
    for spec in graph.nodes:
        try:
            out.append(resolve_node(spec, graph, params_dir, base_env, namespace))
        except GraphError as exc:
            errors.append(str(exc))
    if errors:
        raise GraphError(
            "\n  ".join([f"graph '{graph.name}' has {len(errors)} problem(s):"] + errors)
        )
    return out


# --- the live view (geotruss-launch GRAPH --live) ---

LIVE_VIEW_NODE = NodeSpec(
    name="live_view",
    package="geotruss_recording",
    executable="geotruss-live-view-node",
    params=["live_view.yaml"],
    schema="geotruss_recording.live_view_params:SCHEMA",
)


def with_live_view(graph: Graph, port: int) -> Graph:
    """``graph`` plus the live-view node (a Foxglove WebSocket server on ``port``)."""
    spec = next((n for n in graph.nodes if n.name == LIVE_VIEW_NODE.name), None)
    nodes = list(graph.nodes)
    if spec is None:
        spec = dataclasses.replace(LIVE_VIEW_NODE, parameters={})
        nodes.append(spec)
    spec.parameters["port"] = int(port)
    return dataclasses.replace(graph, nodes=nodes)
