"""Paths, environment and markers shared by the recording tests (imported by module name)."""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
HAVE_MSGS = importlib.util.find_spec("geotruss_msgs") is not None

requires_msgs = pytest.mark.skipif(not HAVE_MSGS, reason="geotruss_msgs is not built")


def ros_test_env(domain_id: int) -> dict[str, str]:
    """Environment of a ROS test process: localhost-only DDS on its own domain."""
    from geotruss_core import ros_environment as rosenv

    env = rosenv.ros_env(domain_id=domain_id)
    packages = ("geotruss_recording", "geotruss_rclpy", "geotruss_core")
    extra = [str(REPO / p) for p in packages] + [str(HERE)]
    env["PYTHONPATH"] = os.pathsep.join(extra + [p for p in [env.get("PYTHONPATH", "")] if p])
    env["PYTHONUNBUFFERED"] = "1"
    return env
