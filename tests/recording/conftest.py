"""Shared fixtures of the recording tests (helpers live in recording_*.py beside this file)."""

from __future__ import annotations

import importlib.util
import os
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

HAVE_MSGS = importlib.util.find_spec("geotruss_msgs") is not None


def ros_test_env(domain_id: int) -> dict[str, str]:
    """Environment of a ROS test process: localhost-only DDS on its own domain."""
    from geotruss_planner import rosenv

    env = rosenv.ros_env(domain_id=domain_id)
    extra = [str(REPO / p) for p in ("geotruss_hw", "geotruss_planner")] + [str(HERE)]
    env["PYTHONPATH"] = os.pathsep.join(extra + [p for p in [env.get("PYTHONPATH", "")] if p])
    env["PYTHONUNBUFFERED"] = "1"
    return env


@pytest.fixture
def ros_env() -> Iterator[dict[str, str]]:
    """A ROS environment with a domain id no other test graph on this machine holds."""
    from geotruss_planner import rosenv

    with rosenv.reserve_domain_id() as domain_id:
        yield ros_test_env(domain_id)


requires_msgs = pytest.mark.skipif(not HAVE_MSGS, reason="geotruss_msgs is not built")
