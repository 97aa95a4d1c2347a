"""Process helpers shared by the test folders that start ROS processes (bringup, sim)."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path


def wait_for(pred: Callable[[], bool], timeout: float, what: str, log: Path | None = None) -> None:
    """Poll ``pred`` until it holds; on time-out fail with the process output, if any."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return
        time.sleep(0.05)
    detail = f"\n--- output ---\n{log.read_text()}" if log is not None and log.exists() else ""
    raise AssertionError(f"timed out after {timeout} s waiting for {what}{detail}")


class Proc:
    """A subprocess in its own process group whose stdout+stderr go to a file (never a pipe
    that could block).  ``DEFAULT_TIMEOUT`` [s] applies where a wait names none."""

    DEFAULT_TIMEOUT = 20.0

    def __init__(self, argv: list[str], env: dict[str, str], log: Path):
        self.log = log
        self._fh = open(log, "wb")  # noqa: SIM115 - closed in stop()
        self.p = subprocess.Popen(
            argv,
            env=env,
            stdout=self._fh,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )

    @property
    def pid(self) -> int:
        return self.p.pid

    def text(self) -> str:
        return self.log.read_text(errors="replace")

    def wait_output(self, needle: str, timeout: float | None = None) -> None:
        t = self.DEFAULT_TIMEOUT if timeout is None else timeout
        wait_for(lambda: needle in self.text(), t, repr(needle), self.log)

    def wait(self, timeout: float | None = None) -> int:
        t = self.DEFAULT_TIMEOUT if timeout is None else timeout
        try:
            return self.p.wait(timeout=t)
        except subprocess.TimeoutExpired:
            raise AssertionError(
                f"{self.p.args} still running after {t} s\n--- output ---\n{self.text()}"
            ) from None

    def interrupt(self) -> None:
        """SIGINT to the process group (Ctrl-C)."""
        if self.p.poll() is None:
            os.killpg(self.p.pid, signal.SIGINT)

    def stop(self) -> None:
        """SIGKILL the process group if still running, and close the log."""
        if self.p.poll() is None:
            try:
                os.killpg(self.p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self.p.wait(timeout=10)
        self._fh.close()


def spawner(tmp_path: Path, proc_cls: type[Proc] = Proc) -> Iterator[Callable[..., Proc]]:
    """Body of a spawn fixture: spawn(name, argv, env) -> Proc; every process group is killed
    at teardown."""
    procs: list[Proc] = []

    def _spawn(name: str, argv: list[str], env: dict[str, str]) -> Proc:
        proc = proc_cls(argv, env, tmp_path / f"{name}.log")
        procs.append(proc)
        return proc

    yield _spawn
    for proc in procs:
        proc.stop()
