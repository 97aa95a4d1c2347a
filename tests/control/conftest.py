"""Fixtures of the controller tests: synthetic flat-ground plans built from the truss model."""

from __future__ import annotations

import importlib.util

import pytest

from geotruss_control.config import ControllerConfig
from geotruss_control.kinematic_robot import synthetic_plan
from geotruss_core.step_plan import StepPlan

#: Left out where the ROS wheels or the built messages are missing (the rest needs neither).
collect_ignore = (
    []
    if all(importlib.util.find_spec(m) is not None for m in ("rclpy", "geotruss_msgs"))
    else ["test_controller_node.py"]
)


@pytest.fixture(scope="session")
def plan() -> StepPlan:
    return synthetic_plan(seed=0)


@pytest.fixture()
def config() -> ControllerConfig:
    return ControllerConfig()
