"""The estimator along the 0.10 m plan's knots, fed through the sensor model: contact flags,
surfaces, phase, pose and wheel loads against the model truth, within stated bounds.

Each knot is held 8 control periods here (CI time); docs/STATE_ESTIMATION.md has the time-true
run (scripts/score_state_estimator.py).  Bounds: the ideal-sensor run measures the estimator's
own error (odometry of discrete knots, filter lag at load steps); the sensor-model run adds the
figures of geotruss_hw.sensor_model.
"""

from __future__ import annotations

import numpy as np
import pytest

from geotruss_core.truss.contact import Step
from geotruss_hw.sensor_model import SensorFigures, SensorModel
from geotruss_hw.state_estimation import EstimatorConfig, StateEstimator
from geotruss_hw.state_estimation.model_truth import knot_trajectory
from geotruss_hw.state_estimation.scoring import EstimatorScore, score_run

PLAN_HEIGHT = 0.10  # m, as the plan_knots fixture

HOLD = 8
DEG = np.pi / 180.0


def _planned(record) -> tuple[int, int, int, int]:
    """The active knot's planned surfaces, as the controller knows them."""
    a, b, c, d = (int(x) for x in record.surfaces)
    return a, b, c, d


def _run(knots, figures: SensorFigures, seed: int, force_filter: float) -> EstimatorScore:
    traj = knot_trajectory(knots, hold=HOLD)
    cfg = EstimatorConfig(
        step=Step(PLAN_HEIGHT, 0.0), initial_nodes=knots[0].nodes, force_filter=force_filter
    )
    est = StateEstimator(cfg)
    sensors = SensorModel(figures, seed=seed)
    estimates = [est.update(sensors.measure(s), _planned(r)) for s, r in traj]
    return score_run([r for _, r in traj], estimates, lag=figures.latency_periods, settle=4)


@pytest.fixture(scope="module")
def ideal_score(plan_knots) -> EstimatorScore:
    return _run(plan_knots, SensorFigures.ideal(), seed=0, force_filter=1.0)


@pytest.fixture(scope="module")
def noisy_score(plan_knots) -> EstimatorScore:
    return _run(plan_knots, SensorFigures(), seed=3, force_filter=0.3)


def test_ideal_sensors_recover_the_state(ideal_score):
    s = ideal_score
    assert s.contact_agreement == 1.0 and s.surface_agreement == 1.0 and s.phase_agreement == 1.0
    assert s.max_z_error < 1e-4  # m: three or more wheels on known surfaces in every knot
    assert s.max_roll_pitch_error < 0.05 * DEG
    assert s.max_xy_error < 0.01  # m: wheel odometry over discrete knots (no lateral slip model)
    assert s.max_yaw_error < 1.0 * DEG
    assert s.max_normal_force_error < 0.05  # N: bus quantisation only (0.01 N, 5 um), no filter
    assert s.max_gravity_tilt_error < 1e-3


def test_sensor_model_run_within_bounds(noisy_score):
    s = noisy_score
    assert s.wheel_contact_agreement >= 0.97
    assert s.surface_agreement >= s.contact_agreement - 1e-12  # surfaces never worse than flags
    assert s.max_z_error < 0.002 and s.max_roll_pitch_error < 0.3 * DEG
    assert s.max_xy_error < 0.02 and s.max_yaw_error < 1.5 * DEG
    assert s.steady_max_normal_force_error < 8.0  # N, of a 120 N robot (measured 6.6 N)
    # attitude from the member forces alone is coarse (measured 12 degrees at worst): the pose
    # takes roll and pitch from the contacts; gravity only checks them
    assert s.max_gravity_tilt_error < 15.0 * DEG
    assert s.pose_within_3sigma >= 0.98  # the reported covariance is not overconfident
