"""The robot graph's loops (controller, hw_bridge) run on the steady clock: a system-clock step
forward or back stalls neither.  The sim graph keeps ROS time (/clock).

A test cannot set the machine's clock, so the step is made where the nodes read it: the
controller and the bridge run in a process whose ``clock_gettime(CLOCK_REALTIME)`` (what rcutils
reads for the system clock, and so for ROS time without /clock) is offset through an
LD_PRELOAD shim (``clock_step_shim.c``, compiled here with the C compiler that
``scripts/setup.sh`` already needs) while ``CLOCK_MONOTONIC`` is left alone, exactly what an NTP
step does.  The same process runs a reference timer on ROS time: it must stall after the step
back, which shows that the step reached rcl (a shim that did nothing would let every timer
pass).  Fast DDS times its waits on CLOCK_REALTIME, so the shifted clock also moves the
deadline of every rmw wait (by the step, as a real step back does): without the nodes'
SteadyWake the process hung in 3 of 4 runs, and a hang fails this test.
"""

from __future__ import annotations

import json
import os
import shutil
import struct
import subprocess
import sys
import uuid
from pathlib import Path

import pytest
import rclpy
from rclpy.clock import ClockType
from rclpy.context import Context
from rclpy.parameter import Parameter

from geotruss_control.controller_node import ControllerNode
from geotruss_core import ros_environment as rosenv
from geotruss_hw.bridge_node import HwBridgeNode

HERE = Path(__file__).resolve().parent
WINDOW_S = 2.0
PERIOD = 0.02
MIN_CALLS = 25  # clock_step_graph.MIN_CALLS


def _bridge_params() -> list[Parameter]:
    return [
        Parameter("interface", value="virtual"),
        Parameter("channel", value=f"clk-{uuid.uuid4().hex}"),
        Parameter("emulate", value=True),
    ]


@pytest.mark.timeout(60)
@pytest.mark.parametrize("sim_time", [False, True])
def test_loop_timers_use_the_steady_clock_on_the_robot_and_ros_time_on_sim(
    sim_time: bool,
) -> None:
    expected = ClockType.ROS_TIME if sim_time else ClockType.STEADY_TIME
    with rosenv.reserve_domain_id() as dom:
        ctx = Context()
        rclpy.init(context=ctx, domain_id=dom)
        use_sim = [Parameter("use_sim_time", value=sim_time)]
        controller = ControllerNode(context=ctx, parameter_overrides=use_sim)
        bridge = HwBridgeNode(context=ctx, parameter_overrides=_bridge_params() + use_sim)
        try:
            assert controller._timer.clock.clock_type == expected
            assert controller.loop_clock.clock_type == expected
            assert bridge._timer.clock.clock_type == expected
            assert bridge._diag_timer.clock.clock_type == expected
        finally:
            bridge.shutdown_hardware()
            controller.destroy_node()
            bridge.destroy_node()
            rclpy.try_shutdown(context=ctx)


@pytest.mark.timeout(200)
def test_system_clock_step_forward_and_back_stalls_neither_loop(tmp_path: Path) -> None:
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler for the clock-step shim")
    shim = tmp_path / "clock_step_shim.so"
    subprocess.run(
        [cc, "-shared", "-fPIC", "-O2", "-o", str(shim), str(HERE / "clock_step_shim.c"), "-ldl"],
        check=True,
        capture_output=True,
    )
    step_file = tmp_path / "offset"
    step_file.write_bytes(struct.pack("<q", 0))
    with rosenv.reserve_domain_id() as dom:
        env = {
            **os.environ,
            **rosenv.ros_env(domain_id=dom),
            "ROS_LOG_DIR": str(tmp_path / "log"),
            "CLOCK_STEP_FILE": str(step_file),
            "LD_PRELOAD": str(shim),
        }
        try:
            proc = subprocess.run(
                [sys.executable, str(HERE / "clock_step_graph.py"), str(dom), str(WINDOW_S)],
                env=env,
                capture_output=True,
                text=True,
                timeout=120,
            )
        except subprocess.TimeoutExpired as err:
            # Fast DDS times rmw_wait on CLOCK_REALTIME: after the step the wait's deadline lies
            # an hour (shim) or the step (a real NTP step back) in the future, and only the
            # nodes' SteadyWake ends it (geotruss_rclpy/steady_wake.py)
            raise AssertionError(
                "the clock-step process hung (an rmw wait held by the clock step)\n"
                + str(err.stderr or "")[-3000:]
            ) from None
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]
    r = json.loads(proc.stdout.strip().splitlines()[-1])
    print(json.dumps(r))
    out = os.environ.get("GEOTRUSS_MEASURE_OUT")
    if out:  # the measured windows beside the other execute-step measurements
        data = json.loads(Path(out).read_text()) if Path(out).is_file() else {}
        data["clock_step"] = {**r, "loadavg_1min": os.getloadavg()[0]}
        Path(out).write_text(json.dumps(data, indent=2) + "\n")
    assert r["controller_timer_clock"] == "STEADY_TIME" and r["bridge_timer_clock"] == "STEADY_TIME"
    # the step reached ROS time (+1 h, then -2 h) ...
    jump_fwd = r["forward"]["ros_time_start"] - r["before"]["ros_time_start"]
    jump_back = r["back"]["ros_time_start"] - r["forward"]["ros_time_start"]
    assert 3600.0 < jump_fwd < 3600.0 + 4 * WINDOW_S, jump_fwd
    assert -7200.0 < jump_back < -7200.0 + 4 * WINDOW_S, jump_back
    # ... and stalled the reference timer on ROS time after the step back
    assert r["back"]["ros_timer"] <= 1, r["back"]
    assert r["before"]["ros_timer"] > 0
    # while the controller's and the bridge's loops kept running through both steps (each
    # window ends once both ran MIN_CALLS callbacks: on the shared 2-core machine the rate
    # itself varies with the load), at no more than their nominal rate: a catch-up burst would
    # exceed it.  The reference timer on ROS time did not fire in all that time after the back
    # step.
    for w in ("before", "forward", "back"):
        el = r[w]["elapsed_s"]
        for loop in ("controller", "bridge"):
            n = r[w][loop]
            assert MIN_CALLS <= n <= el / PERIOD + 2, (loop, w, n, el)
    assert r["back"]["elapsed_s"] >= MIN_CALLS * PERIOD
