"""The live view across processes: a Foxglove WebSocket client (``websockets``, offering the
SDK's ``foxglove.sdk.v1`` subprotocol and the older ``foxglove.websocket.v1``) connects to
``geotruss-live-view-node`` in a namespace, fed by a stand-in robot in the same namespace, and
receives the 3D scene and the state channels."""

from __future__ import annotations

import asyncio
import json
import re
import struct
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

pytestmark = pytest.mark.slow

HERE = Path(__file__).resolve().parent
VENV_BIN = Path(sys.executable).parent
NAMESPACE = "/robot_live"
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
OP_MESSAGE_DATA = 0x01


class _Proc:
    def __init__(self, argv: list[str], env: dict[str, str], log: Path) -> None:
        self.log = log
        self._fh = open(log, "wb")  # noqa: SIM115 - closed in stop()
        self.p = subprocess.Popen(
            argv, env=env, stdout=self._fh, stderr=subprocess.STDOUT, start_new_session=True
        )

    def text(self) -> str:
        return self.log.read_text(errors="replace")

    def stop(self) -> int:
        if self.p.poll() is None:
            self.p.send_signal(2)  # SIGINT: a clean shutdown
            try:
                self.p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait(timeout=10)
        self._fh.close()
        return int(self.p.returncode)


@pytest.fixture
def graph(ros_env: dict[str, str], tmp_path: Path) -> Iterator[tuple[int, _Proc]]:
    """The stub robot and the live view (port 0: a free one), both in NAMESPACE."""
    ns = ["--ros-args", "-r", f"__ns:={NAMESPACE}"]
    stub = _Proc(
        [sys.executable, str(HERE / "recording_live_stub.py"), *ns], ros_env, tmp_path / "stub.log"
    )
    live = _Proc(
        [
            str(VENV_BIN / "geotruss-live-view-node"),
            *ns,
            "-p",
            "port:=0",
            "-p",
            "max_rate_hz:=50.0",
        ],
        ros_env,
        tmp_path / "live.log",
    )
    try:
        end = time.monotonic() + 30.0
        port = None
        while time.monotonic() < end and port is None:
            m = re.search(r"live view: ws://127\.0\.0\.1:(\d+)", live.text())
            port = int(m.group(1)) if m else None
            if live.p.poll() is not None:
                break
            time.sleep(0.05)
        assert port, live.text()
        yield port, live
    finally:
        stub.stop()
        live.stop()


async def _collect(port: int, topics: tuple[str, ...], want: int, timeout: float) -> dict[str, Any]:
    import websockets

    got: dict[str, list[bytes]] = {t: [] for t in topics}
    channels: dict[int, dict[str, Any]] = {}
    sub_topic: dict[int, str] = {}
    server_info: dict[str, Any] = {}
    async with websockets.connect(
        f"ws://127.0.0.1:{port}", subprotocols=SUBPROTOCOLS, max_size=None
    ) as ws:
        assert ws.subprotocol in SUBPROTOCOLS
        end = time.monotonic() + timeout
        while time.monotonic() < end and not all(len(v) >= want for v in got.values()):
            try:
                frame = await asyncio.wait_for(ws.recv(), timeout=max(0.1, end - time.monotonic()))
            except TimeoutError:
                break
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg.get("op") == "serverInfo":
                    server_info = msg
                elif msg.get("op") == "advertise":
                    subs = []
                    for ch in msg["channels"]:
                        channels[ch["id"]] = ch
                        if ch["topic"] in topics:
                            sid = len(sub_topic) + 1
                            sub_topic[sid] = ch["topic"]
                            subs.append({"id": sid, "channelId": ch["id"]})
                    if subs:
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            elif frame and frame[0] == OP_MESSAGE_DATA:
                sid, _log_time = struct.unpack_from("<IQ", frame, 1)
                got[sub_topic[sid]].append(bytes(frame[13:]))
    return {"server_info": server_info, "channels": channels, "messages": got}


def test_a_websocket_client_receives_the_scene_and_the_state_channels(
    graph: tuple[int, _Proc],
) -> None:
    port, live = graph
    topics = ("/truss_scene", "/truss_state", "/controller_status")
    r = asyncio.run(_collect(port, topics, want=5, timeout=30.0))
    assert NAMESPACE in r["server_info"].get("name", ""), r["server_info"]
    by_topic = {ch["topic"]: ch for ch in r["channels"].values()}
    assert by_topic["/truss_scene"]["schemaName"] == "foxglove.SceneUpdate"
    assert by_topic["/truss_state"]["encoding"] == "json"
    msgs = r["messages"]
    assert all(len(msgs[t]) >= 5 for t in topics), {t: len(v) for t, v in msgs.items()}

    # the state channel carries the stub robot's values under the TrussState field names
    state = json.loads(msgs["/truss_state"][-1])
    assert state["forces"] == pytest.approx([2.0 * j - 20.0 for j in range(21)])
    assert state["wheel_normal_forces"] == pytest.approx([10.0, 20.0, 30.0, 40.0])
    assert state["axle_loads"] == pytest.approx([30.0, 70.0])
    assert (state["phase"], state["phase_name"]) == (1, "FRONT_WALL")
    assert state["header"]["stamp"]["sec"] >= 0
    status = json.loads(msgs["/controller_status"][-1])
    assert (status["plan_phase"], status["progress"]) == (1, pytest.approx(0.5))

    # the scene (protobuf): every entity, the step from the latched plan, in the state's frame
    scene = msgs["/truss_scene"][-1]
    for entity in (b"members", b"hubs", b"wheels", b"phase", b"step", b"world"):
        assert entity in scene, entity
    assert b"phase FRONT_WALL" in scene
    assert live.p.poll() is None, live.text()
    assert live.stop() == 0, live.text()
