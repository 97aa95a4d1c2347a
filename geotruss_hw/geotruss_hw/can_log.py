"""Every CAN frame on the bridge's bus, written to a file that CAN tools read.

A listener: a second python-can bus on the bridge's interface and channel, read by a
``can.Notifier`` thread into ``can.Logger``.  The file format follows the extension (python-can's
writers): ``.log`` is candump's ``-L`` format (``(1734647400.123456) can0 101#0011223344556677``;
``candump -l`` writes it, ``canplayer -I FILE`` replays it, ``log2asc`` converts it), ``.asc`` is
Vector ASCII, ``.blf`` Vector binary, ``.csv`` python-can's CSV.  Read any of them back with
``can.LogReader(path)``.

What the listener sees: on a ``virtual`` bus every frame another bus of the process sends on the
channel (the bridge's set-points and heartbeats, the emulated modules' feedback); on SocketCAN
every frame on the wire plus the frames this host sends (the kernel loops a socket's frames back
to the host's other sockets by default), i.e. what ``candump can0`` shows.  Timestamps are the
bus's receive times.

:meth:`CanTrafficLog.close` stops the thread, writes the frames still queued and closes the file,
so every frame that crossed the bus before it is in the file.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

import can

from .errors import BusError

#: file extensions python-can has a writer for (the format follows the extension)
CAN_LOG_SUFFIXES = (".log", ".asc", ".blf", ".csv")


class CanTrafficLog:
    """Logs every frame on ``interface``/``channel`` to ``path`` (see the module doc).

    ``bus_kwargs``: further arguments of the listener's ``can.Bus`` (``bitrate`` for interfaces
    that take one).  Raises :class:`BusError` when the file type is not one python-can writes or
    the listener bus or file cannot be opened.  ``counts``: frames written per arbitration id.
    """

    def __init__(self, path: str | Path, interface: str, channel: str, **bus_kwargs: Any):
        self.path = Path(path)
        if self.path.suffix.lower() not in CAN_LOG_SUFFIXES:
            raise BusError(
                f"can_log {str(self.path)!r}: the file type follows the extension, one of "
                f"{', '.join(CAN_LOG_SUFFIXES)}"
            )
        self.counts: Counter[int] = Counter()
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._writer = can.Logger(str(self.path))
        except (OSError, ValueError) as err:
            raise BusError(f"can_log {str(self.path)!r}: cannot open ({err})") from err
        try:
            self._bus = can.Bus(interface=interface, channel=channel, **bus_kwargs)
        except (can.CanError, OSError, ValueError, ImportError) as err:
            self._writer.stop()
            raise BusError(
                f"can_log: cannot open a listener bus on {interface}:{channel} ({err})"
            ) from err
        self._notifier: can.Notifier | None = can.Notifier(self._bus, [self._on_frame])

    def _on_frame(self, msg: can.Message) -> None:
        self.counts[int(msg.arbitration_id)] += 1
        self._writer.on_message_received(msg)

    @property
    def frames(self) -> int:
        """Frames written so far."""
        return sum(self.counts.values())

    def close(self) -> None:
        """Stop listening, write what is still queued, close the file (idempotent)."""
        if self._notifier is None:
            return
        self._notifier.stop()
        self._notifier = None
        try:
            while (msg := self._bus.recv(timeout=0.0)) is not None:
                self._on_frame(msg)
        finally:
            self._bus.shutdown()
            self._writer.stop()
