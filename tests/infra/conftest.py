"""Fixtures for the infrastructure tests: isolated ROS environments and process helpers."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from infra_helpers import Proc

from geotruss_planner import rosenv


@pytest.fixture
def ros_env(tmp_path: Path) -> Iterator[dict[str, str]]:
    """Environment for the ROS processes of one test: the DDS rule (LOCALHOST), a ROS domain id
    that no other concurrently running test holds, and ROS logs under tmp_path."""
    with rosenv.reserve_domain_id() as domain_id:
        env = rosenv.ros_env(domain_id=domain_id)
        env["ROS_LOG_DIR"] = str(tmp_path / "ros_log")
        env["PYTHONUNBUFFERED"] = "1"
        yield env


@pytest.fixture
def spawn(tmp_path: Path) -> Iterator[Callable[..., Proc]]:
    """spawn(name, argv, env) -> Proc; every process is killed (group) at teardown."""
    procs: list[Proc] = []

    def _spawn(name: str, argv: list[str], env: dict[str, str]) -> Proc:
        proc = Proc(argv, env, tmp_path / f"{name}.log")
        procs.append(proc)
        return proc

    yield _spawn
    for proc in procs:
        proc.stop()
