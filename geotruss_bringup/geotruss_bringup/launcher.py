"""``geotruss-launch``: start a named node graph as separate processes, with YAML parameters.

    geotruss-launch GRAPH [--params-dir DIR] [--domain-id N] [--discovery-range LOCALHOST|SUBNET]
                          [--graph-file FILE] [--dry-run]

The graphs are data: ``geotruss_bringup/config/graphs.yaml`` (or ``--graph-file``)::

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
file's folder. A relative params file is looked up in ``--params-dir`` first, then in the node
package's ``config/`` directory (the source tree when installed editable, else the package's
share directory), then in the graph file's ``params_dir``.

Everything is checked before the first process starts: graph structure, executables, each params
file (exists, valid YAML, ``{node: {ros__parameters: {...}}}`` shape, an entry for the node,
ROS-representable values) and, when the node names a schema, every value's type and range.

Each node runs in its own process group with the DDS rule of :mod:`geotruss_core.ros_environment`
(discovery LOCALHOST unless ``--discovery-range`` says otherwise). SIGINT/SIGTERM/SIGHUP are
forwarded to every node; when one node dies the others are stopped, the dead node is named and
the launcher exits 1. Process groups are killed at the end, so no node leaves orphans.

Exit codes: 0 stopped on request (Ctrl-C, SIGTERM); 1 a node died or could not start;
2 bad input (unknown graph, missing or malformed YAML, a parameter of the wrong type).
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from geotruss_core import ros_environment as rosenv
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
                parameters=dict(parameters),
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


def _resolve_params_file(f: str, spec: NodeSpec, graph: Graph, params_dir: Path | None) -> Path:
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


def _load_schema(ref: str, graph: Graph, spec: NodeSpec) -> Any:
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


def _substitute(arg: str, graph: Graph) -> str:
    return arg.replace("{python}", sys.executable).replace("{graph_dir}", str(graph.file.parent))


def _ros_arg_value(v: Any) -> str:
    """A value for ``-p name:=value`` (rcl parses it as YAML)."""
    import yaml

    return (
        yaml.safe_dump(v, default_flow_style=True, width=10**6).strip().removesuffix("...").strip()
    )


def resolve_node(
    spec: NodeSpec, graph: Graph, params_dir: Path | None, base_env: Mapping[str, str]
) -> ResolvedNode:
    errors: list[str] = []
    argv: list[str] = []
    if spec.command is not None:
        argv = [_substitute(a, graph) for a in spec.command]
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
            files.append(_resolve_params_file(f, spec, graph, params_dir))
        except GraphError as exc:
            errors.append(str(exc))
    if errors:
        raise GraphError("\n  ".join(errors))
    try:
        values, origin = params_for_node(files, spec.name)
        for k, v in spec.parameters.items():
            where = f"{graph.file}: graphs.{graph.name} node '{spec.name}' parameters.{k}"
            check_ros_value(v, where)
            values[k] = v
            origin[k] = where
        if spec.schema:
            _load_schema(spec.schema, graph, spec).check_values(values, origin)
    except ParamError as exc:
        raise GraphError(str(exc)) from None
    ros_args = ["--ros-args"]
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
    graph: Graph, params_dir: Path | None, base_env: Mapping[str, str]
) -> list[ResolvedNode]:
    """Resolve every node; all problems are collected and raised together."""
    out, errors = [], []
    for spec in graph.nodes:
        try:
            out.append(resolve_node(spec, graph, params_dir, base_env))
        except GraphError as exc:
            errors.append(str(exc))
    if errors:
        raise GraphError(
            "\n  ".join([f"graph '{graph.name}' has {len(errors)} problem(s):"] + errors)
        )
    return out


# --- supervision ---


def _set_parent_death_signal() -> None:
    """In the child before exec: get SIGTERM if the launcher itself is killed (Linux)."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except Exception:  # noqa: BLE001 - best effort, not available everywhere
        pass


def _describe_exit(code: int) -> str:
    if code < 0:
        try:
            return f"was killed by signal {signal.Signals(-code).name}"
        except ValueError:
            return f"was killed by signal {-code}"
    return f"exited with code {code}"


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class Supervisor:
    def __init__(self, graph: Graph, nodes: Sequence[ResolvedNode]):
        self.graph = graph
        self.nodes = list(nodes)
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self.stop_signal: int | None = None  # signal that asked us to stop
        self.signal_count = 0
        self.died: tuple[str, int] | None = None

    def _on_signal(self, signum: int, _frame: Any) -> None:
        self.signal_count += 1
        if self.stop_signal is None:
            self.stop_signal = signum

    def _signal_all(self, sig: int) -> None:
        for proc in self.procs.values():
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, sig)
                except ProcessLookupError:
                    pass

    def _wait_all(self, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if all(p.poll() is not None for p in self.procs.values()):
                return True
            if self.signal_count >= 2:  # a second Ctrl-C: do not wait any longer
                return False
            time.sleep(0.05)
        return all(p.poll() is not None for p in self.procs.values())

    def start(self) -> bool:
        for rn in self.nodes:
            try:
                proc = subprocess.Popen(
                    rn.argv, env=rn.env, start_new_session=True, preexec_fn=_set_parent_death_signal
                )
            except OSError as exc:
                log(f"node '{rn.spec.name}' could not start: {exc}")
                self.died = (rn.spec.name, -1)
                return False
            self.procs[rn.spec.name] = proc
            log(f"started node '{rn.spec.name}' pid {proc.pid}: {' '.join(rn.argv)}")
            if self.stop_signal is not None:
                return False
        return True

    def monitor(self) -> None:
        while self.stop_signal is None:
            for name, proc in self.procs.items():
                code = proc.poll()
                if code is not None:
                    self.died = (name, code)
                    log(
                        f"node '{name}' (pid {proc.pid}) {_describe_exit(code)}: "
                        f"stopping graph '{self.graph.name}'"
                    )
                    return
            time.sleep(0.05)

    def stop(self) -> None:
        sig = (
            self.stop_signal
            if self.stop_signal in (signal.SIGINT, signal.SIGTERM)
            else signal.SIGINT
        )
        running = [n for n, p in self.procs.items() if p.poll() is None]
        if running:
            log(f"stopping {', '.join(running)} ({signal.Signals(sig).name})")
            self._signal_all(sig)
            if not self._wait_all(self.graph.stop_timeout_s):
                slow = [n for n, p in self.procs.items() if p.poll() is None]
                if self.signal_count < 2:
                    log(
                        f"{', '.join(slow)} still running after {self.graph.stop_timeout_s:g} s: "
                        "SIGTERM"
                    )
                    self._signal_all(signal.SIGTERM)
                    self._wait_all(KILL_GRACE_S)
                slow = [n for n, p in self.procs.items() if p.poll() is None]
                if slow:
                    log(f"{', '.join(slow)} still running: SIGKILL")
                    self._signal_all(signal.SIGKILL)
        for name, proc in self.procs.items():
            try:
                proc.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                log(f"node '{name}' (pid {proc.pid}) did not exit even after SIGKILL")
        # Leftovers in a node's process group (children it spawned): terminate, then kill.
        left = [(n, p.pid) for n, p in self.procs.items() if _group_alive(p.pid)]
        if left:
            log("ending processes left behind by " + ", ".join(n for n, _ in left))
            for _, pgid in left:
                try:
                    os.killpg(pgid, signal.SIGTERM)
                except ProcessLookupError:
                    pass
            end = time.monotonic() + KILL_GRACE_S
            while time.monotonic() < end and any(_group_alive(g) for _, g in left):
                time.sleep(0.05)
            for _, pgid in left:
                try:
                    os.killpg(pgid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
        for name, proc in self.procs.items():
            if self.died is None or name != self.died[0]:
                code = proc.returncode
                if code not in (0, None, -signal.SIGINT, -signal.SIGTERM):
                    log(f"node '{name}' {_describe_exit(code)} while stopping")

    def run(self) -> int:
        handled = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
        previous = {s: signal.signal(s, self._on_signal) for s in handled}
        try:
            if self.start():
                log(f"graph '{self.graph.name}' running ({len(self.procs)} nodes); Ctrl-C stops it")
                self.monitor()
            self.stop()
        finally:
            for s, h in previous.items():
                signal.signal(s, h)
        if self.died is not None:
            name, code = self.died
            log(
                f"graph '{self.graph.name}' stopped because node '{name}' "
                f"{_describe_exit(code) if code != -1 else 'could not start'}"
            )
            return EXIT_NODE_DIED
        log(f"graph '{self.graph.name}' stopped")
        return EXIT_OK


# --- command line ---


def _graph_listing(graph_file: Path) -> str:
    try:
        graphs = load_graphs(graph_file)
    except GraphError as exc:
        return f"graphs: (cannot read the graph file: {exc})"
    width = max(len(g) for g in graphs)
    lines = [f"graphs (from {graph_file}):"]
    for g in graphs.values():
        nodes = ", ".join(n.name for n in g.nodes)
        lines.append(f"  {g.name.ljust(width)}  {g.description}".rstrip())
        lines.append(f"  {' ' * width}  nodes: {nodes}")
    return "\n".join(lines)


def _domain_id(text: str) -> int:
    try:
        return rosenv.check_domain_id(text)
    except rosenv.RosEnvError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _discovery(text: str) -> str:
    try:
        v = rosenv.check_discovery_range(text)
    except rosenv.RosEnvError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return v


def build_parser(graph_file: Path) -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog=PROG,
        description="Start a GeoTrussRover node graph. Every node is a separate process, started\n"
        "from its console script with --ros-args --params-file <yaml>. Ctrl-C stops\n"
        "all of them; if one node dies, the others are stopped and the launcher\n"
        "names it and exits 1. Parameters are checked before anything starts.",
        epilog=_graph_listing(graph_file) + "\n\nexit codes: 0 stopped on request, 1 a node died "
        "or could not start, 2 bad input.\nDDS discovery stays on this machine "
        "(ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) unless --discovery-range says otherwise.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("graph", metavar="GRAPH", help="name of the graph to start (see below)")
    ap.add_argument(
        "--params-dir",
        metavar="DIR",
        type=Path,
        help="look for the nodes' parameter files in DIR first (then in each package's config/)",
    )
    ap.add_argument(
        "--domain-id",
        metavar="N",
        type=_domain_id,
        help=f"ROS_DOMAIN_ID for every node, 0..{rosenv.MAX_DOMAIN_ID} (default: inherited)",
    )
    ap.add_argument(
        "--discovery-range",
        metavar="RANGE",
        type=_discovery,
        default=None,
        help="DDS discovery range: LOCALHOST (default: nothing leaves this machine) "
        "or SUBNET (explicitly widen discovery to the local network, e.g. on "
        "the robot computer)",
    )
    ap.add_argument(
        "--graph-file",
        metavar="FILE",
        type=Path,
        default=graph_file,
        help=f"graph definitions (default: {graph_file})",
    )
    ap.add_argument(
        "--dry-run",
        action="store_true",
        help="check everything and print the node command lines, start nothing",
    )
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    args_list = list(sys.argv[1:] if argv is None else argv)
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--graph-file", type=Path, default=None)
    known, _ = pre.parse_known_args(args_list)
    graph_file = known.graph_file or default_graph_file()
    ap = build_parser(graph_file)
    try:
        args = ap.parse_args(args_list)
    except SystemExit as exc:  # argparse: --help exits 0, bad usage exits 2
        return int(exc.code or 0)
    try:
        graphs = load_graphs(args.graph_file)
        if args.graph not in graphs:
            raise GraphError(
                f"unknown graph '{args.graph}' (graphs in {args.graph_file}: "
                f"{', '.join(sorted(graphs))})"
            )
        graph = graphs[args.graph]
        if args.params_dir is not None and not args.params_dir.is_dir():
            raise GraphError(f"--params-dir {args.params_dir}: no such directory")
        env = rosenv.ros_env(discovery_range=args.discovery_range, domain_id=args.domain_id)
        nodes = resolve_graph(graph, args.params_dir, env)
    except GraphError as exc:
        log(f"error: {exc}")
        return EXIT_BAD_INPUT
    if args.discovery_range not in (None, "LOCALHOST"):
        log(
            f"DDS discovery widened explicitly: ROS_AUTOMATIC_DISCOVERY_RANGE="
            f"{args.discovery_range}"
        )
    elif (
        os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST").upper() != "LOCALHOST"
        and args.discovery_range is None
    ):
        log(
            "note: ROS_AUTOMATIC_DISCOVERY_RANGE from the environment is ignored; nodes use "
            "LOCALHOST (pass --discovery-range SUBNET to widen discovery)"
        )
    log(f"graph '{graph.name}': {rosenv.describe(env)}")
    for rn in nodes:
        files = ", ".join(str(f) for f in rn.params_files) or "(none)"
        log(f"node '{rn.spec.name}': params {files}")
    if args.dry_run:
        for rn in nodes:
            print(" ".join(rn.argv), flush=True)
        return EXIT_OK
    return Supervisor(graph, nodes).run()


# --- ROS 2 launch files (Docker image) ---


def generate_launch_description(graph_name: str, graph_file: str | Path | None = None) -> Any:
    """A ``launch.LaunchDescription`` for a graph of the same graph file (used by
    ``launch/<graph>.launch.py``). Launch arguments: ``params_dir``, ``domain_id``,
    ``discovery_range`` (LOCALHOST unless given). The parameters are checked exactly as by
    ``geotruss-launch``; any node's exit shuts the whole launch down."""
    # (in the venv, mypy and Python see geotruss_bringup/launch/ as a namespace package `launch`)
    from launch import LaunchDescription  # type: ignore[attr-defined,unused-ignore]
    from launch.actions import (
        DeclareLaunchArgument,
        ExecuteProcess,
        OpaqueFunction,
        SetEnvironmentVariable,
        Shutdown,
    )
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node

    gfile = Path(graph_file) if graph_file else default_graph_file()

    def setup(context: Any) -> list[Any]:
        graph = load_graphs(gfile)[graph_name]
        pdir_text = LaunchConfiguration("params_dir").perform(context)
        pdir = Path(pdir_text) if pdir_text else None
        rng = rosenv.check_discovery_range(
            LaunchConfiguration("discovery_range").perform(context) or "LOCALHOST"
        )
        dom = LaunchConfiguration("domain_id").perform(context)
        actions: list[Any] = [SetEnvironmentVariable("ROS_AUTOMATIC_DISCOVERY_RANGE", rng)]
        if dom:
            actions.append(
                SetEnvironmentVariable("ROS_DOMAIN_ID", str(rosenv.check_domain_id(dom)))
            )
        for spec in graph.nodes:
            files = [str(_resolve_params_file(f, spec, graph, pdir)) for f in spec.params]
            values, origin = params_for_node(files, spec.name)
            values.update(spec.parameters)
            if spec.schema:
                _load_schema(spec.schema, graph, spec).check_values(values, origin)
            on_exit = Shutdown(reason=f"node '{spec.name}' exited")
            if spec.command is not None:
                cmd = [_substitute(a, graph) for a in spec.command]
                ros = ["--ros-args"] + (["-r", f"__node:={spec.name}"] if spec.remap_name else [])
                for f in files:
                    ros += ["--params-file", f]
                actions.append(
                    ExecuteProcess(
                        cmd=cmd + spec.args + ros,
                        name=spec.name,
                        output="screen",
                        additional_env=spec.env,
                        on_exit=on_exit,
                    )
                )
                continue
            parameters: list[Any] = list(files)
            if spec.parameters:
                parameters.append(dict(spec.parameters))
            extra = {"name": spec.name} if spec.remap_name else {}  # name= renames all nodes
            actions.append(
                Node(
                    package=spec.package,
                    executable=spec.executable,
                    parameters=parameters,
                    arguments=spec.args,
                    output="screen",
                    additional_env=spec.env or None,
                    on_exit=on_exit,
                    **extra,
                )
            )
        return actions

    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "params_dir",
                default_value="",
                description="directory searched first for the params files",
            ),
            DeclareLaunchArgument(
                "domain_id",
                default_value="",
                description="ROS_DOMAIN_ID for all nodes (default: inherited)",
            ),
            DeclareLaunchArgument(
                "discovery_range",
                default_value="LOCALHOST",
                description="LOCALHOST (default) or SUBNET to widen discovery",
            ),
            SetEnvironmentVariable(
                "RMW_IMPLEMENTATION", os.environ.get("RMW_IMPLEMENTATION", rosenv.DEFAULT_RMW)
            ),
            OpaqueFunction(function=setup),
        ]
    )


if __name__ == "__main__":
    sys.exit(main())
