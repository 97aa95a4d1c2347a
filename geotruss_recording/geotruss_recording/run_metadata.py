"""Metadata records of a recording (ROS-free helpers; values are strings, as MCAP requires).

Record names written by the recorder:

- ``geotruss.run``: ``git_revision``, ``git_dirty``, ``start_time_utc``, ``hostname``,
  ``ros_domain_id``, ``rmw``, ``step_height_m``, ``scenario``, ``run_label``, ``output``;
- ``geotruss.parameters``: every recorder parameter (lists as JSON);
- ``geotruss.plan``: one record per received ``StepPlan`` (:func:`plan_metadata`);
- ``geotruss.counts``: at close, messages per topic (JSON) and the total, duration, file size.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
from collections.abc import Mapping
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

RUN = "geotruss.run"
PARAMETERS = "geotruss.parameters"
PLAN = "geotruss.plan"
COUNTS = "geotruss.counts"


def git_revision(directory: str | Path | None = None, timeout_s: float = 3.0) -> tuple[str, bool]:
    """``(HEAD revision, dirty)`` of the checkout holding ``directory``; ``("unknown", False)``."""
    d = Path(directory) if directory else Path(__file__).resolve().parent
    try:
        rev = subprocess.run(
            ["git", "-C", str(d), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=timeout_s,
            check=False,
        )
        if rev.returncode != 0:
            return "unknown", False
        status = subprocess.run(
            ["git", "-C", str(d), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=timeout_s,
            check=False,
        )
        return rev.stdout.strip(), bool(status.stdout.strip())
    except (OSError, subprocess.SubprocessError):
        return "unknown", False


def _s(v: Any) -> str:
    if isinstance(v, (list, tuple, dict)):
        return json.dumps(v)
    return str(v)


def run_metadata(
    *, git_dir: str, step_height: float, scenario: str, run_label: str, output: Path
) -> dict[str, str]:
    rev, dirty = git_revision(git_dir or None)
    return {
        "git_revision": rev,
        "git_dirty": str(dirty).lower(),
        "start_time_utc": datetime.now(UTC).isoformat(),
        "hostname": socket.gethostname(),
        "ros_domain_id": os.environ.get("ROS_DOMAIN_ID", "0"),
        "rmw": os.environ.get("RMW_IMPLEMENTATION", ""),
        "step_height_m": repr(float(step_height)),
        "scenario": scenario,
        "run_label": run_label,
        "output": str(output),
    }


def parameters_metadata(values: Mapping[str, Any]) -> dict[str, str]:
    return {k: _s(v) for k, v in sorted(values.items())}


def _stats(prefix: str, st: Any) -> dict[str, str]:
    out: dict[str, str] = {}
    for name in (
        "computed",
        "objective_evaluations",
        "constraint_evaluations",
        "jacobian_evaluations",
        "iterations",
        "synthesis_time_s",
    ):
        if hasattr(st, name):
            v = getattr(st, name)
            out[f"{prefix}.{name}"] = str(bool(v)).lower() if isinstance(v, bool) else repr(v)
    return out


def plan_metadata(plan: Any, index: int = 0) -> dict[str, str]:
    """Scalar fields, per-phase summaries and solver statistics of a ``StepPlan`` message.

    ``plan`` is any object with the ``StepPlan`` attributes (rclpy or ``mcap_ros2`` message).
    """
    stamp = getattr(getattr(plan, "header", None), "stamp", None)
    out: dict[str, str] = {
        "index": str(index),
        "stamp": f"{getattr(stamp, 'sec', 0)}.{getattr(stamp, 'nanosec', 0):09d}",
    }
    for name in (
        "source_height",
        "target_height",
        "step_distance",
        "member_force_limit",
        "friction",
    ):
        out[name] = repr(float(getattr(plan, name, float("nan"))))
    out["cache_key"] = str(getattr(plan, "cache_key", ""))
    phases = list(getattr(plan, "phases", []))
    out["n_phases"] = str(len(phases))
    out["phases"] = json.dumps(
        [
            {
                "name": str(ph.name),
                "contact_phase": int(ph.contact_phase),
                "method": str(ph.method),
                "reason": str(ph.reason),
                "knots": len(ph.knots),
                "min_load_multiplier": float(ph.min_load_multiplier),
                "min_stroke_reserve": float(ph.min_stroke_reserve),
            }
            for ph in phases
        ]
    )
    out["recomputed_phases"] = json.dumps([str(p.name) for p in phases if p.method == "recomputed"])
    out["nominal_lengths"] = json.dumps([float(x) for x in getattr(plan.nominal, "lengths", [])])
    out.update(_stats("primitive_stats", getattr(plan, "primitive_stats", None)))
    out.update(_stats("full_stats", getattr(plan, "full_stats", None)))
    return out


def counts_metadata(counts: Mapping[str, int], duration_s: float) -> dict[str, str]:
    return {
        "message_counts": json.dumps(dict(sorted(counts.items()))),
        "total_messages": str(sum(counts.values())),
        "duration_s": f"{duration_s:.3f}",
        "closed_time_utc": datetime.now(UTC).isoformat(),
    }
