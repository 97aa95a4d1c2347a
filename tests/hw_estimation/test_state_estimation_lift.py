"""A wheel that hovers a few millimetres in a four-wheel stance: the estimator flags that wheel
off, not its diagonal partner.

Lifting one corner twists the support, and the leave-one-out geometry places the diagonally
opposite wheel about as far off its surface as the lifted one; only the forces tell them
apart.  The truth: FL 8 mm above the ground, the hubs moved 4 cm to the right so that RR
carries about 4 N (a lightly loaded wheel, above the 3 N contact threshold).
"""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from geotruss_core.truss.contact import Step, Surface
from geotruss_core.truss.geometry import WHEEL_NODES, nominal_nodes
from geotruss_hw.sensor_model import SensorFigures, SensorModel
from geotruss_hw.state_estimation import EstimatorConfig, StateEstimator
from geotruss_hw.state_estimation.model_truth import KnotTruth, knot_trajectory, static_truth

G, OFF = Surface.GROUND, Surface.NONE
HOVER = 0.008  # m, FL above the ground
HUB_SHIFT = 0.04  # m, towards -y (the right side)
HOLD = 150  # periods per configuration
SETTLE = 20  # periods after the lift before the flags are judged


def _hover_stance() -> tuple[np.ndarray, np.ndarray]:
    start = nominal_nodes()
    hover = start.copy()
    hover[WHEEL_NODES[0], 2] += HOVER
    for hub in (2, 3, 4, 5, 8):  # FT ML MR MB RT
        hover[hub, 1] -= HUB_SHIFT
    return start, hover


def test_the_truth_has_a_light_diagonal_wheel() -> None:
    _, hover = _hover_stance()
    fz = static_truth(hover, (OFF, G, G, G)).wheel_forces[:, 2]
    assert fz[0] == 0.0 and 3.5 < fz[3] < 5.0 and min(fz[1], fz[2]) > 50.0


@pytest.mark.parametrize("seed", range(6))
def test_the_hovering_wheel_is_off_and_its_diagonal_on(seed: int) -> None:
    start, hover = _hover_stance()
    knots = [KnotTruth(start, (G, G, G, G), {}), KnotTruth(hover, (OFF, G, G, G), {})]
    est = StateEstimator(
        EstimatorConfig(step=Step(0.10, 0.0), initial_nodes=start, force_filter=0.3)
    )
    sensors = SensorModel(SensorFigures(), seed=seed)
    flags: Counter[tuple[bool, ...]] = Counter()
    for k, (sample, truth) in enumerate(knot_trajectory(knots, hold=HOLD)):
        estimate = est.update(sensors.measure(sample), None)
        if truth.knot == 1 and k >= HOLD + SETTLE:
            flags[tuple(bool(c) for c in estimate.wheels.contact)] += 1
    right = flags[(False, True, True, True)]
    assert right >= 0.99 * sum(flags.values()), flags
