"""Fixtures of the sim tests: the shared ROS environment plus MuJoCo's headless renderer, and a
spawner whose processes wait 30 s by default."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from proc_helpers import spawner
from sim_helpers import Proc


@pytest.fixture
def sim_ros_env(ros_env: dict[str, str]) -> dict[str, str]:
    """ros_env (DDS rule, own domain id, logs in tmp_path) with MUJOCO_GL=egl."""
    return {**ros_env, "MUJOCO_GL": "egl"}


@pytest.fixture
def sim_spawn(tmp_path: Path) -> Iterator[Callable[..., Proc]]:
    """sim_spawn(name, argv, env) -> Proc; every process group is killed at teardown."""
    yield from spawner(tmp_path, Proc)
