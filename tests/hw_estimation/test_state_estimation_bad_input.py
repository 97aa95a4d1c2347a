"""Bad input to the estimator and the sensor model gets a clear StateEstimationError."""

from __future__ import annotations

import numpy as np
import pytest

from geotruss_core.errors import GeoTrussError
from geotruss_core.truss.contact import Step
from geotruss_core.truss.geometry import nominal_nodes
from geotruss_core.truss.kinematics import member_lengths
from geotruss_hw.sensor_model import SensorFigures, TruthSample
from geotruss_hw.state_estimation import (
    BusMeasurement,
    EstimatorConfig,
    StateEstimationError,
    StateEstimator,
)

NODES = nominal_nodes()
LENGTHS = member_lengths(NODES)


ZEROS21 = np.zeros(21)
ZEROS4 = np.zeros(4)


def _m(stamp=0.02, lengths=LENGTHS, forces=ZEROS21, angles=ZEROS4, speeds=ZEROS4):
    return BusMeasurement(stamp, lengths, forces, angles, speeds)


def test_error_root_is_the_project_root():
    assert issubclass(StateEstimationError, GeoTrussError)


@pytest.mark.parametrize(
    ("kwargs", "text"),
    [
        ({"lengths": np.full(21, np.nan)}, "lengths must be finite"),
        ({"lengths": np.zeros(20)}, "shape (21,)"),
        ({"forces": np.zeros((21, 1))}, "forces must have shape (21,)"),
        ({"angles": [0, 0, np.inf, 0]}, "wheel_angles must be finite"),
        ({"speeds": "fast"}, "wheel_speeds must be numbers"),
        ({"stamp": float("nan")}, "stamp must be a finite time"),
    ],
)
def test_bad_measurement(kwargs, text):
    with pytest.raises(StateEstimationError, match=text.replace("(", r"\(").replace(")", r"\)")):
        _m(**kwargs)


def test_bad_config():
    with pytest.raises(StateEstimationError, match="contact_off"):
        EstimatorConfig(Step(0.1), NODES, contact_on=2.0, contact_off=3.0)
    with pytest.raises(StateEstimationError, match="initial_nodes must have shape"):
        EstimatorConfig(Step(0.1), np.zeros((8, 3)))
    with pytest.raises(StateEstimationError, match="force_filter"):
        EstimatorConfig(Step(0.1), NODES, force_filter=0.0)


def test_out_of_stroke_and_out_of_order():
    est = StateEstimator(EstimatorConfig(Step(0.1), NODES))
    bad = LENGTHS.copy()
    bad[4] = 0.2
    with pytest.raises(StateEstimationError, match="member 4 length 0.2000 m is outside"):
        est.update(_m(lengths=bad))
    est.update(_m(stamp=0.04))
    with pytest.raises(StateEstimationError, match="time order"):
        est.update(_m(stamp=0.04))
    with pytest.raises(StateEstimationError, match="BusMeasurement"):
        est.update({"stamp": 0.06})  # type: ignore[arg-type]


def test_bad_sensor_input():
    with pytest.raises(StateEstimationError, match="force_noise"):
        SensorFigures(force_noise=-1.0)
    with pytest.raises(StateEstimationError, match="tensions must be finite"):
        TruthSample(0.0, LENGTHS, np.full(21, np.nan), np.zeros(21), np.zeros(4), np.zeros(4))
