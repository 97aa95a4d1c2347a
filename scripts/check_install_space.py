"""Start the recorder node from a colcon install space and check that it comes up.

Run in a shell that sourced ``<install>/setup.bash`` (scripts/colcon_build.sh does)::

    python scripts/check_install_space.py --install ros2_ws/install [--timeout 60]

Checks, each with a time limit: the packages import from the install space (not the editable
checkout), ``<install>/geotruss_recording/lib/geotruss_recording/geotruss-recorder-node`` starts,
the node ``recorder`` appears on the ROS graph with its /truss_state subscription and logs the
end of its start-up, and it stops cleanly on SIGINT leaving a bag directory. Exit code 0 when
all hold, 1 otherwise (with the node's output).
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from geotruss_core import ros_environment as rosenv

PACKAGE = "geotruss_recording"
SCRIPT = "geotruss-recorder-node"
NODE = "recorder"
TOPIC = "/truss_state"
READY = "recording "  # the node's log line at the end of its start-up


def fail(message: str, log: Path | None = None) -> int:
    out = (
        f"\n--- node output ---\n{log.read_text(errors='replace')}" if log and log.exists() else ""
    )
    print(f"[check_install_space] FAILED: {message}{out}", file=sys.stderr)
    return 1


def imports_from(install: Path, env: dict[str, str]) -> list[str]:
    """The packages whose import does not resolve inside ``install``."""
    pkgs = ["tf2_msgs", "geotruss_msgs", "geotruss_core", "geotruss_rclpy", PACKAGE]
    code = "import importlib,sys\nfor p in sys.argv[1:]: print(importlib.import_module(p).__file__)"
    out = subprocess.run(
        [sys.executable, "-c", code, *pkgs],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    ).stdout.split()
    return [
        f"{p} -> {f}"
        for p, f in zip(pkgs, out, strict=True)
        if not f.startswith(str(install) + os.sep)
    ]


def wait_for_line(
    log: Path, needle: str, deadline: float, proc: subprocess.Popen[bytes]
) -> str | None:
    """None once ``needle`` is in the node's output, else what went wrong."""
    while time.monotonic() < deadline:
        if needle in log.read_text(errors="replace"):
            return None
        if proc.poll() is not None:
            return f"{SCRIPT} exited with {proc.returncode} before logging {needle!r}"
        time.sleep(0.1)
    return f"{SCRIPT} did not log {needle!r} in time"


def wait_on_graph(domain_id: int, timeout: float, proc: subprocess.Popen[bytes]) -> str | None:
    """None once NODE is on the graph with its TOPIC subscription, else what was missing."""
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id, args=[])
    try:
        probe = rclpy.create_node("install_space_probe", context=context)
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if proc.poll() is not None:
                return f"{SCRIPT} exited with {proc.returncode} before it came up"
            if NODE in probe.get_node_names():
                subs = dict(probe.get_subscriber_names_and_types_by_node(NODE, "/"))
                if TOPIC in subs:
                    return None
            time.sleep(0.1)
        return f"node {NODE!r} with a {TOPIC} subscription not on the graph after {timeout} s"
    finally:
        rclpy.try_shutdown(context=context)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--install", type=Path, required=True, help="colcon install space")
    ap.add_argument("--timeout", type=float, default=60.0, help="s for the node to come up")
    args = ap.parse_args(argv)
    install = args.install.resolve()
    script = install / PACKAGE / "lib" / PACKAGE / SCRIPT
    if not script.is_file():
        return fail(f"{script} missing: did the colcon build install {PACKAGE}?")
    with rosenv.reserve_domain_id() as domain_id, tempfile.TemporaryDirectory() as tmp:
        env = rosenv.ros_env(domain_id=domain_id, prefix=str(install / PACKAGE))
        env["ROS_LOG_DIR"] = os.path.join(tmp, "ros_log")
        wrong = imports_from(install, env)
        if wrong:
            return fail("imports outside the install space: " + "; ".join(wrong))
        log = Path(tmp) / "node.log"
        out_dir = Path(tmp) / "runs"
        t0 = time.monotonic()
        with open(log, "wb") as fh:
            proc = subprocess.Popen(
                [str(script), "--ros-args", "-p", f"output:={out_dir}"],
                env=env,
                stdout=fh,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
                start_new_session=True,
            )
            try:
                problem = wait_on_graph(domain_id, args.timeout, proc)
                if problem is None:  # on the graph; started once it logs what it records
                    problem = wait_for_line(log, READY, t0 + args.timeout, proc)
                up_s = time.monotonic() - t0
                if problem:
                    return fail(problem, log)
                os.killpg(proc.pid, signal.SIGINT)
                rc = proc.wait(timeout=30)
            finally:
                if proc.poll() is None:
                    os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait()
        if rc != 0:
            return fail(f"{SCRIPT} exited with {rc} on SIGINT", log)
        bags = [p for p in out_dir.iterdir() if (p / "metadata.yaml").is_file()]
        if not bags:
            return fail(f"no bag directory (with metadata.yaml) in {out_dir}", log)
        print(
            f"[check_install_space] {script.relative_to(install)} came up in {up_s:.1f} s, "
            f"stopped cleanly, wrote {bags[0].name}/"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
