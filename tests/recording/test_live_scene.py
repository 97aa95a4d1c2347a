"""The live view's scene maths (ROS-free), its Foxglove messages and the committed layout."""

from __future__ import annotations

import json
import re
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from geotruss_core.truss.geometry import MEMBERS, WHEEL_AXLE_MEMBER, WHEEL_NODES, nominal_nodes
from geotruss_recording import live_layout
from geotruss_recording.live_foxglove import scene_update, timestamp
from geotruss_recording.live_scene import (
    COMPRESSION_RGBA,
    TENSION_RGBA,
    build_scene,
    force_rgba,
    segment_pose,
    state_record,
)
from geotruss_recording.markers import NEUTRAL_RGBA

REPO = Path(__file__).resolve().parents[2]
LAYOUT_FILE = REPO / "docs" / "foxglove" / "geotruss_run.json"
TRUSS_STATE_MSG = REPO / "geotruss_msgs" / "msg" / "TrussState.msg"


def _state(nodes: np.ndarray | None = None, forces: Any = None, **over: Any) -> SimpleNamespace:
    p = nominal_nodes() if nodes is None else nodes
    f = np.linspace(-50.0, 50.0, 21) if forces is None else forces  # within the 54 N scale
    fields = {
        "header": SimpleNamespace(
            stamp=SimpleNamespace(sec=12, nanosec=500_000_000), frame_id="world"
        ),
        "nodes": [SimpleNamespace(x=x, y=y, z=z) for x, y, z in p],
        "lengths": np.linalg.norm(p[MEMBERS[:, 0]] - p[MEMBERS[:, 1]], axis=1),
        "forces": np.asarray(f, dtype=float),
        "wheel_normal_forces": np.array([10.0, 20.0, 30.0, 40.0]),
        "axle_loads": np.array([30.0, 70.0]),
        "wheel_surface": [2, 2, 1, 1],
        "wheel_contact": [True] * 4,
        "phase": 1,
    }
    fields.update(over)
    return SimpleNamespace(**fields)


def _rotate(q: tuple[float, ...], v: np.ndarray) -> np.ndarray:
    x, y, z, w = q
    u = np.array([x, y, z])
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def test_force_colours_run_from_blue_through_grey_to_red_and_saturate() -> None:
    c = force_rgba([0.0, 54.0, -54.0, 27.0, 500.0, -500.0, np.nan], 54.0)
    assert c[0] == pytest.approx(NEUTRAL_RGBA)
    assert c[1] == pytest.approx(TENSION_RGBA) and c[2] == pytest.approx(COMPRESSION_RGBA)
    assert c[3] == pytest.approx(0.5 * (np.array(NEUTRAL_RGBA) + TENSION_RGBA))
    assert c[4] == pytest.approx(c[1]) and c[5] == pytest.approx(c[2])
    assert c[6] == pytest.approx(NEUTRAL_RGBA)
    with pytest.raises(ValueError, match="> 0 N"):
        force_rgba([1.0], 0.0)


def test_scene_geometry_follows_the_state() -> None:
    p = nominal_nodes() + np.array([0.3, -0.1, 0.05])  # moved truss: the scene moves with it
    plan = SimpleNamespace(target_height=0.12, step_distance=0.9)
    s = build_scene(_state(p), plan)
    lengths = np.linalg.norm(p[MEMBERS[:, 0]] - p[MEMBERS[:, 1]], axis=1)
    assert s.member_lengths == pytest.approx(lengths)
    assert s.hubs == pytest.approx(p) and s.wheel_centres == pytest.approx(p[list(WHEEL_NODES)])
    for w in range(4):  # each wheel's axle lies along its bottom member
        a, b = MEMBERS[WHEEL_AXLE_MEMBER[w]]
        d = (p[b] - p[a]) / np.linalg.norm(p[b] - p[a])
        assert s.wheel_axles[w] == pytest.approx(d)
    assert s.step is not None  # wall face at the plan's x, top at its height, on the ground
    assert s.step.centre[0] - 0.5 * s.step.size[0] == pytest.approx(0.9)
    assert s.step.centre[2] + 0.5 * s.step.size[2] == pytest.approx(0.12)
    assert s.step.centre[2] - 0.5 * s.step.size[2] == pytest.approx(0.0)
    assert (s.phase, s.phase_name, s.stamp_s) == (1, "FRONT_WALL", pytest.approx(12.5))
    # the most compressed member is the bluest, the most stretched the reddest
    assert int(np.argmax(s.member_rgba[:, 2] - s.member_rgba[:, 0])) == 0
    assert int(np.argmax(s.member_rgba[:, 0] - s.member_rgba[:, 2])) == 20
    assert build_scene(_state(), None).step is None
    assert build_scene(_state(), SimpleNamespace(target_height=0.0, step_distance=1.0)).step is None


def test_bad_states_are_refused_with_the_reason() -> None:
    with pytest.raises(ValueError, match="21 member forces"):
        build_scene(_state(forces=np.zeros(20)))
    short = _state()
    short.nodes = short.nodes[:8]
    with pytest.raises(ValueError, match="9 nodes"):
        build_scene(short)
    bad = nominal_nodes().copy()
    bad[3, 2] = np.nan
    with pytest.raises(ValueError, match="non-finite node"):
        build_scene(_state(nodes=bad))


def test_a_member_cylinder_spans_its_two_nodes() -> None:
    a, b = np.array([0.1, 0.2, 0.3]), np.array([0.5, -0.2, 0.9])
    centre, q, length = segment_pose(a, b)
    axis = _rotate(q, np.array([0.0, 0.0, 1.0]))
    assert centre + 0.5 * length * axis == pytest.approx(b)
    assert centre - 0.5 * length * axis == pytest.approx(a)


def test_state_record_uses_the_truss_state_field_names_and_nulls_for_nan() -> None:
    forces = np.linspace(-60.0, 60.0, 21)
    forces[4] = np.nan
    rec = state_record(_state(forces=forces))
    msg_fields = set(re.findall(r"^\S+\s+(\w+)", TRUSS_STATE_MSG.read_text(), re.M))
    plotted = set(rec) - {"phase_name"}
    assert plotted <= msg_fields, plotted - msg_fields
    assert rec["forces"][4] is None and rec["forces"][0] == pytest.approx(-60.0)
    assert rec["axle_loads"] == [30.0, 70.0]
    json.dumps(rec, allow_nan=False)  # valid JSON


def test_scene_update_holds_every_entity_and_encodes() -> None:
    s = build_scene(_state(), SimpleNamespace(target_height=0.1, step_distance=0.8))
    data = scene_update(s).encode()
    for entity in (b"members", b"hubs", b"wheels", b"phase", b"step", b"world"):
        assert entity in data
    no_step = scene_update(build_scene(_state())).encode()
    assert b"step" not in no_step
    t = timestamp(12.5)
    assert (t.sec, t.nsec) == (12, 500_000_000)


def test_the_committed_layout_is_the_generated_one_and_plots_truss_state_fields() -> None:
    assert LAYOUT_FILE.read_text() == live_layout.layout_json(), (
        "docs/foxglove/geotruss_run.json is stale: "
        ".venv/bin/python -m geotruss_recording.live_layout docs/foxglove/geotruss_run.json"
    )
    msg = TRUSS_STATE_MSG.read_text()
    sizes = {m[1]: int(m[0]) for m in re.findall(r"^\S+\[(\d+)\]\s+(\w+)", msg, re.M)}
    text = LAYOUT_FILE.read_text()
    for paths in live_layout.plotted_paths().values():
        for path in paths:
            assert f'"{path}"' in text
            field, index = re.fullmatch(r"/truss_state\.(\w+)\[(\d+)\]", path).groups()  # type: ignore[union-attr]
            assert int(index) < sizes[field], path
    layout = json.loads(text)
    assert layout["content"]["type"] == "split"
    assert '"/truss_scene"' in text and '"/truss_markers"' in text and ".phase" in text


def test_a_recorded_run_exports_to_the_live_views_channels(tmp_path: Path) -> None:
    pytest.importorskip("mcap_ros2")
    from mcap.reader import make_reader
    from recording_synth import state_dict, write_synthetic_run

    from geotruss_recording.live_export import export_run, main

    run = tmp_path / "run" / "run.mcap"
    run.parent.mkdir()
    write_synthetic_run(run, duration_s=4.0, rate_hz=50.0, height=0.12)
    s = export_run(run, rate_hz=10.0)
    assert s.path == tmp_path / "run_foxglove.mcap"
    assert s.states == 201 and s.scenes == 41  # 4 s of stamps at 10 Hz, both ends
    with open(s.path, "rb") as f:
        msgs: dict[str, list[Any]] = {}
        schemas: dict[str, str] = {}
        for schema, channel, message in make_reader(f).iter_messages():
            msgs.setdefault(channel.topic, []).append(message)
            schemas[channel.topic] = schema.name if schema else ""
    assert schemas["/truss_scene"] == "foxglove.SceneUpdate"
    assert len(msgs["/truss_scene"]) == len(msgs["/truss_state"]) == 41
    assert len(msgs["/controller_status"]) == s.statuses > 0
    last = json.loads(msgs["/truss_state"][-1].data)
    assert last["forces"] == pytest.approx(state_dict(4.0, 0.12)["forces"])
    assert msgs["/truss_state"][-1].log_time == 4_000_000_000 + msgs["/truss_state"][0].log_time
    assert b"step" in msgs["/truss_scene"][-1].data  # the recorded plan's step
    assert main([str(tmp_path / "nothing.mcap")]) == 2
