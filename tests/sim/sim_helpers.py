"""Helpers of the sim tests (subprocesses with their output in a file)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
VENV_BIN = Path(sys.executable).parent
NODES = HERE / "nodes"
TEST_GRAPHS = HERE / "graphs.yaml"


def wait_for(pred: Callable[[], bool], timeout: float, what: str, log: Path | None = None) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return
        time.sleep(0.05)
    detail = f"\n--- output ---\n{log.read_text()}" if log is not None and log.exists() else ""
    raise AssertionError(f"timed out after {timeout} s waiting for {what}{detail}")


class Proc:
    """A subprocess in its own process group whose stdout+stderr go to a file."""

    def __init__(self, argv: list[str], env: dict[str, str], log: Path):
        self.log = log
        self._fh = open(log, "wb")  # noqa: SIM115 - closed in stop()
        self.p = subprocess.Popen(argv, env=env, stdout=self._fh, stderr=subprocess.STDOUT,
                                  stdin=subprocess.DEVNULL, start_new_session=True)

    @property
    def pid(self) -> int:
        return self.p.pid

    def text(self) -> str:
        return self.log.read_text(errors="replace")

    def wait_output(self, needle: str, timeout: float = 30.0) -> None:
        wait_for(lambda: needle in self.text(), timeout, repr(needle), self.log)

    def wait(self, timeout: float = 30.0) -> int:
        try:
            return self.p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            raise AssertionError(f"{self.p.args} still running after {timeout} s\n"
                                 f"--- output ---\n{self.text()}") from None

    def interrupt(self) -> None:
        if self.p.poll() is None:
            os.killpg(self.p.pid, signal.SIGINT)

    def stop(self) -> None:
        if self.p.poll() is None:
            try:
                os.killpg(self.p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self.p.wait(timeout=10)
        self._fh.close()
