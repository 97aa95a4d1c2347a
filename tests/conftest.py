"""Shared test set-up: the helpers in tests/proc_helpers.py importable from every test folder,
and the fixtures of the folders that start ROS processes (isolated DDS environment, process
spawner)."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from proc_helpers import Proc, spawner  # tests/ is on pytest's pythonpath (pyproject.toml)

from geotruss_core import ros_environment as rosenv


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
    """spawn(name, argv, env) -> Proc with the default 20 s waits."""
    yield from spawner(tmp_path)
