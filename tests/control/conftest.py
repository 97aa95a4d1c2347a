"""Fixtures of the controller tests: synthetic flat-ground plans built from the truss model."""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import pytest  # noqa: E402

from geotruss_control.config import ControllerConfig  # noqa: E402
from geotruss_control.kinematic_robot import synthetic_plan  # noqa: E402
from geotruss_core.step_plan import StepPlan  # noqa: E402


@pytest.fixture(scope="session")
def plan() -> StepPlan:
    return synthetic_plan(seed=0)


@pytest.fixture()
def config() -> ControllerConfig:
    return ControllerConfig()
