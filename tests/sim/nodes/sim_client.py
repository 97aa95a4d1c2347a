"""Test client of the sim node, in its own process: drives it and prints one RESULT json line.

sim_client.py commands   lockstep commands, then silence (stale), NaN command, /sim/reset
sim_client.py plan       a plan on /step_plan moves the robot to its start pose
"""

from __future__ import annotations

import json
import sys
import time
from typing import Any

import numpy as np
import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

from geotruss_core.step_plan import (
    PHASE_ORDER,
    ActuatorCommandSample,
    Configuration,
    PhasePlan,
    StepPlan,
)
from geotruss_msgs.msg import ActuatorCommand, TrussState
from geotruss_msgs.msg import StepPlan as StepPlanMsg
from geotruss_rclpy.msg_conversions import command_to_msg, plan_to_msg, state_from_msg


class Client:
    def __init__(self) -> None:
        rclpy.init()
        self.node = rclpy.create_node("sim_test_client")
        self.states: list[Any] = []
        self.clock = -1.0
        self.respond: ActuatorCommandSample | None = None
        self.bad_next = False
        self.pub = self.node.create_publisher(ActuatorCommand, "actuator_command", 10)
        self.node.create_subscription(TrussState, "truss_state", self._on_state, 50)
        self.node.create_subscription(Clock, "/clock", self._on_clock, 10)
        self.reset = self.node.create_client(Trigger, "sim/reset")

    def _on_clock(self, msg: Clock) -> None:
        self.clock = msg.clock.sec + 1e-9 * msg.clock.nanosec

    def _on_state(self, msg: TrussState) -> None:
        s = state_from_msg(msg)
        self.states.append(s)
        if self.respond is not None:
            m = command_to_msg(
                ActuatorCommandSample(s.stamp, self.respond.member_rates, self.respond.wheel_speeds)
            )
            if self.bad_next:
                m.wheel_speeds = np.full(4, np.nan)
            self.pub.publish(m)

    def set_param(self, name: str, value: Any) -> list[Any]:
        """[successful, reason] of setting one parameter of the sim node."""
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters

        cli = self.node.create_client(SetParameters, "sim/set_parameters")
        if not cli.wait_for_service(timeout_sec=10.0):
            return [False, "no service"]
        v = ParameterValue()
        if isinstance(value, float):
            v.type, v.double_value = ParameterType.PARAMETER_DOUBLE, value
        else:
            v.type, v.string_value = ParameterType.PARAMETER_STRING, str(value)
        fut = cli.call_async(SetParameters.Request(parameters=[Parameter(name=name, value=v)]))
        self.spin_until(fut.done, 10.0)
        if not fut.done():
            return [False, "timeout"]
        res = fut.result().results[0]
        return [bool(res.successful), str(res.reason)]

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(self.node, timeout_sec=0.02)

    def spin_until(self, pred: Any, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if pred():
                return True
            rclpy.spin_once(self.node, timeout_sec=0.02)
        return False


def commands(c: Client) -> dict[str, Any]:
    out: dict[str, Any] = {}
    if not c.spin_until(lambda: len(c.states) > 0, 30.0):
        return {"error": "no state from the sim"}
    out["first_surface"] = [int(x) for x in c.states[-1].wheel_surface]
    x0 = float(c.states[-1].nodes[0, 0])
    # 1. lockstep: answer every state with wheels at -1.5 rad/s (backwards, away from the wall)
    c.respond = ActuatorCommandSample(0.0, np.zeros(21), np.full(4, -1.5))
    n0, t0, w0 = len(c.states), c.states[-1].stamp, time.monotonic()
    c.spin_for(3.0)
    s = c.states[-1]
    out["lockstep_states"] = len(c.states) - n0
    out["lockstep_sim_s"] = s.stamp - t0
    out["lockstep_rtf"] = (s.stamp - t0) / (time.monotonic() - w0)
    out["driving_speeds"] = [float(v) for v in s.wheel_speeds]
    out["moved_x"] = float(s.nodes[0, 0]) - x0
    stamps = np.array([x.stamp for x in c.states[n0:]])
    out["stamp_steps"] = sorted({round(float(d), 4) for d in np.diff(stamps)})
    # 2. silence: the command goes stale, wheels stop, members hold
    c.respond = None
    c.spin_for(2.0)
    s = c.states[-1]
    out["stale_speeds"] = [float(v) for v in s.wheel_speeds]
    out["stale_sim_advance"] = s.stamp - stamps[-1]
    # 3. a NaN command is rejected (hold), not applied
    c.respond = ActuatorCommandSample(0.0, np.zeros(21), np.full(4, -1.5))
    c.bad_next = True
    c.spin_for(1.0)
    out["nan_speeds"] = [float(v) for v in c.states[-1].wheel_speeds]
    out["finite_after_nan"] = bool(np.all(np.isfinite(c.states[-1].nodes)))
    c.bad_next = False
    c.respond = None
    # 4. reset: back at the start pose, time keeps running
    if not c.reset.wait_for_service(timeout_sec=10.0):
        out["reset"] = "no service"
        return out
    t_before = c.states[-1].stamp
    fut = c.reset.call_async(Trigger.Request())
    c.spin_until(fut.done, 20.0)
    out["reset"] = bool(fut.result().success) if fut.done() else "timeout"
    out["reset_message"] = fut.result().message if fut.done() else ""
    n1 = len(c.states)
    c.spin_until(lambda: len(c.states) > n1 + 2, 10.0)
    out["reset_x"] = float(c.states[-1].nodes[0, 0])
    out["start_x"] = x0
    out["time_monotonic"] = bool(c.states[-1].stamp >= t_before)
    # 5. parameters: checked by the on-set callback; a world parameter applies on reset
    out["set_bad_rtf"] = c.set_param("real_time_factor", -1.0)
    out["set_bad_scenario"] = c.set_param("scenario", "nowhere")
    out["set_height"] = c.set_param("height", 0.2)
    fut = c.reset.call_async(Trigger.Request())
    c.spin_until(fut.done, 20.0)
    out["reset_after_height"] = fut.result().message if fut.done() else "timeout"
    return out


def plan(c: Client) -> dict[str, Any]:
    from geotruss_core.truss.geometry import MEMBERS
    from geotruss_core.truss.outcomes import start_nodes

    out: dict[str, Any] = {}
    if not c.spin_until(lambda: len(c.states) > 0 and c.clock >= 0.0, 30.0):
        return {"error": "no state/clock from the sim"}
    clock0 = c.clock
    c.spin_for(1.5)
    out["clock_still"] = c.clock == clock0
    nodes = start_nodes(0.0)
    nodes[:, 0] -= 0.3  # the plan's start pose: 0.3 m further back
    lengths = np.linalg.norm(nodes[MEMBERS[:, 0]] - nodes[MEMBERS[:, 1]], axis=1)
    cfg = Configuration(nodes, lengths)
    from geotruss_core.truss.outcomes import knot_surfaces_of_phase

    phases = []
    for k, name in enumerate(PHASE_ORDER):
        surf = knot_surfaces_of_phase(k)
        n = len(surf)
        phases.append(
            PhasePlan(name, 0, "source", "", cfg, (cfg,) * n, np.linspace(1.0 / n, 1.0, n), surf)
        )
    sp = StepPlan(0.10, 0.10, 0.0, 54.0, 0.8, cfg, tuple(phases), np.zeros((21, 4)))
    qos = QoSProfile(
        depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
    )
    pub = c.node.create_publisher(StepPlanMsg, "/step_plan", qos)
    msg = plan_to_msg(sp)
    msg.cache_key = "test"
    pub.publish(msg)
    ok = c.spin_until(lambda: abs(float(c.states[-1].nodes[0, 0]) - nodes[0, 0]) < 0.005, 20.0)
    out["placed"] = ok
    out["x"] = float(c.states[-1].nodes[0, 0])
    out["plan_x"] = float(nodes[0, 0])
    c.respond = ActuatorCommandSample(0.0, np.zeros(21), np.zeros(4))
    t = c.clock
    c.spin_for(1.0)
    out["clock_runs"] = c.clock > t + 0.1
    return out


def main() -> int:
    mode = sys.argv[1]
    c = Client()
    try:
        res = commands(c) if mode == "commands" else plan(c)
    finally:
        c.node.destroy_node()
        rclpy.try_shutdown()
    print("RESULT " + json.dumps(res), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
