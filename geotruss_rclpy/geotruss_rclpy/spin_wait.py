"""Serve a node's busy subscriptions (and timers) from a direct wait, the rest through its executor.

rclpy's ``SingleThreadedExecutor`` rebuilds its wait set from every entity of the node on each
wake-up: the parameter and type-description services (seven per node), every subscription and
timer, and the QoS-event handlers (two per publisher and subscription by default), each entered
as a context, added, and checked again after the wait.  That is 0.1-0.2 ms of Python per
wake-up on this project's 2-core machine, paid per message on a 50 Hz stream, and it decides
the real-time factor of a lockstep simulation (the controller wakes three times per cycle:
state, ``/clock``, then the timer the clock made ready).

:func:`spin` waits on the subscriptions and timers that carry the traffic directly
(:class:`DirectWait`: one small wait set, re-filled in C++), runs their callbacks exactly as the
executor does (every queued message, in the node's subscription order, then every timer that
is ready *now*, which a ``/clock`` message may just have made so), and gives everything else
(services, parameters, the remaining subscriptions and timers) to the executor every
``service_period_s`` of wall time.  The executor may also find a busy entity ready then; it runs
the same callback, so nothing is lost or doubled.

This module imports rclpy; ``import geotruss_planner`` does not import it.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from contextlib import ExitStack
from typing import Any

import rclpy
from rclpy.executors import Executor, ShutdownException, TimeoutException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.signals import SignalHandlerGuardCondition

#: Wall time between executor passes for everything off the busy path [s].
SERVICE_PERIOD_S = 0.05
#: Callbacks the executor may run per pass (what one wait found ready).
MAX_EXECUTOR_CALLBACKS = 50
#: :func:`drain` ends when no message has come for this long [wall s] ...
DRAIN_QUIET_S = 0.2
#: ... or after this long [wall s] (within the launcher's 5 s stop time-out on a live stream).
DRAIN_LIMIT_S = 2.0


class DirectWait:
    """A wait set over some subscriptions and timers of one node, the node's guard conditions
    (e.g. its :class:`~geotruss_rclpy.steady_wake.SteadyWake`) and the SIGINT guard."""

    def __init__(self, node: Any, subscriptions: Sequence[Any], timers: Sequence[Any] = ()) -> None:
        self._node = node
        self._sigint = SignalHandlerGuardCondition(context=node.context)
        self._subs: list[Any] = []
        self._timers: list[Any] = []
        self._guards: list[Any] = []
        self._ws: Any = None
        self.set_entities(subscriptions, timers)

    def set_entities(self, subscriptions: Sequence[Any], timers: Sequence[Any] = ()) -> None:
        """Replace the waited-on entities, the node's guard conditions read again (a no-op when
        they are the same objects)."""
        subs, tmrs, guards = list(subscriptions), list(timers), list(self._node.guards)
        ids = [id(e) for e in subs + tmrs + guards]
        if self._ws is not None and ids == [
            id(e) for e in self._subs + self._timers + self._guards
        ]:
            return
        self._subs, self._timers, self._guards = subs, tmrs, guards
        self._ws = _rclpy.WaitSet(
            len(subs), 1 + len(guards), len(tmrs), 0, 0, 0, self._node.context.handle
        )

    def run_once(self, timeout_s: float) -> int:
        """Wait up to ``timeout_s`` [wall s] for a message or a timer, then run the callbacks:
        every queued message (subscription order), then every timer ready at that point.
        Returns the number of messages taken."""
        ws = self._ws
        ws.clear_entities()
        with ExitStack() as stack:
            for sub in self._subs:
                stack.enter_context(sub.handle)
                ws.add_subscription(sub.handle)
            for tmr in self._timers:
                stack.enter_context(tmr.handle)
                ws.add_timer(tmr.handle)
            for guard in self._guards:
                stack.enter_context(guard.handle)
                ws.add_guard_condition(guard.handle)
            stack.enter_context(self._sigint.handle)
            ws.add_guard_condition(self._sigint.handle)
            ws.wait(max(int(timeout_s * 1e9), 0))
            ready = ws.get_ready_entities("subscription")
        taken = 0
        for sub in self._subs:
            if sub.handle.pointer in ready:
                taken += take_all(sub)
        for tmr in self._timers:
            fire_if_ready(tmr)
        return taken

    def destroy(self) -> None:
        self._sigint.destroy()


def take_all(sub: Any) -> int:
    """Every queued message of ``sub`` to its callback, one by one (as the executor would)."""
    n = 0
    while True:
        with sub.handle:
            info = sub.handle.take_message(sub.msg_type, sub.raw)
        if info is None:
            return n
        if sub._callback_type is sub.CallbackType.MessageOnly:
            sub.callback(info[0])
        else:
            sub.callback(*info)
        n += 1


def fire_if_ready(tmr: Any) -> bool:
    """Run a timer's callback if it is due (call_timer first, as the executor does)."""
    with tmr.handle:
        if tmr.is_canceled() or not tmr.handle.is_timer_ready():
            return False
        tmr.handle.call_timer()
    tmr.callback()
    return True


def serve_executor(executor: Executor, max_callbacks: int = MAX_EXECUTOR_CALLBACKS) -> None:
    """Run what the executor finds ready now (one wait, no blocking)."""
    for _ in range(max_callbacks):
        try:
            handler, _, _ = executor.wait_for_ready_callbacks(timeout_sec=0.0)
        except TimeoutException:
            return
        handler()
        exc = handler.exception()
        if exc is not None:
            raise exc


def shutting_down(context: Any, grace_s: float = 0.5) -> bool:
    """True when ``context`` is shut down or goes down within ``grace_s``.

    For an exception caught in a spin loop: rclpy's SIGINT handling wakes the waits (guard
    condition) a moment before it shuts the context down, and an entity used in between can
    raise (e.g. ``take_message``: "Unable to convert call argument").  Such an exception is
    the shutdown, not an error, when the context goes down right after it.
    """
    deadline = time.monotonic() + grace_s
    while context.ok():
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.01)
    return True


def spin(
    node: Any,
    executor: Executor,
    busy: Callable[[], tuple[Sequence[Any], Sequence[Any]]],
    service_period_s: float = SERVICE_PERIOD_S,
    stop_requested: Callable[[], bool] = lambda: False,
) -> None:
    """Spin ``node`` (already added to ``executor``) until the context shuts down or
    ``stop_requested()`` is true (checked at least every ``service_period_s``).

    ``busy()`` returns the (subscriptions, timers) to wait on directly; it is called again after
    every executor pass (parameters may have added or removed entities, e.g. ``use_sim_time``
    and the ``/clock`` subscription).
    """
    direct = DirectWait(node, *busy())
    next_service = time.monotonic()
    try:
        while rclpy.ok(context=node.context) and not stop_requested():
            now = time.monotonic()
            if now >= next_service:
                serve_executor(executor)
                direct.set_entities(*busy())
                next_service = now + service_period_s
            direct.run_once(max(next_service - time.monotonic(), 0.0))
    except ShutdownException:
        pass
    except Exception:
        if not shutting_down(node.context):
            raise
    finally:
        direct.destroy()


def drain(
    node: Any,
    subscriptions: Sequence[Any],
    quiet_s: float = DRAIN_QUIET_S,
    limit_s: float = DRAIN_LIMIT_S,
) -> int:
    """Take what is still arriving on ``subscriptions`` until none has come for ``quiet_s``
    [wall s] or ``limit_s`` has passed (a node stopping with the context still up, so that
    messages already delivered to it reach their callbacks).  Returns the messages taken."""
    direct = DirectWait(node, subscriptions)
    taken = 0
    last = time.monotonic()
    deadline = last + limit_s
    try:
        while rclpy.ok(context=node.context):
            now = time.monotonic()
            if now >= deadline or now - last >= quiet_s:
                break
            # a wake-up without a message (a guard condition of the node) does not end it
            n = direct.run_once(min(last + quiet_s, deadline) - now)
            if n:
                taken += n
                last = time.monotonic()
    finally:
        direct.destroy()
    return taken


def spin_then_drain(
    node: Any,
    executor: Executor,
    busy: Callable[[], tuple[Sequence[Any], Sequence[Any]]],
    stop_requested: Callable[[], bool],
) -> int:
    """:func:`spin` until ``stop_requested()`` (or the context goes down), then :func:`drain`
    the busy subscriptions: a node that stops on a signal without losing what DDS already
    delivered to it.  Returns the messages the drain took."""
    spin(node, executor, busy, stop_requested=stop_requested)
    return drain(node, busy()[0])
