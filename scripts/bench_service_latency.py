#!/usr/bin/env python3
"""plan_step latency through the ROS service, this code against another checkout, side by side.

    .venv/bin/python scripts/bench_service_latency.py --base /work/wt21_base \
        [--json docs/data/service_latency.json]

Starts one planner node from each checkout's own venv (``<checkout>/.venv``, its own
config/planner.yaml, source 0.10 m), each on its own ROS domain, and waits until each says it is
ready (its start-up work done: source plan, and whatever else that code does at start-up).
Then one client process per checkout (in that checkout's venv, since the service types differ)
sends the same 20 projected transfers from 0.10 m, alternating between the two nodes request by
request (which node goes first alternates too), so that both see the same machine load.  Each
latency is the client's wall time from the call to the response.  Reports, per checkout, the
first request after start-up, the median and p95 over the 20, and the ratios base / ours.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import textwrap
import threading
import time
from collections.abc import Mapping, Sequence
from contextlib import ExitStack
from pathlib import Path
from typing import IO, Any

from geotruss_core import ros_environment as rosenv

ROOT = Path(__file__).resolve().parents[1]

#: 20 targets from the 0.10 m source, none of them 0.10 m itself, all below the rear-recovery
#: switch (every phase projects there, checked per request from the service's message)
TARGETS = tuple(
    round(0.055 + 0.005 * i, 3) for i in range(21) if abs(0.055 + 0.005 * i - 0.10) > 1e-9
)
READY_MARKERS = ("planner ready", "source plan ready")

CLIENT = textwrap.dedent(
    """
    import json, sys, time
    import rclpy
    from geotruss_msgs.srv import PlanStep
    rclpy.init()
    node = rclpy.create_node("latency_client")
    cli = node.create_client(PlanStep, "plan_step")
    assert cli.wait_for_service(timeout_sec=120), "service never appeared"
    print(json.dumps({"ready": True}), flush=True)
    for line in sys.stdin:
        h = float(line)
        t0 = time.perf_counter()
        fut = cli.call_async(PlanStep.Request(target_height=h))
        rclpy.spin_until_future_complete(node, fut, timeout_sec=300)
        dt = time.perf_counter() - t0
        r = fut.result()
        out = {"target": h, "latency_s": dt, "success": bool(r is not None and r.success),
               "message": r.message if r is not None else "timeout"}
        for f in ("request_objective_evaluations", "request_time_s", "request_paid",
                  "library_objective_evaluations", "library_uses"):
            if r is not None and hasattr(r, f):
                v = getattr(r, f)
                out[f] = list(v) if f == "request_paid" else v
        if r is not None:
            out["objective_evaluations"] = int(r.plan.primitive_stats.objective_evaluations)
        print(json.dumps(out), flush=True)
    rclpy.try_shutdown()
    """
)


def _without_prefix(env: Mapping[str, str], prefix: str, venv: Path) -> dict[str, str]:
    """``env`` with this interpreter's venv replaced by ``venv`` in its search paths when that is
    another one: this venv's LD_LIBRARY_PATH would load this checkout's message libraries into
    the other checkout's processes (whose message types differ), and their responses would
    never match; the other venv has the same wheels at the same places below it."""
    out = dict(env)
    if Path(prefix).resolve() == venv.resolve():
        return out
    for key in ("LD_LIBRARY_PATH", "AMENT_PREFIX_PATH", "PATH", "CMAKE_PREFIX_PATH"):
        if key in out:
            parts = out[key].split(os.pathsep)
            out[key] = os.pathsep.join(
                str(venv) + p[len(prefix) :] if p.startswith(prefix) else p for p in parts
            )
    return out


class Side:
    """One checkout: its planner node and its client process."""

    def __init__(self, name: str, checkout: Path, domain: int, log_dir: Path) -> None:
        self.name = name
        self.checkout = checkout
        venv = checkout / ".venv"
        self.python = venv / "bin" / "python"
        env = rosenv.ros_env(
            _without_prefix(os.environ, sys.prefix, venv), domain_id=domain, prefix=str(venv)
        )
        env.update(
            {
                "OMP_NUM_THREADS": "1",
                "OPENBLAS_NUM_THREADS": "1",
                "ROS_LOG_DIR": str(log_dir / name),
                "PYTHONUNBUFFERED": "1",
            }
        )
        self.env = env
        self.log_path = log_dir / f"{name}_node.log"
        self.ready_line = ""
        self.t_start = 0.0
        self.t_ready = 0.0
        self._ready = threading.Event()
        self.node: subprocess.Popen[str] | None = None
        self.client: subprocess.Popen[str] | None = None

    def start_node(self) -> None:
        exe = self.checkout / ".venv" / "bin" / "geotruss-planner-node"
        params = self.checkout / "geotruss_planner" / "config" / "planner.yaml"
        self.t_start = time.perf_counter()
        self.node = subprocess.Popen(
            [str(exe), "--ros-args", "--params-file", str(params)],
            env=self.env,
            text=True,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        threading.Thread(target=self._watch, args=(self.node.stdout,), daemon=True).start()

    def _watch(self, stream: IO[str] | None) -> None:
        assert stream is not None
        with self.log_path.open("w") as log:
            for line in stream:
                log.write(line)
                log.flush()
                if not self._ready.is_set() and any(m in line for m in READY_MARKERS):
                    self.ready_line = line.strip()
                    self.t_ready = time.perf_counter()
                    self._ready.set()

    def wait_ready(self, timeout: float) -> None:
        if not self._ready.wait(timeout):
            raise RuntimeError(
                f"{self.name}: node not ready after {timeout:.0f} s (log {self.log_path})"
            )

    def start_client(self) -> None:
        self.client = subprocess.Popen(
            [str(self.python), "-c", CLIENT],
            env=self.env,
            text=True,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
        )
        first = json.loads(self._readline())
        assert first.get("ready"), first

    def _readline(self) -> str:
        assert self.client is not None and self.client.stdout is not None
        line = self.client.stdout.readline()
        if not line:
            raise RuntimeError(f"{self.name}: client ended")
        return line

    def request(self, h: float) -> dict[str, Any]:
        assert self.client is not None and self.client.stdin is not None
        self.client.stdin.write(f"{h!r}\n")
        self.client.stdin.flush()
        return json.loads(self._readline())

    def stop(self) -> None:
        for p in (self.client, self.node):
            if p is not None and p.poll() is None:
                if p is self.node:
                    os.killpg(p.pid, 15)
                else:
                    p.terminate()
                try:
                    p.wait(timeout=15)
                except subprocess.TimeoutExpired:
                    p.kill()


def percentile(xs: Sequence[float], q: float) -> float:
    """Linear-interpolation percentile (q in [0, 100])."""
    s = sorted(xs)
    pos = (len(s) - 1) * q / 100.0
    lo = int(pos)
    hi = min(lo + 1, len(s) - 1)
    return s[lo] + (s[hi] - s[lo]) * (pos - lo)


def summary(results: Sequence[dict[str, Any]]) -> dict[str, Any]:
    lat = [r["latency_s"] for r in results]
    return {
        "first_request_s": lat[0],
        "median_s": statistics.median(lat),
        "p95_s": percentile(lat, 95),
        "min_s": min(lat),
        "max_s": max(lat),
        "first_over_median": lat[0] / statistics.median(lat),
        "all_success": all(r["success"] for r in results),
        "all_projected": all("all phases projected" in r["message"] for r in results),
    }


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--base", type=Path, required=True, help="the other checkout (with .venv)")
    ap.add_argument("--ours", type=Path, default=ROOT, help="this checkout (default)")
    ap.add_argument("--ready-timeout", type=float, default=600.0)
    ap.add_argument("--json", type=Path, default=ROOT / "docs/data/service_latency.json")
    ap.add_argument("--log-dir", type=Path, default=Path("/tmp/bench_service_latency"))
    args = ap.parse_args(argv)
    args.log_dir.mkdir(parents=True, exist_ok=True)
    t_run = time.perf_counter()
    with ExitStack() as stack:
        doms = [stack.enter_context(rosenv.reserve_domain_id()) for _ in range(2)]
        sides = [
            Side("base", args.base.resolve(), doms[0], args.log_dir),
            Side("ours", args.ours.resolve(), doms[1], args.log_dir),
        ]
        try:
            for s in sides:
                s.start_node()
            for s in sides:
                s.wait_ready(args.ready_timeout)
                print(
                    f"{s.name}: ready {s.t_ready - s.t_start:.1f} s after start: {s.ready_line}",
                    file=sys.stderr,
                    flush=True,
                )
            for s in sides:
                s.start_client()
            results: dict[str, list[dict[str, Any]]] = {s.name: [] for s in sides}
            for i, h in enumerate(TARGETS):
                order = sides if i % 2 == 0 else sides[::-1]
                for s in order:
                    r = s.request(h)
                    results[s.name].append(r)
                    print(
                        f"{s.name:4s} {h:.3f} m: {r['latency_s']:.3f} s  {r['message']}",
                        file=sys.stderr,
                        flush=True,
                    )
        finally:
            for s in sides:
                s.stop()
    sums = {name: summary(rs) for name, rs in results.items()}
    b, o = sums["base"], sums["ours"]
    ratios = {
        "median_base_over_ours": b["median_s"] / o["median_s"],
        "p95_base_over_ours": b["p95_s"] / o["p95_s"],
        "first_base_over_ours": b["first_request_s"] / o["first_request_s"],
    }
    print(f"{'':6s} {'first':>7s} {'median':>7s} {'p95':>7s} {'first/median':>12s}")
    for name, sm in sums.items():
        print(
            f"{name:6s} {sm['first_request_s']:7.3f} {sm['median_s']:7.3f} {sm['p95_s']:7.3f} "
            f"{sm['first_over_median']:12.2f}  success {sm['all_success']}, all projected "
            f"{sm['all_projected']}"
        )
    print(
        f"base / ours: median {ratios['median_base_over_ours']:.2f}x, p95 "
        f"{ratios['p95_base_over_ours']:.2f}x, first {ratios['first_base_over_ours']:.2f}x"
    )
    git = {}
    for s in sides:
        rev = subprocess.run(
            ["git", "-C", str(s.checkout), "rev-parse", "HEAD"], capture_output=True, text=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(s.checkout), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
        ).stdout
        git[s.name] = {
            "checkout": str(s.checkout),
            "commit": rev,
            "dirty": bool(dirty.strip()),
            "ready_after_s": s.t_ready - s.t_start,
            "ready_line": s.ready_line,
        }
    doc = {
        "description": __doc__,
        "generated_by": "scripts/bench_service_latency.py "
        + " ".join(sys.argv[1:] if argv is None else argv),
        "generated_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "host": {
            "python": platform.python_version(),
            "machine": platform.machine(),
            "cpus": os.cpu_count(),
            "load_average_at_end": os.getloadavg(),
        },
        "checkouts": git,
        "targets": TARGETS,
        "summary": sums,
        "ratios": ratios,
        "requests": results,
        "total_time_s": time.perf_counter() - t_run,
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {args.json}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
