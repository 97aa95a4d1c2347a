"""geotruss-launch: --help lists the graphs; Ctrl-C and the death of a node leave no orphan and
name the dead node; bad input exits non-zero with a message naming the problem."""

from __future__ import annotations

import contextlib
import os
import re
import signal
import sys
import textwrap
from pathlib import Path

import pytest
from bringup_helpers import HERE, TEST_GRAPHS, VENV_BIN, alive, processes_in_groups, wait_for

from geotruss_bringup import launch_description, launcher
from geotruss_core.param_schema import ParamError

LAUNCH = str(VENV_BIN / "geotruss-launch")


def _pids(text: str) -> dict[str, int]:
    """node name -> pid from the launcher's 'started node' lines, plus 'child' pids."""
    pids = {m[1]: int(m[2]) for m in re.finditer(r"started node '(\w+)' pid (\d+)", text)}
    for m in re.finditer(r"talker: child pid (\d+)", text):
        pids["child"] = int(m[1])
    return pids


def _assert_no_orphans(pids: dict[str, int]) -> None:
    left = [f"{n} ({p})" for n, p in pids.items() if alive(p)]
    assert not left, f"processes left running: {left}"
    groups = {p for n, p in pids.items() if n != "child"}
    assert not processes_in_groups(groups), "processes left in the nodes' process groups"


def _start(spawn, ros_env, graph: str, *extra: str):
    domain = ros_env["ROS_DOMAIN_ID"]
    return spawn(
        f"launch_{graph}",
        [LAUNCH, graph, "--graph-file", str(TEST_GRAPHS), "--domain-id", domain, *extra],
        ros_env,
    )


# --- help -----------------------------------------------------------------------------------------


def test_help_lists_the_graphs(capsys) -> None:
    assert launcher.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"^\s+sim\s+planner, controller, MuJoCo sim bridge and recorder", out, re.M)
    assert re.search(
        r"^\s+robot\s+planner, controller, CAN hardware bridge and recorder", out, re.M
    )
    assert "--discovery-range" in out and "--params-dir" in out and "--domain-id" in out


def test_help_console_script_lists_test_graphs(spawn, ros_env) -> None:
    proc = spawn("help", [LAUNCH, "--graph-file", str(TEST_GRAPHS), "--help"], ros_env)
    assert proc.wait(timeout=30) == 0
    out = proc.text()
    for g in ("pair", "crash", "stubborn"):
        assert re.search(rf"^\s+{g}\s", out, re.M), out


# --- running graphs -------------------------------------------------------------------------------


def test_ctrl_c_stops_every_node_and_leaves_no_orphan(spawn, ros_env) -> None:
    la = _start(spawn, ros_env, "pair")
    la.wait_output("listener: ready", timeout=30)
    la.wait_output("talker: child pid", timeout=30)
    assert f"ROS_DOMAIN_ID={ros_env['ROS_DOMAIN_ID']}" in la.text()
    assert "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST" in la.text()
    pids = _pids(la.text())
    assert set(pids) == {"talker", "listener", "child"}, la.text()
    la.p.send_signal(signal.SIGINT)
    assert la.wait(timeout=30) == 0, la.text()
    out = la.text()
    assert "talker: clean shutdown" in out and "listener: clean shutdown" in out, out
    assert "graph 'pair' stopped" in out
    _assert_no_orphans(pids)


def test_death_of_a_node_stops_the_graph_and_names_it(spawn, ros_env) -> None:
    la = _start(spawn, ros_env, "crash")
    assert la.wait(timeout=40) == 1, la.text()
    out = la.text()
    assert "node 'talker'" in out and "exited with code 3" in out, out
    assert "stopped because node 'talker' exited with code 3" in out
    assert "listener: clean shutdown" in out  # the survivor was stopped cleanly
    pids = _pids(out)
    assert set(pids) == {"talker", "listener", "child"}, out
    _assert_no_orphans(pids)  # including the crashed node's own child


def test_stubborn_node_is_killed(spawn, ros_env) -> None:
    la = _start(spawn, ros_env, "stubborn")
    la.wait_output("talker: ready", timeout=30)
    pids = _pids(la.text())
    la.p.send_signal(signal.SIGTERM)
    assert la.wait(timeout=30) == 0, la.text()
    assert "SIGKILL" in la.text()
    _assert_no_orphans(pids)


def test_sigkill_of_the_launcher_takes_the_nodes_down(spawn, ros_env) -> None:
    """Even if the launcher itself is killed, the nodes get SIGTERM (parent-death signal)."""
    la = _start(spawn, ros_env, "pair")
    la.wait_output("listener: ready", timeout=30)
    la.wait_output("talker: ready", timeout=30)
    pids = _pids(la.text())
    child = pids.pop("child", None)  # the talker's own child is the talker's business here
    la.p.send_signal(signal.SIGKILL)
    la.wait(timeout=10)
    try:
        wait_for(lambda: not any(alive(p) for p in pids.values()), 15, "nodes to exit", la.log)
    finally:  # nobody is left to empty the talker's process group: do it here
        for pgid in pids.values():
            with contextlib.suppress(ProcessLookupError):
                os.killpg(pgid, signal.SIGKILL)
        if child is not None:
            wait_for(lambda: not alive(child), 10, "the talker's child to exit")


# --- bad input ------------------------------------------------------------------------------------


def _write(path: Path, text: str) -> Path:
    path.write_text(textwrap.dedent(text))
    return path


def _graph(tmp_path: Path, params: str = "[talker.yaml]") -> Path:
    cfg = tmp_path / "config"
    cfg.mkdir(exist_ok=True)
    if not (cfg / "talker.yaml").exists():
        _write(cfg / "talker.yaml", "talker:\n  ros__parameters:\n    rate_hz: 20.0\n")
    return _write(
        tmp_path / "graphs.yaml",
        f"""\
        params_dir: config
        graphs:
          g:
            description: test
            nodes:
              - name: talker
                command: ["{{python}}", "{HERE}/nodes/truss_talker.py"]
                params: {params}
                schema: {HERE}/nodes/schemas.py:TALKER
        """,
    )


def _run(argv: list[str], capsys) -> tuple[int, str]:
    rc = launcher.main(argv)
    cap = capsys.readouterr()
    return rc, cap.out + cap.err


@pytest.mark.parametrize(
    "case, expect",
    [
        ("unknown_graph", r"unknown graph 'nope' \(graphs in .*: g\)"),
        ("missing_graph_file", r"nowhere\.yaml: graph file not found"),
        ("malformed_graph_yaml", r"graphs\.yaml: malformed YAML \(line \d+, column \d+\)"),
        ("graph_without_nodes", r"graphs\.g\.nodes: expected a non-empty list"),
        ("missing_params_file", r"parameter file 'absent\.yaml' not found"),
        ("malformed_params_yaml", r"talker\.yaml: malformed YAML \(line \d+"),
        (
            "params_not_ros_format",
            r"talker\.yaml: talker: expected a mapping with a 'ros__parameters'",
        ),
        (
            "no_entry_for_node",
            r"talker\.yaml: no entry for node 'talker' \(node keys in the file: "
            r"speaker\)",
        ),
        (
            "wrong_type",
            r"talker\.yaml: talker\.ros__parameters\.rate_hz: expected float, got str "
            r"'fast' \(valid: float in \[1\.0, 200\.0\] Hz\)",
        ),
        ("int_for_float", r"rate_hz: expected float, got int 50 \(write 50\.0"),
        (
            "out_of_range",
            r"rate_hz: 500\.0 is outside the valid range "
            r"\(float in \[1\.0, 200\.0\] Hz\)",
        ),
        ("unknown_parameter", r"unknown parameter 'rate' for node 'talker'"),
        ("inline_wrong_type", r"parameters\.spawn_child: expected bool, got str 'yes'"),
        ("missing_executable", r"executable 'geotruss-no-such-node' not found"),
        ("missing_params_dir", r"--params-dir .*absent: no such directory"),
    ],
)
def test_bad_input_exits_non_zero_naming_the_problem(tmp_path, capsys, case, expect) -> None:
    g = _graph(tmp_path)
    talker_yaml = tmp_path / "config" / "talker.yaml"
    argv = ["g", "--graph-file", str(g), "--dry-run"]
    if case == "unknown_graph":
        argv[0] = "nope"
    elif case == "missing_graph_file":
        argv[2] = str(tmp_path / "nowhere.yaml")
    elif case == "malformed_graph_yaml":
        _write(g, "graphs:\n  g: [nodes: {\n")
    elif case == "graph_without_nodes":
        _write(g, "graphs:\n  g:\n    nodes: []\n")
    elif case == "missing_params_file":
        _graph(tmp_path, params="[absent.yaml]")
    elif case == "malformed_params_yaml":
        _write(talker_yaml, "talker:\n  ros__parameters:\n    rate_hz: [1.0\n")
    elif case == "params_not_ros_format":
        _write(talker_yaml, "talker:\n  rate_hz: 20.0\n")
    elif case == "no_entry_for_node":
        _write(talker_yaml, "speaker:\n  ros__parameters:\n    rate_hz: 20.0\n")
    elif case == "wrong_type":
        _write(talker_yaml, "talker:\n  ros__parameters:\n    rate_hz: fast\n")
    elif case == "int_for_float":
        _write(talker_yaml, "talker:\n  ros__parameters:\n    rate_hz: 50\n")
    elif case == "out_of_range":
        _write(talker_yaml, "talker:\n  ros__parameters:\n    rate_hz: 500.0\n")
    elif case == "unknown_parameter":
        _write(talker_yaml, "talker:\n  ros__parameters:\n    rate: 20.0\n")
    elif case == "inline_wrong_type":
        # quoted: YAML 1.1 would read a bare yes as true
        extra = "params: [talker.yaml]\n        parameters: {spawn_child: 'yes'}"
        g.write_text(g.read_text().replace("params: [talker.yaml]", extra))
    elif case == "missing_executable":
        text = g.read_text().replace(
            f'command: ["{{python}}", "{HERE}/nodes/truss_talker.py"]',
            "executable: geotruss-no-such-node",
        )
        g.write_text(text)
    elif case == "missing_params_dir":
        argv += ["--params-dir", str(tmp_path / "absent")]
    rc, out = _run(argv, capsys)
    assert rc == 2, out
    assert re.search(expect, out), out


def test_bad_input_from_the_console_script(tmp_path, spawn, ros_env) -> None:
    """The same checks through the real executable: exit 2 and the message on stderr."""
    g = _graph(tmp_path)
    _write(tmp_path / "config" / "talker.yaml", "talker:\n  ros__parameters:\n    rate_hz: x\n")
    proc = spawn("bad", [LAUNCH, "g", "--graph-file", str(g)], ros_env)
    assert proc.wait(timeout=30) == 2
    assert "rate_hz: expected float, got str 'x'" in proc.text()
    proc = spawn("unknown", [LAUNCH, "nope"], ros_env)
    assert proc.wait(timeout=30) == 2
    assert "unknown graph 'nope'" in proc.text() and "robot, sim" in proc.text()


@pytest.mark.parametrize(
    "argv, expect",
    [
        (["g", "--domain-id", "999"], "ROS domain id 999 is outside [0, 232]"),
        (["g", "--domain-id", "x"], "is not an integer"),
        (["g", "--discovery-range", "WAN"], "discovery range 'WAN' is not one of"),
        ([], "the following arguments are required: GRAPH"),
    ],
)
def test_bad_options(tmp_path, capsys, argv, expect) -> None:
    rc, out = _run(argv + ["--graph-file", str(_graph(tmp_path))], capsys)
    assert rc == 2
    assert expect in out, out


def test_dry_run_command_lines(tmp_path, capsys) -> None:
    g = _graph(tmp_path)
    rc, out = _run(
        [
            "g",
            "--graph-file",
            str(g),
            "--dry-run",
            "--discovery-range",
            "SUBNET",
            "--domain-id",
            "5",
        ],
        capsys,
    )
    assert rc == 0, out
    line = next(x for x in out.splitlines() if "truss_talker.py" in x and "--ros-args" in x)
    assert line.startswith(sys.executable + " ")
    assert "--ros-args --params-file " + str(tmp_path / "config" / "talker.yaml") in line
    assert "__node" not in line  # nodes keep the name they give themselves
    assert "discovery widened explicitly: ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET" in out
    assert "ROS_DOMAIN_ID=5" in out


def test_remap_name_renames(tmp_path, capsys) -> None:
    g = _graph(tmp_path)
    g.write_text(
        g.read_text().replace(
            "params: [talker.yaml]", "params: [talker.yaml]\n        remap_name: true"
        )
    )
    rc, out = _run(["g", "--graph-file", str(g), "--dry-run"], capsys)
    assert rc == 0, out
    assert "--ros-args -r __node:=talker --params-file" in out


def test_params_dir_takes_precedence(tmp_path, capsys) -> None:
    g = _graph(tmp_path)
    other = tmp_path / "robot_params"
    other.mkdir()
    _write(other / "talker.yaml", "talker:\n  ros__parameters:\n    rate_hz: 10.0\n")
    rc, out = _run(["g", "--graph-file", str(g), "--dry-run", "--params-dir", str(other)], capsys)
    assert rc == 0, out
    assert f"--params-file {other / 'talker.yaml'}" in out


def test_real_graphs_are_well_formed() -> None:
    graphs = launcher.load_graphs(launcher.default_graph_file())
    assert set(graphs) >= {"sim", "robot"}
    sim = {n.name: n for n in graphs["sim"].nodes}
    robot = {n.name: n for n in graphs["robot"].nodes}
    assert set(sim) == {"planner", "controller", "sim", "recorder", "truss_state_publisher"}
    assert set(robot) == {"planner", "controller", "hw_bridge", "recorder", "truss_state_publisher"}
    assert sim["planner"].executable == "geotruss-planner-node"
    assert robot["hw_bridge"].executable == "geotruss-hw-bridge-node"
    assert sim["sim"].executable == "geotruss-sim-node"
    assert all(sim[k].parameters.get("use_sim_time") for k in ("controller", "recorder"))
    assert not any(n.parameters.get("use_sim_time") for n in robot.values())
    # the robot's bag and CAN log share one run directory, named once per launch
    out = Path(robot["recorder"].parameters["output"])
    can_log = Path(robot["hw_bridge"].parameters["can_log"])
    assert can_log.parent == out.parent and out.name == f"{out.parent.name}_0.mcap"
    assert "{run_stamp}" not in str(out) and out.parent.name.startswith("run_20")
    again = launcher.load_graphs(launcher.default_graph_file())["robot"].nodes[0]
    assert again.name == "recorder" and again.parameters["output"] != str(out)


# --- ROS 2 launch files (launch / launch_ros are not on PyPI: exercised with stand-ins) --------


class _Action:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


def _fake_launch_modules(monkeypatch) -> None:
    import types

    class LaunchConfiguration:
        values = {
            "params_dir": "",
            "domain_id": "9",
            "discovery_range": "LOCALHOST",
            "namespace": "",
            "live": "false",
            "live_port": "8765",
        }

        def __init__(self, name):
            self.name = name

        def perform(self, _context):
            return self.values[self.name]

    mods = {
        "launch": {"LaunchDescription": _Action},
        "launch.actions": {
            n: type(n, (_Action,), {})
            for n in (
                "DeclareLaunchArgument",
                "ExecuteProcess",
                "OpaqueFunction",
                "SetEnvironmentVariable",
                "Shutdown",
            )
        },
        "launch.substitutions": {"LaunchConfiguration": LaunchConfiguration},
        "launch_ros": {},
        "launch_ros.actions": {"Node": type("Node", (_Action,), {})},
    }
    for name, attrs in mods.items():
        m = types.ModuleType(name)
        for k, v in attrs.items():
            setattr(m, k, v)
        monkeypatch.setitem(sys.modules, name, m)


@pytest.mark.parametrize("graph", ["sim", "robot"])
def test_launch_files_load(monkeypatch, graph) -> None:
    import runpy

    _fake_launch_modules(monkeypatch)
    path = Path(launcher.__file__).resolve().parents[1] / "launch" / f"{graph}.launch.py"
    ld = runpy.run_path(str(path))["generate_launch_description"]()
    names = [type(a).__name__ for a in ld.args[0]]
    assert names.count("DeclareLaunchArgument") == 6 and names[-1] == "OpaqueFunction"


def test_launch_description_builds_the_nodes(monkeypatch, tmp_path) -> None:
    _fake_launch_modules(monkeypatch)
    cfg = tmp_path / "p.yaml"
    _write(cfg, "talker:\n  ros__parameters:\n    rate_hz: 20.0\n")
    g = _write(
        tmp_path / "graphs.yaml",
        f"""\
        graphs:
          g:
            nodes:
              - name: talker
                package: geotruss_planner
                executable: geotruss-planner-node
                params: [{cfg}]
                parameters: {{use_sim_time: true}}
                schema: {HERE}/nodes/schemas.py:TALKER
        """,
    )
    ld = launch_description.generate_launch_description("g", g)
    opaque = ld.args[0][-1]
    actions = opaque.kwargs["function"](None)
    env = {a.args[0]: a.args[1] for a in actions if type(a).__name__ == "SetEnvironmentVariable"}
    assert env == {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_DOMAIN_ID": "9"}
    node = next(a for a in actions if type(a).__name__ == "Node")
    assert node.kwargs["package"] == "geotruss_planner"
    assert node.kwargs["executable"] == "geotruss-planner-node"
    assert "name" not in node.kwargs  # launch_ros would rename every node
    assert node.kwargs["parameters"] == [str(cfg), {"use_sim_time": True}]
    assert type(node.kwargs["on_exit"]).__name__ == "Shutdown"
    _write(cfg, "talker:\n  ros__parameters:\n    rate_hz: 1000.0\n")
    with pytest.raises(ParamError, match="outside the valid range"):
        opaque.kwargs["function"](None)


def test_launch_description_namespace_and_live_view(monkeypatch) -> None:
    _fake_launch_modules(monkeypatch)
    import launch.substitutions as subst

    values = subst.LaunchConfiguration.values
    monkeypatch.setitem(values, "namespace", "robot_a")
    monkeypatch.setitem(values, "live", "true")
    monkeypatch.setitem(values, "live_port", "9001")
    ld = launch_description.generate_launch_description("sim")
    actions = ld.args[0][-1].kwargs["function"](None)
    nodes = {a.kwargs["executable"]: a.kwargs for a in actions if type(a).__name__ == "Node"}
    assert all(n["namespace"] == "/robot_a" for n in nodes.values())
    live = nodes["geotruss-live-view-node"]
    assert live["package"] == "geotruss_recording" and {"port": 9001} in live["parameters"]


def test_namespace_and_live_view_on_the_real_sim_graph(capsys) -> None:
    rc, out = _run(
        ["sim", "--dry-run", "--namespace", "robot_a", "--live", "--live-port", "0"], capsys
    )
    assert rc == 0, out
    lines = [x for x in out.splitlines() if "--ros-args" in x]
    assert len(lines) == 6, out  # recorder, sim, state publisher, planner, controller, live view
    assert all(" --ros-args -r __ns:=/robot_a " in x for x in lines), lines
    live = next(x for x in lines if "geotruss-live-view-node" in x)
    assert "live_view.yaml" in live and "-p port:=0" in live
    assert "namespace '/robot_a'" in out


@pytest.mark.parametrize(
    ("text", "expect"),
    [("robot_a", "/robot_a"), ("/fleet/robot_a/", "/fleet/robot_a"), ("", ""), ("/", "")],
)
def test_namespaces_are_normalised(text, expect) -> None:
    assert launcher.check_namespace(text) == expect


@pytest.mark.parametrize("text", ["robot a", "2robot", "robot-a", "a//b"])
def test_bad_namespace_exits_2_naming_the_rule(tmp_path, capsys, text) -> None:
    rc, out = _run(
        ["g", "--graph-file", str(_graph(tmp_path)), "--dry-run", "--namespace", text], capsys
    )
    assert rc == 2
    assert f"namespace {text!r}" in out and "letters, digits and '_'" in out


def test_a_params_key_without_wildcard_does_not_match_under_a_namespace(tmp_path, capsys) -> None:
    """As in rcl: key 'talker' means /talker, so a namespaced talker would not get its values."""
    rc, out = _run(
        ["g", "--graph-file", str(_graph(tmp_path)), "--dry-run", "--namespace", "r"], capsys
    )
    assert rc == 2 and "no entry for node 'talker'" in out, out
