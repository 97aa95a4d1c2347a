"""The estimator in the bridge's cycle and the sensor model in the emulator, over a virtual CAN
bus (ROS-free): emulated modules of a robot standing on the ground report through the sensor
model, the bridge decodes the frames and estimates; an estimator error is a fault and an
invalid state, never an exception."""

from __future__ import annotations

import uuid
from collections.abc import Iterator

import can
import numpy as np
import pytest

from geotruss_core.step_plan import SOURCE_ESTIMATED, SOURCE_MEASURED, SOURCE_NONE
from geotruss_core.truss.contact import Step, Surface
from geotruss_core.truss.frames import base_frame, rotation_from_quaternion
from geotruss_core.truss.geometry import N_MEMBERS, N_WHEELS, nominal_nodes
from geotruss_core.truss.kinematics import member_lengths
from geotruss_hw.bridge import HardwareBridge
from geotruss_hw.bridge_params import BridgeConfig
from geotruss_hw.emulator import EmulatorConfig, ModuleEmulator, PhysicsSample
from geotruss_hw.fault_events import FaultCode, Severity
from geotruss_hw.protocol import POSITION_LSB
from geotruss_hw.sensor_model import SensorFigures
from geotruss_hw.state_estimation import EstimatorConfig
from geotruss_hw.state_estimation.model_truth import static_truth

PERIOD = 0.02
NODES = nominal_nodes()
TRUTH = static_truth(NODES, (Surface.GROUND,) * N_WHEELS)
LENGTHS = member_lengths(NODES)


class Standing:
    """Physics of the robot standing still in its nominal shape (quasi-static member forces);
    ``tensions`` can be changed between steps."""

    def __init__(self) -> None:
        self.tensions = TRUTH.tensions.copy()

    def __call__(self, rates: np.ndarray, speeds: np.ndarray, dt: float) -> PhysicsSample:
        return PhysicsSample(LENGTHS, np.zeros(N_MEMBERS), self.tensions.copy(), np.zeros(4))


class Rig:
    def __init__(self, figures: SensorFigures | None, seed: int = 3) -> None:
        channel = f"est-{uuid.uuid4().hex[:10]}"
        self.physics = Standing()
        self.emulator = ModuleEmulator(
            can.Bus(interface="virtual", channel=channel),
            EmulatorConfig(sensors=figures, sensor_seed=seed),
            physics=self.physics,
        )
        self.bridge = HardwareBridge(
            BridgeConfig(interface="virtual", channel=channel),
            bus_factory=lambda: can.Bus(interface="virtual", channel=channel),
        )
        self.t = 0.0
        self.bridge.open(self.t)
        self.bridge.enable(self.t)

    def cycle(self):  # noqa: ANN201 - CycleResult
        self.t += PERIOD
        self.emulator.step(PERIOD)
        return self.bridge.cycle(self.t)

    def close(self) -> None:
        self.bridge.close(self.t)
        self.emulator.shutdown()


@pytest.fixture
def rig() -> Iterator[Rig]:
    r = Rig(SensorFigures())
    yield r
    r.close()


def start(r: Rig) -> None:
    r.bridge.start_estimation(
        EstimatorConfig(step=Step(0.10, 2.0), initial_nodes=NODES)
    )  # wall 2 m ahead


def test_before_a_plan_the_state_says_nothing_is_estimated(rig: Rig) -> None:
    out = rig.cycle().estimation
    assert out is not None and out.estimate is None and out.error == ""
    s = out.state
    assert s.source_shape == SOURCE_MEASURED
    assert (s.source_pose, s.source_contacts, s.source_loads) == (SOURCE_NONE,) * 3
    assert not s.pose_valid and not s.loads_valid and not s.wheel_valid.any()


def test_the_bridge_estimates_a_standing_robot_from_noisy_can_feedback(rig: Rig) -> None:
    start(rig)
    outs = [rig.cycle().estimation for _ in range(40)]
    assert all(o is not None and o.estimate is not None and not o.error for o in outs)
    s = outs[-1].state
    assert (s.source_pose, s.source_contacts, s.source_loads, s.source_tangential) == (
        SOURCE_ESTIMATED,
    ) * 4
    assert s.pose_valid and s.loads_valid and s.wheel_valid.all()
    assert s.wheel_contact.all() and (s.wheel_surface == int(Surface.GROUND)).all()
    assert s.phase == 0  # PHASE_GROUND
    # physics: the four wheels carry the weight, as the true balance says, within the errors
    true_n = TRUTH.wheel_forces[:, 2]
    assert np.abs(s.wheel_normal_forces - true_n).max() < 6.0
    assert s.axle_loads.sum() == pytest.approx(true_n.sum(), abs=8.0)
    # the pose: base_link of the standing robot, to a millimetre and a few milliradians
    rot, origin = base_frame(NODES)
    assert np.linalg.norm(s.pose_position - origin) < 2e-3
    err = rotation_from_quaternion(s.pose_orientation).T @ rot
    assert np.arccos(np.clip((np.trace(err) - 1) / 2, -1, 1)) < 5e-3
    assert np.all(np.isfinite(s.pose_covariance)) and np.all(np.diag(s.pose_covariance) > 0)
    # the shape is the encoders', on the DBC's position grid
    ext = s.lengths - BridgeConfig().params.length_min
    assert np.allclose(np.round(ext / POSITION_LSB) * POSITION_LSB, ext, atol=1e-9)


def test_an_estimator_error_is_a_fault_and_an_invalid_state(rig: Rig) -> None:
    start(rig)
    for _ in range(5):
        rig.cycle()
    rig.emulator.step(PERIOD)
    res = rig.bridge.cycle(rig.t)  # the same time again: samples out of time order
    out = res.estimation
    assert out is not None and out.estimate is None and "time order" in out.error
    s = out.state
    assert s.source_pose == SOURCE_ESTIMATED and not s.pose_valid and not s.loads_valid
    assert not s.wheel_valid.any() and not s.wheel_contact.any() and s.phase == 255
    faults = [e for e in res.events if e.code == FaultCode.ESTIMATOR_FAILED]
    assert faults and faults[0].severity == Severity.ERROR and not faults[0].latched
    assert rig.bridge.counters["estimator_errors"] == 1
    assert rig.bridge.motion_allowed  # not latched: the controller holds on the flags
    # the next period estimates again and clears the fault
    res = rig.cycle()
    assert res.estimation.estimate is not None
    assert any(
        e.code == FaultCode.ESTIMATOR_FAILED and e.severity == Severity.OK for e in res.events
    )


def test_the_emulated_sensors_have_the_stated_statistics() -> None:
    """Force noise, per-member bias and gain, latency and quantisation of the feedback frames,
    as decoded by the bridge, against the figures of geotruss_hw.sensor_model."""
    fig = SensorFigures()
    r = Rig(fig, seed=11)
    try:
        n = 300
        forces = np.array([r.cycle().sample.forces for _ in range(n)])
        sensors = r.emulator.sensors
        assert sensors is not None
        expected = (1.0 + sensors.force_gain) * TRUTH.tensions + sensors.force_bias
        # per member: the mean is the biased, scaled truth (white noise averages out)
        se = fig.force_noise / np.sqrt(n)
        assert np.abs(forces.mean(axis=0) - expected).max() < 5 * se + fig.force_quantum
        # the white noise: 0.6 N per sample (plus the 0.05 N quantisation, q / sqrt(12))
        sd = np.sqrt(fig.force_noise**2 + fig.force_quantum**2 / 12)
        pooled = float(np.sqrt(((forces - forces.mean(axis=0)) ** 2).mean()))
        assert pooled == pytest.approx(sd, rel=0.06)
        # one robot: the constant errors were drawn with the stated spreads (21 members)
        assert 0.4 * fig.force_bias < sensors.force_bias.std() < 1.6 * fig.force_bias
        assert 0.4 * fig.force_gain < sensors.force_gain.std() < 1.6 * fig.force_gain
        # latency: a load step of 10 N on every member shows one period later
        r.physics.tensions = TRUTH.tensions + 10.0
        seen = [r.cycle().sample.forces.mean() - forces.mean() for _ in range(3)]
        assert seen[0] < 3.0 and seen[1] > 7.0 and seen[2] > 7.0
    finally:
        r.close()


def test_without_the_sensor_model_the_feedback_is_exact() -> None:
    r = Rig(None)
    try:
        for _ in range(3):
            s = r.cycle().sample
        assert np.allclose(s.forces, TRUTH.tensions, atol=0.006)  # the DBC's 0.01 N LSB
        assert np.allclose(s.lengths, LENGTHS, atol=POSITION_LSB)
    finally:
        r.close()


def test_a_contact_is_reported_on_the_highest_priority_surface_it_touches() -> None:
    """As TrussState states (and the sim reports): top > wall > ground when a wheel touches
    several; a wheel on the ground clear of the wall is on the ground."""
    from geotruss_hw.state_estimation.contacts import reported_surface

    step, r = Step(0.10, 0.5), BridgeConfig().params.wheel_radius
    corner = np.array([0.5 - r - 0.001, 0.0, r])
    assert reported_surface(corner, Surface.GROUND, step, r, 0.002) == Surface.WALL
    clear = np.array([0.5 - r - 0.01, 0.0, r])
    assert reported_surface(clear, Surface.GROUND, step, r, 0.002) == Surface.GROUND
    edge = np.array([0.5 + 0.001, 0.0, 0.10 + r + 0.0005])  # over the edge, on the top
    assert reported_surface(edge, Surface.WALL, step, r, 0.002) == Surface.TOP
    # a step lower than the wheel radius: the rim rests on its edge, beside the centre: wall
    low = Step(0.075, 0.5)
    d = np.sqrt(r**2 - (r - 0.075) ** 2)
    on_edge = np.array([0.5 - d, 0.0, r])
    assert reported_surface(on_edge, Surface.GROUND, low, r, 0.002) == Surface.WALL
