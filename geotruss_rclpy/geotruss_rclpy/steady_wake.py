"""A guard condition triggered on the steady clock, so that a system-clock step back cannot hold
a node's wait.

Fast DDS 2.14 times ``rmw_wait`` with ``pthread_cond_timedwait`` on ``CLOCK_REALTIME``
(``WaitSetImpl::wait``): the deadline of a wait in progress moves with the system clock, so an
NTP step back by D extends it by D unless a message or a guard condition ends it first.  A node
whose loop runs on its own timer (the hw bridge: nothing arrives until it publishes) would stall
for D.  :class:`SteadyWake` triggers a guard condition of the node from a thread that sleeps on
the monotonic clock, once per ``period_s``: every wait, the executor's or
:class:`geotruss_rclpy.spin_wait.DirectWait`'s, ends within one period and the loop's timers,
which rcl keeps on the steady clock, are served on time.
"""

from __future__ import annotations

import threading
from typing import Any

#: Wake period [s]: one control period of the 50 Hz loops.
STEADY_WAKE_PERIOD_S = 0.02


def _nothing() -> None:
    """The guard's callback: the wake-up is the point, there is nothing to run."""


class SteadyWake:
    """``guard``: the node's guard condition, triggered every ``period_s`` [s] of the monotonic
    clock from a daemon thread until :meth:`destroy`."""

    def __init__(self, node: Any, period_s: float = STEADY_WAKE_PERIOD_S) -> None:
        if not period_s > 0.0:
            raise ValueError(f"SteadyWake period_s must be > 0 s, got {period_s!r}")
        self._node = node
        self.guard = node.create_guard_condition(_nothing)
        self._stop = threading.Event()
        self._thread = threading.Thread(
            target=self._run, args=(period_s,), name="steady-wake", daemon=True
        )
        self._thread.start()

    def _run(self, period_s: float) -> None:
        # Event.wait times out on the monotonic clock (sem_clockwait, CLOCK_MONOTONIC)
        while not self._stop.wait(period_s):
            try:
                self.guard.trigger()
            except Exception:  # noqa: BLE001 - the context went down under us: nothing to wake
                return

    def destroy(self) -> None:
        """Stop the thread, then destroy the guard condition (idempotent)."""
        if self._stop.is_set():
            return
        self._stop.set()
        self._thread.join(timeout=1.0)
        self._node.destroy_guard_condition(self.guard)
