"""A short sim run records sensor_msgs/JointState and TF beside TrussState, and rosbags reads them
back from the bag directory with the values of the states they came from.

Processes (own ROS domain, localhost): the MuJoCo sim node, geotruss-state-publisher, the
recorder with its default topics (recorder.yaml), and a driver that answers every state with
the wheels at -1 rad/s (rolling backwards, away from the step) and one member
extending, so that the wheel angles and the shape move.  The driver starts once the recorder
has a state (DDS discovery of the sim by the recorder can take seconds), and every state it
answered must be in the bag.
"""

from __future__ import annotations

import json
import re
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from proc_helpers import Proc, wait_for

from geotruss_core.truss.frames import JOINT_NAMES, NODE_FRAMES
from geotruss_core.truss.geometry import MEMBERS, WHEEL_RADIUS

pytestmark = pytest.mark.slow

BIN = Path(sys.executable).parent
HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
STATES = 150  # driven states: 3 s of sim time
WHEEL_SPEED = -1.0  # rad/s: backwards (the source scenario starts with the front at the wall)


def _quat_matrix(q: object) -> np.ndarray:
    x, y, z, w = q.x, q.y, q.z, q.w  # type: ignore[attr-defined]
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _stamp(h: object) -> int:
    return int(h.stamp.sec) * 1_000_000_000 + int(h.stamp.nanosec)  # type: ignore[attr-defined]


def _read(bag_dir: Path) -> tuple[dict[str, list], dict[str, str], dict[str, str]]:
    """Messages per topic, types and type hashes, decoded by rosbags from the bag's own
    schemas only."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.EMPTY)
    msgs: dict[str, list] = {}
    types: dict[str, str] = {}
    hashes: dict[str, str] = {}
    with Reader(bag_dir) as reader:
        for conn in reader.connections:
            types[conn.topic], hashes[conn.topic] = conn.msgtype, conn.digest
            store.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
        for conn, _, raw in reader.messages():
            msgs.setdefault(conn.topic, []).append(store.deserialize_cdr(raw, conn.msgtype))
    return msgs, types, hashes


def test_a_sim_run_records_joint_states_and_tf_of_its_truss_states(
    ros_env: dict[str, str], spawn: Callable[..., Proc], tmp_path: Path
) -> None:
    env = {**ros_env, "MUJOCO_GL": "egl"}
    runs = tmp_path / "runs"
    rec = spawn(
        "recorder",
        [
            str(BIN / "geotruss-recorder-node"),
            "--ros-args",
            "--params-file",
            str(REPO / "geotruss_recording" / "config" / "recorder.yaml"),
            "-p",
            f"output:={runs}",
            "-p",
            "publish_markers:=false",
            "-p",
            "log_period_s:=0.2",
        ],
        env,
    )
    pub = spawn(
        "state_publisher",
        [
            str(BIN / "geotruss-state-publisher"),
            "--ros-args",
            "--params-file",
            str(REPO / "geotruss_recording" / "config" / "state_publisher.yaml"),
        ],
        env,
    )
    rec.wait_output("recording", 30.0)
    sim = spawn(
        "sim",
        [
            str(BIN / "geotruss-sim-node"),
            "--ros-args",
            "-r",
            "__node:=sim",
            "-p",
            "wait_for_plan:=false",
            "-p",
            "real_time_factor:=1.0",
            "-p",
            "status_period_s:=0.0",
        ],
        env,
    )
    wait_for(lambda: re.search(r"/truss_state=[1-9]", rec.text()) is not None, 60.0, "a state")
    driver = spawn(
        "driver",
        [
            sys.executable,
            str(HERE / "nodes" / "wheel_driver.py"),
            "--states",
            str(STATES),
            "--wheel-speed",
            str(WHEEL_SPEED),
        ],
        env,
    )
    assert driver.wait(120.0) == 0, driver.text()
    result = json.loads(driver.text().split("RESULT ")[-1])
    answered, driven = result["answered"], result["stamps_ns"]
    for proc in (sim, pub, rec):  # sources first, so the recorder gets everything in flight
        proc.interrupt()
        assert proc.wait(30.0) == 0, proc.text()

    (bag_dir,) = [p for p in runs.iterdir() if p.is_dir()]
    msgs, types, hashes = _read(bag_dir)
    assert types["/joint_states"] == "sensor_msgs/msg/JointState"
    assert types["/tf"] == types["/tf_static"] == "tf2_msgs/msg/TFMessage"
    # our tf2_msgs build is upstream's type: the hash equals the one rosbags knows for Jazzy
    from rosbags.typesys import Stores, get_typestore

    jazzy = get_typestore(Stores.ROS2_JAZZY)
    assert hashes["/tf"] == jazzy.hash_rihs01("tf2_msgs/msg/TFMessage")
    assert hashes["/joint_states"] == jazzy.hash_rihs01("sensor_msgs/msg/JointState")

    states = {_stamp(m.header): m for m in msgs["/truss_state"]}
    joints = {_stamp(j.header): j for j in msgs["/joint_states"]}
    tfs = {_stamp(tf.transforms[0].header): tf for tf in msgs["/tf"]}
    assert answered == STATES == len(driven)
    assert set(driven) <= set(states), sorted(set(driven) - set(states))[:5]
    # one JointState and one TFMessage per state: none lost while driven, none doubled, and
    # none stamped where the sim published no state (each bag topic starts when the recorder
    # discovered its publisher, so only the span of the recorded states is compared)
    assert len(joints) == len(msgs["/joint_states"]) and len(tfs) == len(msgs["/tf"])
    for derived in (joints, tfs):
        assert set(driven) <= set(derived), sorted(set(driven) - set(derived))[:5]
        inside = {t for t in derived if min(states) <= t <= max(states)}
        assert inside <= set(states), sorted(inside - set(states))[:5]
    assert "/tf_static" not in msgs  # no fixed frames

    gaps = []
    for stamp in driven:
        j, tf, s = joints[stamp], tfs[stamp], states[stamp]
        assert list(j.name) == list(JOINT_NAMES)
        assert len(j.name) == 25 and j.name[10] == "member_FL_MB" and j.name[21] == "wheel_FL"
        np.testing.assert_array_equal(j.position[:21], s.lengths)
        np.testing.assert_array_equal(j.velocity[:21], s.rates)
        np.testing.assert_array_equal(j.effort[:21], s.forces)
        np.testing.assert_array_equal(j.velocity[21:], s.wheel_speeds)
        assert np.all(np.isnan(j.effort[21:]))
        # TF: odom -> base_link -> node_<N> reproduces the state's node positions
        base = tf.transforms[0]
        assert (base.header.frame_id, base.child_frame_id) == ("odom", "base_link")
        assert [t.child_frame_id for t in tf.transforms[1:]] == list(NODE_FRAMES)
        assert {t.header.frame_id for t in tf.transforms[1:]} == {"base_link"}
        rot = _quat_matrix(base.transform.rotation)
        org = np.array([getattr(base.transform.translation, a) for a in "xyz"])
        local = np.array(
            [[getattr(t.transform.translation, a) for a in "xyz"] for t in tf.transforms[1:]]
        )
        nodes = local @ rot.T + org
        want = np.array([[p.x, p.y, p.z] for p in s.nodes])
        np.testing.assert_allclose(nodes, want, atol=1e-9)
        # the frames' distances are the members' lengths (the sim's pin-to-pin lengths)
        d = np.linalg.norm(local[MEMBERS[:, 0]] - local[MEMBERS[:, 1]], axis=1)
        gaps.append(float(np.max(np.abs(d - np.asarray(s.lengths)))))
        # flat ground: base_link is level, at axle height
        assert rot[2, 2] > 0.99 and org[2] == pytest.approx(WHEEL_RADIUS, abs=0.01)
    assert max(gaps) < 1e-3, max(gaps)

    # over the driven states, the wheel angles are the speeds' integral, and roll the base
    # forward by r * angle
    first, last = joints[min(driven)], joints[max(driven)]
    tf0, tf1 = tfs[min(driven)], tfs[max(driven)]
    angle = float(np.mean(np.asarray(last.position[21:]) - np.asarray(first.position[21:])))
    t = (_stamp(last.header) - _stamp(first.header)) * 1e-9
    assert angle == pytest.approx(WHEEL_SPEED * t, rel=0.2), (angle, t)
    x0 = tf0.transforms[0].transform.translation.x
    x1 = tf1.transforms[0].transform.translation.x
    assert x1 - x0 == pytest.approx(WHEEL_RADIUS * angle, rel=0.1)
    # the extending member grew in JointState as in TrussState
    k = JOINT_NAMES.index("member_FT_ML")
    assert last.position[k] - first.position[k] > 0.005
    print(
        f"\n{len(driven)} driven states, each with its JointState and TF, over {t:.2f} s of sim "
        f"time ({len(states)} states, {len(joints)} JointState, {len(tfs)} TF recorded); "
        f"wheel angle {angle:.3f} rad, base moved {x1 - x0:.4f} m (r*angle "
        f"{WHEEL_RADIUS * angle:.4f} m); |frame distance - length| max {max(gaps) * 1e6:.2f} um"
    )
