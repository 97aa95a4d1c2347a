"""``geotruss-replay RUN.mcap [--rate X] [--topics ...] [--compare]``: republish a recorded run.

The recorded CDR bytes are published unchanged (``Publisher.publish(bytes)``) on the recorded
topic names, in log-time order, with the recorded spacing divided by ``--rate`` (``--rate 0``:
as fast as possible).  Default topics: ``/truss_state``, ``/step_plan`` (transient-local, as the
planner latches it) and ``/clock`` when recorded, so a controller started with
``use_sim_time:=true`` sees the run's own clock.  Never republished by default:
``/actuator_command`` (the controller under test produces it) and ``/controller_status``.

``--compare`` subscribes to ``/actuator_command`` during the replay and compares the fresh
commands with the recorded ones (:func:`compare_commands`): each fresh command is paired with
the recorded command of nearest header stamp (``--match stamp``, within ``--tolerance``), or by
order (``--match order``: the i-th fresh with the i-th recorded).  It prints (and with
``--compare-json`` writes) the RMS and max differences of the member rates [m/s] and wheel
speeds [rad/s].  Exit codes: 0 done, 1 interrupted, 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import ConfigError, RecordingError
from .mcap_reader import RawMessage, Recording, read_recording

DEFAULT_TOPICS = ("/truss_state", "/step_plan", "/clock")
COMMAND_TOPIC = "/actuator_command"
F = NDArray[np.float64]


@dataclass(frozen=True)
class Commands:
    """Command samples: header stamps [s] (N,), member rates (N, 21), wheel speeds (N, 4)."""

    stamp: F
    member_rates: F
    wheel_speeds: F

    @classmethod
    def from_messages(cls, msgs: Sequence[Any]) -> Commands:
        return cls(
            stamp=np.array(
                [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in msgs], dtype=float
            ),
            member_rates=np.array([list(m.member_rates) for m in msgs], dtype=float).reshape(
                -1, 21
            ),
            wheel_speeds=np.array([list(m.wheel_speeds) for m in msgs], dtype=float).reshape(-1, 4),
        )


@dataclass(frozen=True)
class CommandComparison:
    match: str
    recorded: int
    fresh: int
    matched: int
    member_rate_rms: float | None  # [m/s], over matched pairs and the 21 members
    member_rate_max: float | None  # [m/s]
    wheel_speed_rms: float | None  # [rad/s]
    wheel_speed_max: float | None  # [rad/s]

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def text(self) -> str:
        mr, mm = self.member_rate_rms, self.member_rate_max
        wr, wm = self.wheel_speed_rms, self.wheel_speed_max
        if not self.matched or mr is None or mm is None or wr is None or wm is None:
            return (
                f"command comparison ({self.match}): no fresh command matched a recorded one "
                f"(fresh {self.fresh}, recorded {self.recorded})"
            )
        return (
            f"command comparison ({self.match}): {self.matched} matched of {self.fresh} fresh / "
            f"{self.recorded} recorded; member rates RMS {mr * 1e3:.4f} mm/s "
            f"(max {mm * 1e3:.4f}); wheel speeds RMS {wr:.4f} rad/s (max {wm:.4f})"
        )


def compare_commands(
    recorded: Commands, fresh: Commands, *, match: str = "stamp", tolerance_s: float = 0.01
) -> CommandComparison:
    """Pair fresh with recorded commands and measure their differences (ROS-free)."""
    if match not in ("stamp", "order"):
        raise ConfigError(f"match must be 'stamp' or 'order', got {match!r}")
    nr, nf = recorded.stamp.size, fresh.stamp.size
    pairs: list[tuple[int, int]] = []
    if nr and nf:
        if match == "order":
            pairs = [(i, i) for i in range(min(nr, nf))]
        else:
            order = np.argsort(recorded.stamp)
            rs = recorded.stamp[order]
            idx = np.clip(np.searchsorted(rs, fresh.stamp), 0, nr - 1)
            prev = np.clip(idx - 1, 0, nr - 1)
            best = np.where(
                np.abs(rs[prev] - fresh.stamp) < np.abs(rs[idx] - fresh.stamp), prev, idx
            )
            for f_i, r_i in enumerate(best):
                if abs(rs[r_i] - fresh.stamp[f_i]) <= tolerance_s:
                    pairs.append((int(order[r_i]), f_i))
    if not pairs:
        return CommandComparison(match, nr, nf, 0, None, None, None, None)
    ri = np.array([p[0] for p in pairs])
    fi = np.array([p[1] for p in pairs])
    dm = fresh.member_rates[fi] - recorded.member_rates[ri]
    dw = fresh.wheel_speeds[fi] - recorded.wheel_speeds[ri]
    return CommandComparison(
        match=match,
        recorded=nr,
        fresh=nf,
        matched=len(pairs),
        member_rate_rms=float(np.sqrt(np.mean(dm**2))),
        member_rate_max=float(np.max(np.abs(dm))),
        wheel_speed_rms=float(np.sqrt(np.mean(dw**2))),
        wheel_speed_max=float(np.max(np.abs(dw))),
    )


@dataclass(frozen=True)
class ReplayPlan:
    """What will be published: messages in log-time order, with their offsets [s]."""

    messages: tuple[RawMessage, ...]
    offsets_s: tuple[float, ...]
    topics: tuple[str, ...]
    transient_local: frozenset[str]


def plan_replay(rec: Recording, topics: Sequence[str] | None) -> ReplayPlan:
    """Select and order the messages to republish; raises :class:`ConfigError` for bad topics."""
    if topics:
        missing = [t for t in topics if t not in rec.channels]
        if missing:
            raise ConfigError(
                f"topic(s) {', '.join(missing)} not in {rec.report.path} "
                f"(recorded: {', '.join(sorted(rec.channels))})"
            )
        chosen = tuple(topics)
    else:
        chosen = tuple(t for t in DEFAULT_TOPICS if rec.count(t))
    msgs = sorted((m for t in chosen for m in rec.messages.get(t, ())), key=lambda m: m.log_time_ns)
    t0 = msgs[0].log_time_ns if msgs else 0
    latched = frozenset(
        t
        for t in chosen
        if "transient_local" in rec.channels[t].metadata.get("offered_qos_profiles", "")
        or t == "/step_plan"
    )
    return ReplayPlan(
        tuple(msgs), tuple((m.log_time_ns - t0) * 1e-9 for m in msgs), chosen, latched
    )


SPIN_JOIN_TIMEOUT_S = 5.0  # s the spin thread gets to leave after the executor's shutdown


def _run_ros(args: argparse.Namespace, rec: Recording, plan: ReplayPlan) -> int:
    # the project's DDS rule (the venv's start-up hook sets the same defaults)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from .recorder_node import import_message_type

    types = {t: import_message_type(rec.channels[t].type_name) for t in plan.topics}
    rclpy.init()
    node = rclpy.create_node("replay")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    fresh: list[Any] = []
    lock = threading.Lock()
    interrupted = False
    published = 0
    spinner: threading.Thread | None = None
    try:
        pubs = {}
        for t in plan.topics:
            qos = QoSProfile(
                depth=1 if t in plan.transient_local else 100,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=(
                    DurabilityPolicy.TRANSIENT_LOCAL
                    if t in plan.transient_local
                    else DurabilityPolicy.VOLATILE
                ),
            )
            pubs[t] = node.create_publisher(types[t], t, qos)
        if args.compare:
            cmd_type = import_message_type("geotruss_msgs/msg/ActuatorCommand")

            def on_cmd(msg: Any) -> None:
                with lock:
                    fresh.append(msg)

            node.create_subscription(cmd_type, COMMAND_TOPIC, on_cmd, 1000)
        spinner = threading.Thread(target=_spin, args=(executor,), daemon=True)
        spinner.start()
        deadline = time.monotonic() + args.wait_subscribers
        first = next((t for t in plan.topics if t != "/clock"), None)
        while first and time.monotonic() < deadline and pubs[first].get_subscription_count() == 0:
            time.sleep(0.05)
        if args.compare:  # the controller's command publisher must be matched before we start
            while time.monotonic() < deadline and node.count_publishers(COMMAND_TOPIC) == 0:
                time.sleep(0.05)
            time.sleep(0.2)
        start = time.monotonic()
        for msg, off in zip(plan.messages, plan.offsets_s, strict=True):
            if not rclpy.ok():
                interrupted = True
                break
            if args.rate > 0.0:
                delay = start + off / args.rate - time.monotonic()
                if delay > 0.0:
                    time.sleep(delay)
            pubs[msg.topic].publish(msg.data)
            published += 1
        time.sleep(args.settle if args.compare else 0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        interrupted = True
    finally:
        executor.shutdown(timeout_sec=1.0)
        if spinner is not None:
            # the spin thread must have left rclpy's wait before the node and the context go:
            # destroying them under it aborts the process at exit ("terminate called without an
            # active exception", exit -6, after a complete replay)
            spinner.join(timeout=SPIN_JOIN_TIMEOUT_S)
            if spinner.is_alive():
                print(
                    "geotruss-replay: warning: the spin thread did not stop within "
                    f"{SPIN_JOIN_TIMEOUT_S:.0f} s",
                    file=sys.stderr,
                )
        node.destroy_node()
        rclpy.try_shutdown()
    elapsed = time.monotonic() - start if "start" in locals() else 0.0
    print(
        f"geotruss-replay: published {published} of {len(plan.messages)} messages on "
        f"{', '.join(plan.topics)} in {elapsed:.2f} s"
    )
    if args.compare:
        recorded = Commands.from_messages([m for _, m in rec.decoded(COMMAND_TOPIC)])
        with lock:
            got = Commands.from_messages(list(fresh))
        cmp = compare_commands(recorded, got, match=args.match, tolerance_s=args.tolerance)
        print(f"geotruss-replay: {cmp.text()}")
        if args.compare_json:
            Path(args.compare_json).write_text(json.dumps(cmp.to_dict(), indent=2) + "\n")
    return 1 if interrupted else 0


def _spin(executor: Any) -> None:
    from rclpy.executors import ExternalShutdownException

    try:
        executor.spin()
    except (ExternalShutdownException, KeyboardInterrupt):
        pass


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="geotruss-replay",
        description="Republish a recorded GeoTrussRover run with its original timing.",
    )
    ap.add_argument("mcap", help="the recording (RUN.mcap)")
    ap.add_argument(
        "--rate", type=float, default=1.0, help="time scale (2: twice as fast; 0: ASAP)"
    )
    ap.add_argument("--topics", nargs="+", help=f"topics to republish (default {DEFAULT_TOPICS})")
    ap.add_argument("--compare", action="store_true", help="compare fresh /actuator_command")
    ap.add_argument("--match", choices=("stamp", "order"), default="stamp")
    ap.add_argument("--tolerance", type=float, default=0.01, help="stamp match tolerance [s]")
    ap.add_argument("--compare-json", help="write the comparison to this JSON file")
    ap.add_argument(
        "--wait-subscribers",
        type=float,
        default=2.0,
        help="wait up to this long for a subscriber before starting [s]",
    )
    ap.add_argument(
        "--settle",
        type=float,
        default=1.0,
        help="with --compare: wait this long after the last message [s]",
    )
    args = ap.parse_args(argv)
    if args.rate < 0.0:
        print("geotruss-replay: error: --rate must be >= 0", file=sys.stderr)
        return 2
    try:
        rec = read_recording(args.mcap)
        if rec.report.warning():
            print(f"geotruss-replay: {rec.report.warning()}", file=sys.stderr)
        plan = plan_replay(rec, args.topics)
        if not plan.messages:
            raise ConfigError(f"nothing to replay in {args.mcap} on {', '.join(plan.topics)}")
        return _run_ros(args, rec, plan)
    except RecordingError as err:
        print(f"geotruss-replay: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
