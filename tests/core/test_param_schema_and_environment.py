"""geotruss_core.param_schema (schema, files, rclpy declare / on-set callback) and .rosenv (the DDS
rule, the venv hook, domain-id reservation)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

from geotruss_core import ros_environment as rosenv
from geotruss_core.param_schema import (
    Param,
    ParamError,
    Schema,
    node_key_matches,
    params_for_node,
    read_params_file,
)
from geotruss_rclpy.node_parameters import declare_parameters, set_parameters_callback

SCHEMA = Schema(
    "ctl",
    {
        "rate_hz": Param(float, 50.0, min=1.0, max=500.0, unit="Hz", description="loop rate"),
        "mode": Param(str, "pg", choices=("pg", "ps", "rf")),
        "horizon": Param(int, 10, min=1),
        "gain": Param(float, 0.5, min=0.0, max=1.0, min_open=True),
        "weights": Param("float[]", [1.0, 2.0], length=2, min=0.0),
        "enabled": Param(bool, True),
        "frame": Param(str, "world", read_only=True),
    },
)


# --- params: values -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name, value, message",
    [
        ("rate_hz", "fast", "expected float, got str 'fast' (valid: float in [1.0, 500.0] Hz)"),
        ("rate_hz", 50, "expected float, got int 50 (write 50.0"),
        ("rate_hz", 0.5, "0.5 is outside the valid range (float in [1.0, 500.0] Hz)"),
        ("rate_hz", math.nan, "nan is not finite"),
        ("rate_hz", True, "expected float, got bool True"),
        ("mode", "xx", "'xx' is not valid (str one of 'pg', 'ps', 'rf')"),
        ("horizon", 1.5, "expected int, got float 1.5"),
        ("horizon", 0, "0 is outside the valid range (int in [1, inf))"),
        ("gain", 0.0, "0.0 is outside the valid range (float in (0.0, 1.0])"),
        ("weights", [1.0], "expected 2 elements, got 1"),
        ("weights", [1.0, -1.0], "ctl.weights[1]: -1.0 is outside the valid range"),
        ("weights", 1.0, "expected float[], got float 1.0"),
        ("enabled", "true", "expected bool, got str 'true'"),
        ("nosuch", 1, "unknown parameter 'nosuch' for node 'ctl'"),
    ],
)
def test_check_value_errors(name, value, message) -> None:
    with pytest.raises(ParamError) as exc:
        SCHEMA.check_value(name, value)
    assert message in str(exc.value)


def test_check_value_accepts_and_normalises() -> None:
    import array

    assert SCHEMA.check_value("weights", array.array("d", [0.5, 0.25])) == [0.5, 0.25]
    assert SCHEMA.check_value("weights", (1.0, 1.0)) == [1.0, 1.0]
    assert SCHEMA.check_value("use_sim_time", True) is True  # standard ROS parameter
    assert SCHEMA.check_value("qos_overrides./x.depth", 5) == 5
    assert SCHEMA.defaults()["mode"] == "pg"


def test_bad_schema_definitions() -> None:
    with pytest.raises(TypeError):
        Param(dict, {})
    with pytest.raises(ParamError, match="default of rate_hz"):
        Schema("x", {"rate_hz": Param(float, 0.0, min=1.0)})


def test_markdown_table() -> None:
    table = SCHEMA.table_markdown()
    assert "| `rate_hz` | float in [1.0, 500.0] Hz | `50.0` | loop rate [Hz] |" in table


@pytest.mark.parametrize(
    "module",
    [
        "geotruss_planner.planner_params",
        "geotruss_control.config",
        "geotruss_sim.sim_params",
        "geotruss_recording.config",
        "geotruss_recording.state_publisher_params",
        "geotruss_hw.bridge_params",
        "geotruss_recording.live_view_params",
    ],
)
def test_readme_parameter_tables_are_the_schemas(module: str) -> None:
    """The README's parameter table of each node is its schema's table, row for row (so a new
    or changed parameter cannot go undocumented)."""
    import importlib

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    table = importlib.import_module(module).SCHEMA.table_markdown()
    for row in table.splitlines():
        assert row in readme, f"{module}: README lacks the row {row!r}"


# --- params: files --------------------------------------------------------------------------------


def _file(tmp_path: Path, text: str, name: str = "ctl.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_load_merges_wildcards_and_files(tmp_path) -> None:
    a = _file(
        tmp_path,
        "/**:\n  ros__parameters:\n    use_sim_time: true\n    horizon: 3\n"
        "ctl:\n  ros__parameters:\n    horizon: 5\n    nested:\n      gain: 0.1\n",
        "a.yaml",
    )
    b = _file(tmp_path, "/ctl:\n  ros__parameters:\n    rate_hz: 100.0\n", "b.yaml")
    with pytest.raises(ParamError, match="unknown parameter 'nested.gain'"):
        SCHEMA.load([a, b])
    a.write_text(a.read_text().replace("nested:\n      gain", "gain"))
    v = SCHEMA.load([a, b])
    assert v["horizon"] == 5 and v["rate_hz"] == 100.0 and v["use_sim_time"] is True
    assert v["gain"] == 0.1 and v["mode"] == "pg"
    values, origin = params_for_node([a, b], "ctl")
    assert origin["rate_hz"] == f"{b}: /ctl.ros__parameters.rate_hz"


@pytest.mark.parametrize(
    "text, message",
    [
        ("ctl: [1, 2", "malformed YAML (line"),
        ("- 1\n- 2\n", "expected a mapping '<node_name>: {ros__parameters: {...}}', got list"),
        ("", "got null"),
        ("ctl:\n  rate_hz: 1.0\n", "ctl: expected a mapping with a 'ros__parameters' key"),
        ("ctl:\n  ros__parameters: 3\n", "ros__parameters: expected a mapping, got int"),
        ("ctl:\n  ros__parameters:\n    w: []\n", "w: empty list"),
        ("ctl:\n  ros__parameters:\n    w: [1, 'a']\n", "list elements must all be one of"),
        ("ctl:\n  ros__parameters:\n    w: null\n", "null None is not a ROS parameter value"),
        ("ctl:\n  ros__parameters: {}\n  extra: 1\n", "unexpected key(s) ['extra']"),
    ],
)
def test_read_params_file_errors_name_the_file(tmp_path, text, message) -> None:
    p = _file(tmp_path, text)
    with pytest.raises(ParamError) as exc:
        read_params_file(p)
    assert str(exc.value).startswith(str(p)) and message in str(exc.value), str(exc.value)


def test_missing_file_and_no_entry(tmp_path) -> None:
    with pytest.raises(ParamError, match="parameter file not found"):
        SCHEMA.load(tmp_path / "none.yaml")
    p = _file(tmp_path, "other:\n  ros__parameters:\n    horizon: 5\n")
    with pytest.raises(ParamError, match="no entry for node 'ctl'"):
        SCHEMA.load(p)


def test_node_key_matching() -> None:
    assert node_key_matches("ctl", "ctl") and node_key_matches("/ctl", "ctl")
    assert node_key_matches("/**", "ctl") and node_key_matches("/**/ctl", "ctl", "/robot")
    assert node_key_matches("/robot/ctl", "ctl", "/robot")
    # rcl: '/**' is zero or more tokens, '/*' exactly one (checked against rclpy's own matching)
    assert node_key_matches("/**/ctl", "ctl") and node_key_matches("/**/ctl", "ctl", "/a/b")
    assert not node_key_matches("/*/ctl", "ctl") and node_key_matches("/*/ctl", "ctl", "/a")
    assert not node_key_matches("ctl", "ctl", "/robot") and not node_key_matches("/x", "ctl")


# --- params: the rclpy side, in this process ------------------------------------------------------


def test_declare_and_on_set_callback_with_rclpy(ros_env, monkeypatch) -> None:
    import rclpy
    from rclpy.parameter import Parameter

    monkeypatch.setattr(sys, "argv", ["node", "--ros-args", "--params-file", "/x/ctl.yaml"])
    context = rclpy.Context()
    rclpy.init(
        context=context,
        domain_id=int(ros_env["ROS_DOMAIN_ID"]),
        args=["--ros-args", "-p", "rate_hz:=100.0", "-p", "weights:=[3.0, 4.0]"],
    )
    try:
        node = rclpy.create_node("ctl", context=context)
        values = declare_parameters(node, SCHEMA)
        assert values["rate_hz"] == 100.0 and values["weights"] == [3.0, 4.0]
        assert values["mode"] == "pg"
        applied: list[dict] = []
        node.add_on_set_parameters_callback(set_parameters_callback(SCHEMA, applied.append))
        bad = node.set_parameters([Parameter("rate_hz", value=1000.0)])[0]
        assert not bad.successful and "out of range" in bad.reason  # rcl, from the descriptor
        bad = node.set_parameters([Parameter("gain", value=0.0)])[0]  # open bound: the schema
        assert not bad.successful and "outside the valid range" in bad.reason
        bad = node.set_parameters([Parameter("frame", value="map")])[0]
        assert not bad.successful
        ok = node.set_parameters([Parameter("mode", value="rf")])[0]
        assert ok.successful and applied == [{"mode": "rf"}]
        assert node.get_parameter("mode").value == "rf"
        desc = node.describe_parameter("rate_hz")
        assert desc.additional_constraints == "float in [1.0, 500.0] Hz"
        node.destroy_node()

        node2 = rclpy.create_node(
            "ctl2", context=context, parameter_overrides=[Parameter("horizon", value="ten")]
        )
        with pytest.raises(
            ParamError,
            match=r"/x/ctl\.yaml: ctl2\.ros__parameters\.horizon: "
            r"wrong type",
        ):
            declare_parameters(node2, SCHEMA)
        node2.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


# --- rosenv ---------------------------------------------------------------------------------------


def test_ros_env_forces_localhost_unless_explicit() -> None:
    base = {
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
        "ROS_LOCALHOST_ONLY": "0",
        "AMENT_PREFIX_PATH": "/opt/x",
    }
    env = rosenv.ros_env(base, prefix="/venv")
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert "ROS_LOCALHOST_ONLY" not in env
    assert env["RMW_IMPLEMENTATION"] == "rmw_fastrtps_cpp"
    assert env["AMENT_PREFIX_PATH"] == "/venv:/opt/x"
    assert "ROS_DOMAIN_ID" not in env
    env = rosenv.ros_env(base, discovery_range="subnet", domain_id=7, prefix="/opt/x")
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET" and env["ROS_DOMAIN_ID"] == "7"
    assert env["AMENT_PREFIX_PATH"] == "/opt/x"
    assert (
        rosenv.ros_env({"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"})["RMW_IMPLEMENTATION"]
        == "rmw_cyclonedds_cpp"
    )
    with pytest.raises(rosenv.RosEnvError):
        rosenv.ros_env(base, discovery_range="WAN")
    with pytest.raises(rosenv.RosEnvError):
        rosenv.ros_env(base, domain_id=233)


def test_venv_hook_is_installed() -> None:
    import sysconfig

    pth = Path(sysconfig.get_paths()["purelib"]) / rosenv.PTH_NAME
    assert pth.read_text() == rosenv.pth_line()


def test_reserve_domain_id_is_exclusive(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(rosenv, "_LOCK_DIR", tmp_path)
    with (
        rosenv.reserve_domain_id(1, 3) as a,
        rosenv.reserve_domain_id(1, 3) as b,
        rosenv.reserve_domain_id(1, 3) as c,
    ):
        assert sorted({a, b, c}) == [1, 2, 3]
        with (
            pytest.raises(RuntimeError, match="every ROS domain id"),
            rosenv.reserve_domain_id(1, 3),
        ):
            pass
    with rosenv.reserve_domain_id(1, 1) as d:
        assert d == 1


def test_domain_id_range_from_the_environment(tmp_path, monkeypatch) -> None:
    """GEOTRUSS_DOMAIN_IDS partitions the ids between users of one machine; bad values name the
    valid form and range."""
    monkeypatch.setattr(rosenv, "_LOCK_DIR", tmp_path)
    assert rosenv.domain_id_range({}) == (1, 101)
    assert rosenv.domain_id_range({"GEOTRUSS_DOMAIN_IDS": " 40 - 42 "}) == (40, 42)
    monkeypatch.setenv("GEOTRUSS_DOMAIN_IDS", "40-41")
    with rosenv.reserve_domain_id() as a, rosenv.reserve_domain_id() as b:
        assert sorted((a, b)) == [40, 41]
    for bad in ("40", "a-b", "50-40", "0-300", "-5"):
        with pytest.raises(rosenv.RosEnvError, match="GEOTRUSS_DOMAIN_IDS must be LO-HI"):
            rosenv.domain_id_range({"GEOTRUSS_DOMAIN_IDS": bad})
