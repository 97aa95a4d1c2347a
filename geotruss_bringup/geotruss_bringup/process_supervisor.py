"""Supervision of a resolved graph: one process group per node, signals forwarded, the graph
stopped when one node dies, nothing left behind.

SIGINT/SIGTERM/SIGHUP are forwarded to every node; when one node dies the others are stopped and
the dead node is named. Nodes still running after the graph's ``stop_timeout_s`` get SIGTERM,
then SIGKILL; process groups are emptied at the end, and a child gets SIGTERM if the launcher
itself is killed, so no node leaves orphans.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from collections.abc import Sequence
from typing import Any

from .graph_table import EXIT_NODE_DIED, EXIT_OK, KILL_GRACE_S, Graph, ResolvedNode, log


def set_parent_death_signal() -> None:
    """In the child before exec: get SIGTERM if the launcher itself is killed (Linux)."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except Exception:  # noqa: BLE001 - best effort, not available everywhere
        pass


def _describe_exit(code: int) -> str:
    if code < 0:
        try:
            return f"was killed by signal {signal.Signals(-code).name}"
        except ValueError:
            return f"was killed by signal {-code}"
    return f"exited with code {code}"


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class Supervisor:
    def __init__(self, graph: Graph, nodes: Sequence[ResolvedNode]):
        self.graph = graph
        self.nodes = list(nodes)
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self.stop_signal: int | None = None  # signal that asked us to stop
        self.signal_count = 0
        self.died: tuple[str, int] | None = None

    def _on_signal(self, signum: int, _frame: Any) -> None:
        self.signal_count += 1
        if self.stop_signal is None:
            self.stop_signal = signum

    def _signal_all(self, sig: int) -> None:
        for proc in self.procs.values():
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, sig)
                except ProcessLookupError:
                    pass

    def _wait_all(self, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if all(p.poll() is not None for p in self.procs.values()):
                return True
            if self.signal_count >= 2:  # a second Ctrl-C: do not wait any longer
                return False
            time.sleep(0.05)
        return all(p.poll() is not None for p in self.procs.values())

    def start(self) -> bool:
        for rn in self.nodes:
            try:
                proc = subprocess.Popen(
                    rn.argv, env=rn.env, start_new_session=True, preexec_fn=set_parent_death_signal
                )
            except OSError as exc:
                log(f"node '{rn.spec.name}' could not start: {exc}")
                self.died = (rn.spec.name, -1)
                return False
            self.procs[rn.spec.name] = proc
            log(f"started node '{rn.spec.name}' pid {proc.pid}: {' '.join(rn.argv)}")
            if self.stop_signal is not None:
                return False
        return True

    def monitor(self) -> None:
        while self.stop_signal is None:
            for name, proc in self.procs.items():
                code = proc.poll()
                if code is not None:
                    self.died = (name, code)
                    log(
                        f"node '{name}' (pid {proc.pid}) {_describe_exit(code)}: "
                        f"stopping graph '{self.graph.name}'"
                    )
                    return
            time.sleep(0.05)

    def stop(self) -> None:
        sig = (
            self.stop_signal
            if self.stop_signal in (signal.SIGINT, signal.SIGTERM)
            else signal.SIGINT
        )
        running = [n for n, p in self.procs.items() if p.poll() is None]
        if running:
            log(f"stopping {', '.join(running)} ({signal.Signals(sig).name})")
            self._signal_all(sig)
            if not self._wait_all(self.graph.stop_timeout_s):
                slow = [n for n, p in self.procs.items() if p.poll() is None]
                if self.signal_count < 2:
                    log(
                        f"{', '.join(slow)} still running after {self.graph.stop_timeout_s:g} s: "
                        "SIGTERM"
                    )
                    self._signal_all(signal.SIGTERM)
                    self._wait_all(KILL_GRACE_S)
                slow = [n for n, p in self.procs.items() if p.poll() is None]
                if slow:
                    log(f"{', '.join(slow)} still running: SIGKILL")
                    self._signal_all(signal.SIGKILL)
        for name, proc in self.procs.items():
            try:
                proc.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                log(f"node '{name}' (pid {proc.pid}) did not exit even after SIGKILL")
        # Leftovers in a node's process group (children it spawned): terminate, then kill.
        left = [(n, p.pid) for n, p in self.procs.items() if _group_alive(p.pid)]
        if left:
            log("ending processes left behind by " + ", ".join(n for n, _ in left))
            for _, pgid in left:
                try:
                    os.killpg(pgid, signal.SIGTERM)
                except ProcessLookupError:
                    pass
            end = time.monotonic() + KILL_GRACE_S
            while time.monotonic() < end and any(_group_alive(g) for _, g in left):
                time.sleep(0.05)
            for _, pgid in left:
                try:
                    os.killpg(pgid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
        for name, proc in self.procs.items():
            if self.died is None or name != self.died[0]:
                code = proc.returncode
                if code not in (0, None, -signal.SIGINT, -signal.SIGTERM):
                    log(f"node '{name}' {_describe_exit(code)} while stopping")

    def run(self) -> int:
        handled = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
        previous = {s: signal.signal(s, self._on_signal) for s in handled}
        try:
            if self.start():
                log(f"graph '{self.graph.name}' running ({len(self.procs)} nodes); Ctrl-C stops it")
                self.monitor()
            self.stop()
        finally:
            for s, h in previous.items():
                signal.signal(s, h)
        if self.died is not None:
            name, code = self.died
            log(
                f"graph '{self.graph.name}' stopped because node '{name}' "
                f"{_describe_exit(code) if code != -1 else 'could not start'}"
            )
            return EXIT_NODE_DIED
        log(f"graph '{self.graph.name}' stopped")
        return EXIT_OK
