"""Fixtures for the CAN bridge tests (see hw_rig.py)."""

from __future__ import annotations

import importlib.util
import os
from collections.abc import Callable, Iterator
from typing import Any

import pytest
from hw_rig import Rig

#: Left out where the ROS wheels or the built messages are missing (the rest needs neither).
collect_ignore = (
    []
    if all(importlib.util.find_spec(m) is not None for m in ("rclpy", "geotruss_msgs"))
    else ["test_hw_node.py", "test_hw_estimation_node.py"]
)

# The in-process node reads the discovery range at rclpy.init: DDS stays on this machine even when
# the calling shell says otherwise.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"


@pytest.fixture
def make_rig() -> Iterator[Callable[..., Rig]]:
    rigs: list[Rig] = []

    def make(**kwargs: Any) -> Rig:
        rig = Rig(**kwargs)
        rigs.append(rig)
        return rig

    yield make
    for rig in rigs:
        rig.close()


@pytest.fixture
def rig(make_rig: Callable[..., Rig]) -> Rig:
    return make_rig()
