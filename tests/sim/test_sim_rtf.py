"""The bare simulator (no ROS) runs well above real time: a real-time factor of at least 5."""

from __future__ import annotations

import time

import numpy as np

from geotruss_core.step_plan import ActuatorCommandSample
from geotruss_sim.scenarios import get_scenario
from geotruss_sim.sim import TrussSim


def test_bare_sim_real_time_factor_at_least_5() -> None:
    sim = TrussSim(get_scenario("source"))
    sim.reset()
    rng = np.random.default_rng(3)
    duration = 20.0  # s of sim time, a 50 Hz loop: command, step, full state
    t0 = time.perf_counter()
    for k in range(int(duration / 0.02)):
        rates = rng.uniform(-1.0, 1.0, 21) * 0.0065
        wheels = np.full(4, 2.0 if (k // 100) % 2 == 0 else -2.0)
        sim.step(ActuatorCommandSample(sim.time, rates, wheels), 0.02)
        sim.state()
    wall = time.perf_counter() - t0
    rtf = duration / wall
    print(f"bare sim real-time factor {rtf:.1f} ({duration:.0f} s sim in {wall:.2f} s wall)")
    assert rtf >= 5.0
