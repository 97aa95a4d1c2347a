"""``geotruss-hil-bridge-node``: the hardware bridge with its 25 modules emulated over MuJoCo.

    geotruss-hil-bridge-node [--scenario NAME] [--height H] [--settle-s S] [--stats FILE]
                             --ros-args --params-file hw_bridge.yaml -p interface:=virtual ...

The node is :class:`geotruss_hw.bridge_node.HwBridgeNode` (node name ``hw_bridge``, the same
parameters, ``emulate: true`` and ``interface: virtual`` required) whose in-process
:class:`~geotruss_hw.emulator.ModuleEmulator` is backed by a :class:`geotruss_sim.sim.TrussSim`
of the scenario (:class:`HilPhysics`).  Everything the controller gets about the truss's shape
goes over the virtual CAN bus: set-point frames out, encoder/force/wheel-speed feedback frames
in, member lengths from the encoders and node positions from the bridge's forward kinematics.

The emulated modules report through the sensor model (``sensor_model: true``, the bridge's
default: noise, bias, quantisation and one period of latency, :mod:`geotruss_hw.sensor_model`),
and ``/truss_state`` is the bridge's own state estimate (:mod:`geotruss_hw.bridge_estimation`):
pose in odom, wheel contacts, surfaces, loads and phase, each with its validity.  Nothing of the
sim's truth reaches it.

The truth is used only to judge: published on ``/sim/truth`` for the verdict and scored against
the estimate of each cycle (:class:`geotruss_experiments.hil_scoring.TruthScorer`, lag = the
sensor latency): the scores are in the statistics file (``state_estimation``).

Placement: a new ``/step_plan`` builds a fresh TrussSim (wall at the plan's step distance),
places it at the plan's start pose and settles it (``--settle-s``, the sim node's ``settle_s``)
in the executor thread, then swaps it in between two emulator ticks, so the emulated modules
never stop answering.

Timing: the ROS graph runs on the wall clock (no ``/clock``).  The emulator does not free-run in
its thread: the bridge's 50 Hz wall-clock timer steps it in lockstep, one period per bridge
cycle (emulator tick: take last period's set-points, step the physics 20 ms, send feedback;
then the bridge cycle).  So the physics runs in real time (real-time factor 1 at best; a late or
missed timer tick is not caught up, and the factor drops below 1 on a loaded machine), and the
bridge's supervision (heartbeat, feedback and command ages) runs on the modules' robot time, so a
descheduled process is not mistaken for silent modules.  ``/truss_state`` is stamped with the
wall clock (the controller's clock), ``/sim/truth`` with sim time.

``--stats FILE``: CAN statistics as JSON (every 5 s and at exit): frames on the bus by kind,
bits, measured bus load at the bit rate, bridge and emulator counters, fault events.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import threading
import time
from collections import Counter
from pathlib import Path
from typing import Any

import can
import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

from geotruss_core.param_schema import ParamError
from geotruss_core.step_plan import ActuatorCommandSample, StepPlan, TrussStateSample
from geotruss_experiments.hil_scoring import TruthScorer
from geotruss_hw.bridge_estimation import EstimationOutcome
from geotruss_hw.bridge_node import NODE_NAME, HwBridgeNode
from geotruss_hw.bridge_values import StateSample
from geotruss_hw.bus_load import frame_bits
from geotruss_hw.emulator import FloatArray, PhysicsSample
from geotruss_hw.errors import ConfigError
from geotruss_hw.fault_events import FaultEvent
from geotruss_hw.protocol import (
    ENABLE_BASE,
    ESTOP_ID,
    FEEDBACK_BASE,
    HEARTBEAT_BASE,
    SETPOINT_BASE,
)
from geotruss_msgs.msg import StepPlan as StepPlanMsg
from geotruss_msgs.msg import TrussState
from geotruss_rclpy.msg_conversions import ConversionError, plan_from_msg, state_to_cdr

PROG = "geotruss-hil-bridge-node"
EXIT_UNSTABLE = 3
STATS_EVERY_S = 5.0
DIAG_EVERY = 10  # emulator steps between sim diagnostics (5 Hz, as the sim node)
LATCHED = QoSProfile(
    depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
)

# CAN ids by function (geotruss_hw.protocol / geotruss.dbc).
_KINDS = (
    (ESTOP_ID, ESTOP_ID + 1, "estop"),
    (ENABLE_BASE, SETPOINT_BASE, "enable"),
    (SETPOINT_BASE, FEEDBACK_BASE, "setpoint"),
    (FEEDBACK_BASE, FEEDBACK_BASE + 0x80, "feedback"),
    (HEARTBEAT_BASE, HEARTBEAT_BASE + 0x80, "heartbeat"),
)


def frame_kind(arbitration_id: int) -> str:
    for lo, hi, name in _KINDS:
        if lo <= arbitration_id < hi:
            return name
    return "other"


class HilPhysics:
    """Emulator physics backend over a TrussSim; thread-safe swap of a re-placed sim."""

    def __init__(self, scenario: Any, settle_s: float = 1.0) -> None:
        from geotruss_sim.sim import TrussSim

        self.scenario = scenario
        self.settle_s = float(settle_s)
        self.sim = TrussSim(scenario)
        self.sim.reset(None, self.settle_s)
        self._lock = threading.Lock()
        self._pending: Any = None
        self._truth: TrussStateSample = self.sim.state()
        self._diag: Any = self.sim.diagnostics()
        self.placed = False
        self.steps = 0
        self.error: str | None = None
        self.plan_time = math.nan  # sim time when the placed sim took over

    def prepare(self, plan: StepPlan) -> float:
        """Build, place and settle a sim at the plan's start pose (caller's thread); it takes
        over at the next emulator tick.  Returns the wall time spent [s]."""
        from geotruss_sim.sim import TrussSim

        t0 = time.monotonic()
        sc = self.scenario
        if abs(plan.step_distance - sc.wall_x) > 1e-9:
            sc = sc.with_(wall_x=plan.step_distance)
        sim = TrussSim(sc)
        sim.data.time = self.sim.time
        sim.reset_to_plan(plan, self.settle_s)
        with self._lock:
            self._pending = sim
        return time.monotonic() - t0

    def __call__(self, rates: FloatArray, speeds: FloatArray, dt: float) -> PhysicsSample:
        from geotruss_sim.errors import SimError

        with self._lock:
            if self._pending is not None:
                self.sim, self._pending = self._pending, None
                self.placed = True
                self.plan_time = self.sim.time
        sim = self.sim
        if self.error is None:
            try:
                sim.step(ActuatorCommandSample(sim.time, rates.copy(), speeds.copy(), False), dt)
                st = sim.state()
            except SimError as err:
                self.error = str(err)
                st = self._truth
        else:
            st = self._truth
        diag = sim.diagnostics() if self.steps % DIAG_EVERY == 0 else None
        with self._lock:
            self._truth = st
            self.steps += 1
            if diag is not None:
                self._diag = diag
        return PhysicsSample(
            np.asarray(st.lengths, dtype=float),
            np.asarray(st.rates, dtype=float),
            np.asarray(st.forces, dtype=float),
            np.asarray(st.wheel_speeds, dtype=float),
        )

    def truth(self) -> TrussStateSample:
        with self._lock:
            return self._truth

    def diagnostics(self) -> Any:
        """The sim's :class:`~geotruss_sim.sim.SimDiagnostics`, taken every DIAG_EVERY steps in
        the emulator thread (MuJoCo data must not be read while it steps)."""
        with self._lock:
            return self._diag

    def time(self) -> float:
        return float(self.truth().stamp)


class HilBridgeNode(HwBridgeNode):
    """HwBridgeNode whose emulated modules are backed by :class:`HilPhysics` (module docstring)."""

    def __init__(self, physics: HilPhysics, stats_path: Path | None = None, **kwargs: Any):
        self.hil = physics
        self.stats_path = stats_path
        self.events: list[dict[str, Any]] = []
        self.event_counts: Counter[str] = Counter()
        self.frames: Counter[str] = Counter()
        self.bits_nominal = 0
        self.bits_worst = 0
        self.scorer = TruthScorer(lag=0)
        self.wall0 = time.monotonic()
        self.sim0 = physics.time()
        self._sniffer: can.BusABC | None = None
        self._plan_key: Any = None
        self._last_stats = 0.0
        self.exit_code = 0
        self._t_now = 0.0
        super().__init__(physics=physics, **kwargs)
        if not self._values["emulate"] or self._values["interface"] != "virtual":
            raise ConfigError(f"{PROG} needs emulate: true and interface: virtual")
        self._truth_pub = self.create_publisher(TrussState, "sim/truth", QoSProfile(depth=10))
        self._simdiag_pub = self.create_publisher(
            Float64MultiArray, "sim/diagnostics", QoSProfile(depth=10)
        )
        self.create_subscription(StepPlanMsg, "step_plan", self._on_plan, LATCHED)
        self.create_timer(0.2, self._slow_tick)

    # -- bus sniffing (statistics) ----------------------------------------------------------

    def on_configure(self, state: Any) -> Any:
        ret = super().on_configure(state)
        if self.emulator is not None:
            sensors = self.emulator.config.sensors
            self.scorer = TruthScorer(lag=0 if sensors is None else sensors.latency_periods)
            self.emulator.stop()  # no free-running thread: stepped in lockstep by _tick
            if self._sniffer is None:
                self._sniffer = can.Bus(interface="virtual", channel=self._values["channel"])
            self.wall0, self.sim0 = time.monotonic(), self.hil.time()
        return ret

    def _now(self) -> float:
        """Bridge time: the emulated modules' (robot) time, so supervision judges the bus in
        robot time and a stalled process does not look like silent modules."""
        emu = self.emulator
        if emu is not None:
            self._t_now = max(self._t_now, float(emu.time))
        return self._t_now

    def _drain_sniffer(self) -> None:
        bus = self._sniffer
        if bus is None:
            return
        for _ in range(100000):
            msg = bus.recv(timeout=0.0)
            if msg is None:
                return
            self.frames[frame_kind(int(msg.arbitration_id))] += 1
            self.bits_nominal += frame_bits(int(msg.dlc), False)
            self.bits_worst += frame_bits(int(msg.dlc), True)

    def _tick(self) -> None:
        # One period of the bus: the modules take the set-points sent last period, move the
        # physics by one period and send feedback; then the bridge cycles (receive feedback,
        # supervise, send new set-points, publish the state).
        if self.emulator is not None and self.bridge is not None:
            self.emulator.step(self.bridge.config.period)
        super()._tick()
        self._drain_sniffer()

    # -- plan: place the robot --------------------------------------------------------------

    def _on_plan(self, msg: StepPlanMsg) -> None:
        key = (msg.cache_key, msg.header.stamp.sec, msg.header.stamp.nanosec, msg.target_height)
        if key == self._plan_key:
            return
        try:
            plan = plan_from_msg(msg)
        except ConversionError as err:
            self.get_logger().error(f"rejected step plan: {err}")
            return
        self._plan_key = key
        wall = self.hil.prepare(plan)
        self.get_logger().info(
            f"plan received (H={plan.target_height:.3f} m): robot placed at its start pose and "
            f"settled for {self.hil.settle_s:g} s (took {wall:.2f} s of wall time)"
        )

    # -- state: the bridge's estimate out, the truth to the judge only ------------------------

    def _state_msg(self, s: StateSample, estimation: EstimationOutcome | None) -> bytes:
        out = super()._state_msg(s, estimation)
        if self.hil.placed:
            truth = self.hil.truth()
            # stamped with sim (robot) time: the verdict's times are robot times, as in the
            # sim runs, and the runner's real-time factor is sim time over wall time
            self._truth_pub.publish(state_to_cdr(truth, str(self._values["frame_id"])))
            bridge = self.bridge
            if estimation is not None and bridge is not None and bridge.estimation.started:
                self.scorer.add(truth, estimation)
        return out

    def _handle_events(self, events: Any) -> None:
        for ev in events:
            self._note_event(ev)
        super()._handle_events(events)

    def _note_event(self, ev: FaultEvent) -> None:
        self.event_counts[str(ev.code)] += 1
        if len(self.events) < 200:
            self.events.append(
                {
                    "wall_s": round(time.monotonic() - self.wall0, 3),
                    "code": str(ev.code),
                    "severity": ev.severity.name,
                    "latched": bool(ev.latched),
                    "text": ev.describe(),
                }
            )

    # -- slow work ---------------------------------------------------------------------------

    def _slow_tick(self) -> None:
        d = self.hil.diagnostics()
        from geotruss_sim.sim import diagnostics_vector

        data = diagnostics_vector(d)
        self._simdiag_pub.publish(Float64MultiArray(data=data))
        if self.hil.error is not None:
            self.get_logger().fatal(f"simulation unstable: {self.hil.error}")
            self.exit_code = EXIT_UNSTABLE
            self.write_stats()
            raise SystemExit(EXIT_UNSTABLE)
        now = time.monotonic()
        if now - self._last_stats >= STATS_EVERY_S:
            self._last_stats = now
            self.write_stats()

    def stats(self) -> dict[str, Any]:
        wall = time.monotonic() - self.wall0
        bitrate = int(self._values["bitrate"])
        emu = self.emulator
        bridge = self.bridge
        sim_dt = self.hil.time() - self.sim0
        status = bridge.status(time.monotonic()) if bridge is not None else None
        return {
            "wall_s": wall,
            "sim_s": sim_dt,
            "real_time_factor": sim_dt / wall if wall > 0 else None,
            "physics_steps": self.hil.steps,
            "bitrate": bitrate,
            "frames": dict(self.frames),
            "frames_total": int(sum(self.frames.values())),
            "frames_per_s": sum(self.frames.values()) / wall if wall > 0 else None,
            "bits_nominal": self.bits_nominal,
            "bits_worst_case_stuffing": self.bits_worst,
            "bus_load": self.bits_nominal / wall / bitrate if wall > 0 else None,
            "bus_load_worst_case_stuffing": self.bits_worst / wall / bitrate if wall > 0 else None,
            # per second of robot time: the load the bus carries when the loop runs in real time
            # (the per-wall-second figures are diluted when the real-time factor is below 1)
            "bus_load_robot_time": self.bits_nominal / sim_dt / bitrate if sim_dt > 0 else None,
            "bus_load_robot_time_worst_case_stuffing": (
                self.bits_worst / sim_dt / bitrate if sim_dt > 0 else None
            ),
            "bridge_counters": dict(bridge.counters) if bridge is not None else {},
            "bridge_cycles": self.cycles,
            "emulator": {}
            if emu is None
            else {
                "steps": emu.steps,
                "tx_frames": emu.tx_frames,
                "rx_frames": emu.rx_frames,
                "tx_errors": emu.tx_errors,
                "rx_errors": emu.rx_errors,
                "estop_frames": emu.estop_frames,
            },
            "fault_event_counts": dict(self.event_counts),
            "fault_events": self.events,
            "latched_now": [] if status is None else [e.describe() for e in status.latched],
            "warnings_now": [] if status is None else [e.describe() for e in status.warnings],
            "state_estimation": self.scorer.summary(),
            "sensor_model": bool(self._values["sensor_model"]),
            "sensor_seed": int(self._values["sensor_seed"]),
            "placed": self.hil.placed,
            "sim_error": self.hil.error,
        }

    def write_stats(self) -> None:
        if self.stats_path is None:
            return
        try:
            self._drain_sniffer()
            text = json.dumps(self.stats(), indent=1, default=float)
            tmp = self.stats_path.with_suffix(".tmp")
            tmp.parent.mkdir(parents=True, exist_ok=True)
            tmp.write_text(text + "\n")
            tmp.replace(self.stats_path)
        except (OSError, ValueError) as err:
            self.get_logger().warning(f"could not write {self.stats_path}: {err}")

    def shutdown_hardware(self) -> None:
        self.write_stats()
        super().shutdown_hardware()
        if self._sniffer is not None:
            self._sniffer.shutdown()
            self._sniffer = None


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default=None, help="scenario in geotruss_sim scenarios.yaml")
    ap.add_argument("--height", type=float, default=None, help="step height H [m]")
    ap.add_argument("--settle-s", type=float, default=1.0, help="settling after placement [s]")
    ap.add_argument("--stats", type=Path, default=None, help="write CAN statistics (JSON) here")
    return ap


def main(argv: list[str] | None = None) -> int:
    from geotruss_sim.errors import ScenarioError, SimError
    from geotruss_sim.scenarios import get_scenario

    raw = list(sys.argv[1:] if argv is None else argv)
    ros_args = raw[raw.index("--ros-args") :] if "--ros-args" in raw else []
    own = raw[: len(raw) - len(ros_args)]
    args = build_parser().parse_args(own)
    try:
        scenario = get_scenario(args.scenario, args.height)
        physics = HilPhysics(scenario, args.settle_s)
    except (ScenarioError, SimError) as err:
        print(f"{PROG}: {err}", file=sys.stderr)
        return 2
    rclpy.init(args=[sys.argv[0], *ros_args])
    node: HilBridgeNode | None = None
    code = 0
    try:
        node = HilBridgeNode(physics, args.stats)
        if node.start_error is not None:
            print(f"{NODE_NAME}: {node.start_error}", file=sys.stderr)
            code = 1
        else:
            node.get_logger().info(
                f"HIL: scenario '{scenario.name}' H={scenario.height:.3f} m behind the CAN bus "
                "(emulated modules stepping MuJoCo in real time)"
            )
            rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SystemExit as exc:
        code = int(exc.code or 0)
    except (ParamError, ConfigError) as err:
        print(f"{NODE_NAME}: bad parameter: {err}", file=sys.stderr)
        code = 2
    except Exception:
        # SIGINT invalidates the context while a timer callback publishes ("publisher's context
        # is invalid"): that is the ordinary shutdown, not a failure
        if node is None or node.context.ok():
            raise
    finally:
        if node is not None:
            node.shutdown_hardware()
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
