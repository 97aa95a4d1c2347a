"""SIGINT and SIGTERM as a stop request, for nodes that finish their work after the signal.

rclpy's own handlers shut the context down at the signal, so a node cannot take the messages
already delivered to it or publish what they give.  With ``rclpy.init(...,
signal_handler_options=SignalHandlerOptions.NO)`` and :meth:`StopSignals.install`, a signal
only sets a flag: :func:`geotruss_rclpy.spin_wait.spin` ends at its next check (within its
service period), the node drains (:func:`geotruss_rclpy.spin_wait.drain`) and closes with the
context still up.
"""

from __future__ import annotations

import signal
from typing import Any


class StopSignals:
    """Callable: True once SIGINT or SIGTERM has arrived (``signum`` says which)."""

    def __init__(self) -> None:
        self.signum = 0

    def install(self) -> StopSignals:
        """Handle SIGINT and SIGTERM in this (main) thread from now on."""
        signal.signal(signal.SIGINT, self._on_signal)
        signal.signal(signal.SIGTERM, self._on_signal)
        return self

    def _on_signal(self, signum: int, _frame: Any) -> None:
        self.signum = signum

    def __call__(self) -> bool:
        return self.signum != 0
