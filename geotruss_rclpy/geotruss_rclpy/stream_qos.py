"""Publisher QoS of the 50 Hz streams that runs are judged from (state, truth, commands, status).

Reliable, keep-last ``RECORDED_STREAM_DEPTH``: a reliable writer drops a sample from its history
once ``depth`` newer ones are queued, acknowledged or not, so with the default depth of 10 a
recorder starved of CPU for 0.2 s loses samples for good (a third of a climb's ``/sim/truth`` at
load average 26 on two cores).  250 samples are 5 s at 50 Hz.  Only the publishers take this
depth: each subscriber keeps its own (the controller takes the newest state, not a backlog).
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

RECORDED_STREAM_DEPTH = 250


def recorded_stream_qos() -> QoSProfile:
    """Reliable, volatile, keep-last RECORDED_STREAM_DEPTH."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=RECORDED_STREAM_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )
