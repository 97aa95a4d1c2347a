"""The sensor model: deterministic with a seed, exact with the ideal figures (bus quantisation
only), its errors have the stated sizes, and latency delays by whole periods."""

from __future__ import annotations

import numpy as np

from geotruss_core.truss.geometry import nominal_nodes
from geotruss_core.truss.kinematics import member_lengths
from geotruss_hw.sensor_model import SensorFigures, SensorModel, TruthSample

LENGTHS = member_lengths(nominal_nodes())
RNG = np.random.default_rng(7)
TENSIONS = RNG.uniform(-40, 40, 21)


STILL = np.zeros(21)


def _truth(k: int, rates=STILL) -> TruthSample:
    return TruthSample(
        0.02 * k, LENGTHS, TENSIONS + k, rates, np.full(4, 0.01 * k), np.full(4, 0.5)
    )


def test_same_seed_same_measurements_other_seed_other():
    a = [SensorModel(seed=5).measure(_truth(k)).forces for k in range(3)]
    b = [SensorModel(seed=5).measure(_truth(k)).forces for k in range(3)]
    c = [SensorModel(seed=6).measure(_truth(k)).forces for k in range(3)]
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[0], c[0])


def test_ideal_figures_reproduce_truth_to_the_bus_lsb():
    m = SensorModel(SensorFigures.ideal(), seed=1).measure(_truth(3))
    assert np.abs(m.forces - (TENSIONS + 3)).max() <= 0.005 + 1e-12
    assert np.abs(m.lengths - LENGTHS).max() <= 2.5e-6 + 1e-12
    assert np.abs(m.wheel_angles - 0.03).max() <= 5e-5 + 1e-12


def test_error_sizes_match_the_figures():
    f = SensorFigures()
    model = SensorModel(f, seed=11)
    n = 2000
    errs = np.array([model.sample(_truth(0)).forces - TENSIONS for _ in range(n)])
    static = (1 + model.force_gain) * TENSIONS + model.force_bias - TENSIONS
    white = errs - static
    assert abs(white.std() - f.force_noise) < 0.05 * f.force_noise + f.force_quantum
    assert np.abs(white.mean(axis=0)).max() < 0.1
    moving = np.array(
        [model.sample(_truth(0, rates=np.full(21, 0.005))).forces - TENSIONS for _ in range(n)]
    )
    assert np.allclose((moving - errs).mean(axis=0), -f.force_friction, atol=0.1)
    assert np.allclose(model.homing_offset, SensorModel(f, seed=11).homing_offset)


def test_latency_is_whole_periods():
    model = SensorModel(SensorFigures.ideal().with_(latency_periods=2), seed=0)
    out = [model.measure(_truth(k)) for k in range(6)]
    for k in range(2, 6):
        assert np.allclose(out[k].forces, TENSIONS + (k - 2), atol=0.006)
        assert out[k].stamp == _truth(k).stamp
