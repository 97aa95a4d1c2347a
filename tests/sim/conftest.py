"""Fixtures of the sim tests: isolated ROS environments and process helpers."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from sim_helpers import Proc

from geotruss_planner import rosenv


@pytest.fixture
def sim_ros_env(tmp_path: Path) -> Iterator[dict[str, str]]:
    """DDS rule (LOCALHOST), a ROS domain id no concurrent test holds, ROS logs in tmp_path."""
    with rosenv.reserve_domain_id() as domain_id:
        env = rosenv.ros_env(domain_id=domain_id)
        env["ROS_LOG_DIR"] = str(tmp_path / "ros_log")
        env["PYTHONUNBUFFERED"] = "1"
        env["MUJOCO_GL"] = "egl"
        yield env


@pytest.fixture
def sim_spawn(tmp_path: Path) -> Iterator[Callable[..., Proc]]:
    """sim_spawn(name, argv, env) -> Proc; every process group is killed at teardown."""
    procs: list[Proc] = []

    def _spawn(name: str, argv: list[str], env: dict[str, str]) -> Proc:
        proc = Proc(argv, env, tmp_path / f"{name}.log")
        procs.append(proc)
        return proc

    yield _spawn
    for proc in procs:
        proc.stop()
