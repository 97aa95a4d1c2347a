"""The plan_step service across processes: bad requests answered, a good one without the
source library solved again (the node solved it at start-up)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from geotruss_core import ros_environment as rosenv

CLIENT = textwrap.dedent(
    """
    import json, math, sys, time
    import rclpy
    from geotruss_msgs.srv import PlanStep
    rclpy.init()
    node = rclpy.create_node("test_client")
    cli = node.create_client(PlanStep, "plan_step")
    assert cli.wait_for_service(timeout_sec=60), "service never appeared"

    def call(**kw):
        t0 = time.perf_counter()
        fut = cli.call_async(PlanStep.Request(**kw))
        rclpy.spin_until_future_complete(node, fut, timeout_sec=120)
        r = fut.result()
        return r, time.perf_counter() - t0

    # wait until the source plan is up (a source-height request is then a cache hit)
    t_end = time.time() + 120
    while time.time() < t_end:
        r, dt = call(target_height=0.10)
        if r.success and dt < 0.5:
            break
    bad = [dict(target_height=float("nan")), dict(target_height=float("inf")),
           dict(target_height=-0.1), dict(target_height=0.0), dict(target_height=9.0),
           dict(target_height=0.075, recompute_policy="sometimes"),
           dict(target_height=0.075, friction=-1.0), dict(target_height=0.075, source_height=-2.0),
           dict(target_height=0.075, member_force_limit=1e9),
           dict(target_height=0.075, friction=float("nan"))]
    out = {"bad": []}
    for i in range(100):
        r, dt = call(**bad[i % len(bad)])
        out["bad"].append([r.success, r.message])
    r, dt = call(target_height=0.075)
    out["good"] = [r.success, r.message, dt, len(r.plan.phases), len(r.plan.primitives),
                   r.library_solve_time_s]
    print(json.dumps(out))
    rclpy.try_shutdown()
    """
)


@pytest.mark.timeout(240)
def test_plan_step_service_across_processes(tmp_path: Path) -> None:
    with rosenv.reserve_domain_id() as dom:
        env = {
            **os.environ,
            **rosenv.ros_env(domain_id=dom),
            "OMP_NUM_THREADS": "1",
            "ROS_LOG_DIR": str(tmp_path / "log"),
        }
        exe = Path(sys.executable).with_name("geotruss-planner-node")
        node = subprocess.Popen(
            [str(exe)],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        try:
            res = subprocess.run(
                [sys.executable, "-c", CLIENT], env=env, capture_output=True, text=True, timeout=220
            )
            assert res.returncode == 0, res.stderr[-3000:]
            import json

            out = json.loads(res.stdout.strip().splitlines()[-1])
            assert len(out["bad"]) == 100
            assert not any(ok for ok, _ in out["bad"])
            named = [("range" in msg or "must be" in msg) for _, msg in out["bad"]]
            assert all(named), out["bad"][:10]
            ok, msg, dt, nphases, nprim, library_s = out["good"]
            assert ok, msg
            assert nphases == 5 and nprim == 84
            # the reply comes in well under what the library took to solve: the request paid
            # only its projection (wall times of one process pair on one machine)
            assert dt < 0.5 * library_s, (
                f"0.075 m plan took {dt:.2f} s, the library {library_s:.2f} s"
            )
            assert node.poll() is None, "planner node died"
        finally:
            os.killpg(node.pid, 15)
            node.wait(timeout=10)
            time.sleep(0.1)
