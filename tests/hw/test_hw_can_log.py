"""The bridge's CAN log (parameter ``can_log``): every frame that crossed the bus, in candump
format, read back with python-can's own reader.

The bridge runs in-process (own rclpy Context, reserved domain id) with the 25 emulated modules
on a virtual channel of its own, driven by commands for about two seconds.  What crossed the bus
is counted three ways: the bridge's transmit counter, the emulator's transmit counter, and a
sniffer bus the test opens on the channel before the bridge starts.
"""

from __future__ import annotations

import time
import uuid
from collections import Counter
from pathlib import Path

import can
import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from geotruss_core import ros_environment as rosenv
from geotruss_hw.bridge_node import HwBridgeNode
from geotruss_hw.can_log import CanTrafficLog
from geotruss_hw.errors import BusError
from geotruss_hw.protocol import FEEDBACK_BASE, HEARTBEAT_BASE
from geotruss_msgs.msg import ActuatorCommand


def _from_modules(fid: int) -> bool:
    """Frames the modules send: feedback 0x181.. and heartbeats 0x701.. (0x700 is the bridge's)."""
    return (
        FEEDBACK_BASE < fid < FEEDBACK_BASE + 0x80 or HEARTBEAT_BASE < fid < HEARTBEAT_BASE + 0x80
    )


def test_bridge_logs_every_frame_on_the_bus_in_candump_format(tmp_path: Path) -> None:
    channel = f"canlog-{uuid.uuid4().hex}"
    log_path = tmp_path / "run" / "can.log"
    sniffer = can.Bus(interface="virtual", channel=channel)
    t_open = time.time()
    with rosenv.reserve_domain_id() as domain_id:
        ctx = Context()
        rclpy.init(context=ctx, domain_id=domain_id)
        params = {
            "interface": "virtual",
            "channel": channel,
            "emulate": True,
            "heartbeat_timeout_periods": 25,
            "feedback_timeout_periods": 25,
            "can_log": str(log_path),
        }
        bridge = HwBridgeNode(
            context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()]
        )
        test = Node("can_log_test", context=ctx)
        pub = test.create_publisher(ActuatorCommand, "/actuator_command", 10)

        def command() -> None:
            msg = ActuatorCommand()
            msg.member_rates = np.full(21, 0.003)
            msg.wheel_speeds = np.full(4, 1.0)
            pub.publish(msg)

        test.create_timer(0.02, command)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(bridge)
        ex.add_node(test)
        try:
            assert bridge.start_error is None, bridge.start_error
            hw, emu, log = bridge.bridge, bridge.emulator, bridge.can_log
            assert hw is not None and emu is not None and log is not None
            end = time.monotonic() + 2.0
            while time.monotonic() < end:
                ex.spin_once(timeout_sec=0.01)
            bridge.shutdown_hardware()  # holds + disables the modules, closes bus and log
            t_closed = time.time()
            assert bridge.can_log is None
        finally:
            ex.shutdown()
            bridge.destroy_node()
            test.destroy_node()
            rclpy.try_shutdown(context=ctx)
    seen: Counter[int] = Counter()
    while (m := sniffer.recv(timeout=0.0)) is not None:
        seen[int(m.arbitration_id)] += 1
    sniffer.shutdown()

    text = log_path.read_text().splitlines()
    assert text and text[0].startswith("(") and "#" in text[0]  # candump -L: (time) iface id#data
    frames = list(can.LogReader(str(log_path)))
    logged = Counter(int(m.arbitration_id) for m in frames)
    assert logged == seen  # ids and counts of everything that crossed the bus
    assert sum(logged.values()) == log.frames == len(text)
    by_bridge = sum(n for fid, n in logged.items() if not _from_modules(fid))
    by_modules = sum(n for fid, n in logged.items() if _from_modules(fid))
    assert by_bridge == hw.counters["frames_tx"] > 100
    assert by_modules == emu.tx_frames >= hw.counters["frames_rx"] > 100
    stamps = np.array([m.timestamp for m in frames])
    # the file is in arrival order with the bus's stamps: the virtual bus stamps a frame in its
    # sender's thread before queueing it, so under load two threads' frames can arrive out of
    # stamp order (SocketCAN stamps on receipt); every stamp lies within the run
    assert t_open <= stamps.min() and stamps.max() <= t_closed
    assert stamps.max() - stamps.min() > 1.5
    # every frame keeps its payload length
    assert all(len(m.data) == m.dlc for m in frames)
    print(
        f"\ncan.log: {len(frames)} frames ({by_bridge} from the bridge, {by_modules} from the "
        f"modules) over {stamps.max() - stamps.min():.2f} s; {len(logged)} ids"
    )


def test_a_can_log_of_an_unknown_type_is_refused_naming_the_types(tmp_path: Path) -> None:
    with pytest.raises(BusError, match=r"\.log, \.asc, \.blf, \.csv"):
        CanTrafficLog(tmp_path / "can.txt", "virtual", "x")
