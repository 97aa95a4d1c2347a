"""Hardware-in-the-loop smoke test: bridge -> virtual CAN -> emulated modules -> MuJoCo sim.

The sim stands in for the robot behind the bus (``physics_from_sim``); what the bridge reports
must be what the sim measures, quantized by the encoders.  (The 0.195 m traversal through this
path, with the controller in the loop, is the end-to-end test of the sim/controller packages.)
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from hw_rig import Rig

from geotruss_hw.bridge_values import ModuleSetpoints
from geotruss_hw.emulator import physics_from_sim
from geotruss_hw.fault_events import FaultCode, Severity

pytest.importorskip("mujoco")
sim_mod = pytest.importorskip("geotruss_sim.sim")
scenarios = pytest.importorskip("geotruss_sim.scenarios")


def test_bridge_over_emulated_modules_backed_by_mujoco(make_rig: Callable[..., Rig]) -> None:
    sim = sim_mod.TrussSim(scenarios.Scenario(name="hil_smoke", height=0.195))
    start = sim.reset()
    rig = make_rig(physics=physics_from_sim(sim))
    rig.run(10)  # holding: the sim settles under its own weight
    sample = rig.results[-1].sample
    assert sample is not None and sample.fk_success
    truth = sim.state()
    assert np.allclose(sample.lengths, truth.lengths, atol=3e-6)  # encoder LSB / 2
    assert np.allclose(sample.forces, truth.forces, atol=0.006)  # force LSB 0.01 N
    assert np.any(np.abs(sample.forces) > 1.0)  # the truss carries its weight
    t0 = sim.time
    # 1 s of 3 mm/s on every member, each towards the end of its stroke it is further from (the
    # sheared start stance holds some members 2 mm from an end)
    params = sim.params
    up = params.length_max - start.lengths > start.lengths - params.length_min
    rates = np.where(up, 0.003, -0.003)
    rig.run(50, ModuleSetpoints(rates, np.zeros(4), False))
    assert sim.time == pytest.approx(t0 + 50 * rig.dt)
    truth = sim.state()
    moved = (truth.lengths - start.lengths) * np.sign(rates)
    assert np.all(moved > 0.0025) and np.all(moved < 0.0032)
    sample = rig.results[-1].sample
    assert sample is not None and sample.fk_success
    assert np.allclose(sample.lengths, truth.lengths, atol=3e-6)
    errors = [e for e in rig.events if e.severity >= Severity.ERROR]
    assert not errors, [e.describe() for e in errors]
    # Commands stop: the sim's members stop too (module watchdog + bridge HOLD).
    rig.run(10)
    assert rig.has_event(FaultCode.COMMAND_TIMEOUT)
    before = sim.state().lengths
    rig.run(10)
    assert np.allclose(sim.state().lengths, before, atol=2e-5)
