"""The hw_bridge lifecycle node, in-process (own rclpy Context) and as a separate process.

The emulated modules run inside the node's process (``emulate: true``), on a virtual bus.
DDS stays on localhost with a reserved domain id per test.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time
import uuid
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

from geotruss_core import ros_environment as rosenv
from geotruss_core.param_schema import ParamError
from geotruss_core.truss.geometry import nominal_nodes
from geotruss_hw.bridge_node import HwBridgeNode
from geotruss_hw.emulator import EmulatedFault
from geotruss_hw.protocol import MEMBER_NODE_IDS, ModuleState
from geotruss_msgs.msg import ActuatorCommand, TrussState


@pytest.fixture
def domain_id() -> Iterator[int]:
    with rosenv.reserve_domain_id() as n:
        yield n


class Graph:
    """The bridge node and a test node (publisher, subscribers, clients) in one Context."""

    def __init__(self, domain_id: int, **overrides: Any) -> None:
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        params: dict[str, Any] = {
            "interface": "virtual",
            "channel": f"node-{uuid.uuid4().hex}",
            "emulate": True,
            # exact feedback: these tests check the bridge against the modules' encoders (the
            # sensor model's errors are tests/hw_estimation/test_bridge_estimation.py's)
            "sensor_model": False,
            # Threads and timers on a loaded 2-core CI machine: 0.5 s before a module is silent.
            "heartbeat_timeout_periods": 25,
            "feedback_timeout_periods": 25,
        }
        params.update(overrides)
        self.bridge = HwBridgeNode(
            context=self.ctx,
            parameter_overrides=[Parameter(k, value=v) for k, v in params.items()],
        )
        self.test = Node("hw_test", context=self.ctx)
        self.cmd_pub = self.test.create_publisher(ActuatorCommand, "actuator_command", 10)
        self.states: list[TrussState] = []
        self.diags: list[DiagnosticArray] = []
        self.test.create_subscription(TrussState, "truss_state", self.states.append, 50)
        self.test.create_subscription(DiagnosticArray, "diagnostics", self.diags.append, 50)
        self.estop = self.test.create_client(Trigger, "emergency_stop")
        self.reset = self.test.create_client(Trigger, "hw_bridge/reset")
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.bridge)
        self.executor.add_node(self.test)
        self.rate = 0.0
        self.command_on = False
        self.test.create_timer(0.02, self._publish_command)

    def _publish_command(self) -> None:
        if not self.command_on:
            return
        msg = ActuatorCommand()
        msg.member_rates = np.full(21, self.rate)
        msg.wheel_speeds = np.full(4, 1.0)
        self.cmd_pub.publish(msg)

    def spin_until(self, predicate: Callable[[], bool], timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)
            if predicate():
                return
        raise AssertionError(f"condition not met within {timeout} s")

    def spin_for(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)

    def call(self, client: Any, timeout: float = 5.0) -> Any:
        assert client.wait_for_service(timeout_sec=timeout)
        future = client.call_async(Trigger.Request())
        self.spin_until(future.done, timeout)
        return future.result()

    def diag_with(self, level: bytes, text: str) -> bool:
        return any(
            st.level == level and text in (st.message + " ".join(v.value for v in st.values))
            for arr in self.diags
            for st in arr.status
        )

    def close(self) -> None:
        self.bridge.shutdown_hardware()
        self.executor.shutdown()
        self.bridge.destroy_node()
        self.test.destroy_node()
        rclpy.try_shutdown(context=self.ctx)


@pytest.fixture
def graph(domain_id: int) -> Iterator[Graph]:
    g = Graph(domain_id)
    yield g
    g.close()


def test_node_publishes_truss_state_from_emulated_feedback(graph: Graph) -> None:
    assert graph.bridge.start_error is None
    assert graph.bridge.emulator is not None
    # Without commands the state is published (modules holding).
    graph.spin_until(lambda: len(graph.states) >= 5, 5.0)
    emu = graph.bridge.emulator
    start = graph.states[-1]
    assert np.allclose(start.lengths, emu.lengths(), atol=1e-5)
    assert start.phase == TrussState.PHASE_UNKNOWN and not any(start.wheel_contact)
    nodes = np.array([[p.x, p.y, p.z] for p in start.nodes])
    assert np.allclose(nodes, nominal_nodes(), atol=1e-4)  # FK of the nominal lengths
    # Commands drive the emulated members; the state follows the encoders.
    graph.rate = 0.005
    graph.command_on = True
    n0 = len(graph.states)
    graph.spin_until(lambda: len(graph.states) >= n0 + 40, 5.0)
    last = graph.states[-1]
    assert np.all(np.asarray(last.lengths) > np.asarray(start.lengths) + 0.002)
    assert np.allclose(last.rates, 0.005, atol=1e-4)
    assert np.allclose(last.wheel_speeds, 1.0, atol=0.05)
    assert np.allclose(last.lengths, emu.lengths(), atol=0.001)  # a few periods of lag
    # Commands stop: the modules are told to hold within a few periods.
    graph.command_on = False
    graph.spin_for(0.3)
    assert not any(emu.moving(n) for n in MEMBER_NODE_IDS)
    assert graph.diag_with(DiagnosticStatus.WARN, "command_timeout")


def test_node_emergency_stop_silent_module_and_reset(graph: Graph) -> None:
    graph.rate = 0.003
    graph.command_on = True
    graph.spin_until(lambda: len(graph.states) >= 10, 5.0)
    emu = graph.bridge.emulator
    assert emu is not None and emu.moving(1)
    res = graph.call(graph.estop)
    assert res.success, res.message
    graph.spin_for(0.2)
    assert all(emu.state_of(n) == ModuleState.ESTOP for n in MEMBER_NODE_IDS)
    assert graph.diag_with(DiagnosticStatus.ERROR, "estop")
    res = graph.call(graph.reset)
    assert res.success, res.message
    graph.spin_for(0.3)
    assert emu.moving(1)
    # A module falls silent: fault published, every module told to hold, node alive.
    emu.inject(9, EmulatedFault.SILENT)
    graph.spin_until(lambda: graph.diag_with(DiagnosticStatus.ERROR, "module_silent"), 5.0)
    graph.spin_for(0.1)
    assert not any(emu.moving(n) for n in MEMBER_NODE_IDS)
    res = graph.call(graph.reset)
    assert not res.success and "silent" in res.message
    cycles = graph.bridge.cycles
    graph.spin_for(0.3)
    assert graph.bridge.cycles > cycles + 5


def test_node_parameters_are_checked(graph: Graph) -> None:
    node = graph.bridge
    bad = [
        Parameter("rate_hz", value=5000.0),
        Parameter("rate_hz", value="fast"),
        Parameter("bitrate", value=123),
        Parameter("member_rate_max", value=0.5),
        Parameter("reopen_backoff_max", value=0.01),  # < reopen_backoff_min
    ]
    for p in bad:
        result = node.set_parameters([p])[0]
        assert not result.successful, p.name
        assert p.name in result.reason or "type" in result.reason, result.reason
    ok = node.set_parameters([Parameter("member_rate_max", value=0.004)])[0]
    assert ok.successful, ok.reason
    assert node.bridge is not None and node.bridge.config.member_rate_max == 0.004


def test_node_rejects_bad_override(domain_id: int) -> None:
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    try:
        with pytest.raises(ParamError, match="heartbeat_timeout_periods"):
            HwBridgeNode(
                context=ctx, parameter_overrides=[Parameter("heartbeat_timeout_periods", value=1)]
            )
        node = HwBridgeNode(
            context=ctx,
            parameter_overrides=[
                Parameter("interface", value="socketcan"),
                Parameter("channel", value="vcan_missing"),
            ],
        )
        assert node.start_error is not None and "cannot open CAN bus" in node.start_error
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_node_physics_parameter(domain_id: int) -> None:
    """``physics: module:factory`` backs the emulated modules (the hardware-in-the-loop hook)."""
    g = Graph(domain_id, physics="hw_rig:loaded_physics")
    try:
        assert g.bridge.start_error is None, g.bridge.start_error
        g.spin_until(lambda: len(g.states) >= 3, 5.0)
        assert np.allclose(g.states[-1].forces, -12.5)
    finally:
        g.close()
    g = Graph(domain_id, physics="no_such_module:factory")
    try:
        assert g.bridge.start_error is not None and "no_such_module" in g.bridge.start_error
        assert g.bridge.bridge is None
    finally:
        g.close()


def test_node_lifecycle_transitions(graph: Graph) -> None:
    node = graph.bridge
    graph.command_on = True
    graph.rate = 0.003
    graph.spin_until(lambda: len(graph.states) >= 5, 5.0)
    emu = node.emulator
    assert emu is not None
    node.trigger_deactivate()
    graph.spin_for(0.1)
    assert all(emu.state_of(n) == ModuleState.DISABLED for n in MEMBER_NODE_IDS)
    assert not any(emu.moving(n) for n in MEMBER_NODE_IDS)
    node.trigger_cleanup()
    assert node.bridge is None and node.emulator is None
    n = len(graph.states)
    graph.spin_for(0.1)
    assert len(graph.states) == n  # nothing published while unconfigured
    node.trigger_configure()
    node.trigger_activate()
    graph.spin_until(lambda: len(graph.states) >= n + 10, 5.0)
    assert node.emulator is not None and node.emulator.moving(1)


def test_node_process_sigint(domain_id: int) -> None:
    """The console-script entry point as its own process: publishes, stops cleanly on SIGINT,
    exits non-zero with the reason on a bad parameter."""
    env = rosenv.ros_env(domain_id=domain_id)
    args = [sys.executable, "-m", "geotruss_hw.bridge_node", "--ros-args"]
    emulated = ["-p", "interface:=virtual", "-p", "emulate:=true", "-p", "channel:=proc"]
    proc = subprocess.Popen(
        args + emulated, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    try:
        node = Node("hw_test_listener", context=ctx)
        got: list[TrussState] = []
        node.create_subscription(TrussState, "truss_state", got.append, 10)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        deadline = time.monotonic() + 15.0
        while len(got) < 10 and time.monotonic() < deadline and proc.poll() is None:
            executor.spin_once(timeout_sec=0.05)
        assert len(got) >= 10, "no /truss_state from the bridge process"
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=10)
    assert proc.returncode == 0, out
    assert "active: cycling at 50 Hz" in out
    bad = subprocess.run(
        args + ["-p", "stuck_fraction:=2.0"], env=env, capture_output=True, text=True, timeout=30
    )
    assert bad.returncode == 2
    assert "stuck_fraction" in bad.stderr and "outside the valid range" in bad.stderr
