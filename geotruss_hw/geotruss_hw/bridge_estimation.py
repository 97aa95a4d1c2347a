"""The state estimator in the bridge's loop: one bridge sample in, one TrussState sample out.

:class:`BridgeEstimation` builds a :class:`~geotruss_hw.state_estimation.BusMeasurement` from the
decoded feedback of one cycle (:class:`~geotruss_hw.bridge_values.StateSample`: lengths, force
estimates, wheel angles and speeds, ``force_ok`` False for a faulted member module), runs
:meth:`StateEstimator.update` and returns the :class:`~geotruss_core.step_plan.TrussStateSample`
the node publishes, with every field group's source and validity:

- shape (lengths, rates, forces, wheel speeds): MEASURED;
- pose, nodes (odom, REP-105), contacts, surfaces, phase, wheel loads, tangential forces:
  ESTIMATED, valid as the estimate says (pose: z, roll, pitch fixed; loads: chi^2 gate; wheels:
  surface known and force inside its cone).

The estimator needs the step (height, wall x in odom) and the start stance, which come with the
plan (:meth:`start`, from the plan's nominal configuration): odom is the step's frame at the start
of the climb.  It is also told the surfaces of the knot the controller is heading for
(:func:`expected_surfaces`, from the controller's status), which it uses only to tell a wheel
unloaded and lifted in place from a lightly loaded one in a four-wheel support.

Before a plan, and after an estimator error, the sample carries the measured shape
with FK nodes and every estimated group flagged invalid (pose source NONE before a plan), never
zeros presented as data.  ROS-free and deterministic.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from geotruss_core.step_plan import (
    SOURCE_ESTIMATED,
    SOURCE_MEASURED,
    SOURCE_NONE,
    StepPlan,
    TrussStateSample,
)
from geotruss_core.truss.contact import Step
from geotruss_core.truss.frames import quaternion_from_rotation
from geotruss_core.truss.geometry import DEFAULT_PARAMS, N_WHEELS, TrussParams
from geotruss_hw.bridge_values import StateSample
from geotruss_hw.state_estimation import (
    PHASE_UNKNOWN,
    BusMeasurement,
    EstimatorConfig,
    StateEstimate,
    StateEstimationError,
    StateEstimator,
)

__all__ = ["UNKNOWN_VARIANCE", "BridgeEstimation", "EstimationOutcome", "estimator_config_for_plan"]

#: what an axis the estimate does not fix gets as its (co)variance in the message, and a chi^2
#: that could not be computed (a message carries finite numbers only; the flags say invalid)
UNKNOWN_VARIANCE = 1e9


def _finite(a: object) -> np.ndarray:
    return np.nan_to_num(
        np.asarray(a, dtype=float),
        nan=UNKNOWN_VARIANCE,
        posinf=UNKNOWN_VARIANCE,
        neginf=-UNKNOWN_VARIANCE,
    )


def estimator_config_for_plan(
    plan: StepPlan, params: TrussParams = DEFAULT_PARAMS, **settings: float
) -> EstimatorConfig:
    """The estimator's settings for a climb of ``plan``: the step (target height, wall at the
    plan's step distance), the start stance (the plan's nominal nodes, all wheels on the ground)
    and the robot model ``params``; ``settings`` override EstimatorConfig fields."""
    return EstimatorConfig(
        step=Step(float(plan.target_height), float(plan.step_distance)),
        initial_nodes=np.asarray(plan.nominal.nodes, dtype=float),
        params=params,
        **settings,  # type: ignore[arg-type]
    )


def expected_surfaces(
    plan: StepPlan, plan_phase: int, progress: float
) -> tuple[int, int, int, int] | None:
    """The surfaces of the knot the controller is heading for, from its status: in plan phase
    ``plan_phase`` (0..4; 5 = finished: the last knot) the first knot whose progress is at or
    beyond ``progress`` (the sequencer's s lies between the previous knot's and its target's).
    None when the phase index is out of range."""
    phases = plan.phases
    if plan_phase >= len(phases):
        last = phases[-1].knot_surfaces[-1] if phases else None
        return None if last is None else tuple(int(v) for v in last)  # type: ignore[return-value]
    if plan_phase < 0:
        return None
    ph = phases[plan_phase]
    prog = np.asarray(ph.knot_progress, dtype=float)
    k = int(np.searchsorted(prog, float(progress) - 1e-9))
    k = min(k, len(ph.knot_surfaces) - 1)
    return tuple(int(v) for v in ph.knot_surfaces[k])  # type: ignore[return-value]


@dataclass(frozen=True)
class EstimationOutcome:
    """One cycle's estimation: the state to publish, the estimate (None before a plan or after
    an error), the error text ("" when none) and the update's duration [ms]."""

    state: TrussStateSample
    estimate: StateEstimate | None
    error: str
    update_ms: float


class BridgeEstimation:
    """The estimator of the bridge (see the module docstring).  Not thread-safe."""

    def __init__(self, config: EstimatorConfig | None = None) -> None:
        self._estimator: StateEstimator | None = None
        self.config: EstimatorConfig | None = None
        self.updates = 0
        self.errors = 0
        if config is not None:
            self.start(config)

    @property
    def started(self) -> bool:
        return self._estimator is not None

    def start(self, config: EstimatorConfig) -> None:
        """(Re)start at the start stance of a climb: odom = the step's frame from here on."""
        self.config = config
        self._estimator = StateEstimator(config)

    def measurement(self, s: StateSample) -> BusMeasurement:
        """The bus measurement of one bridge sample (raises StateEstimationError when a value is
        not finite or of the wrong shape)."""
        return BusMeasurement(
            stamp=s.stamp,
            lengths=s.lengths,
            forces=s.forces,
            wheel_angles=s.wheel_angles,
            wheel_speeds=s.wheel_speeds,
            force_ok=s.force_ok,
        )

    def step(
        self,
        s: StateSample,
        stamp: float,
        expected_surfaces: tuple[int, int, int, int] | None = None,
    ) -> EstimationOutcome:
        """Estimate the state of bridge sample ``s``; ``stamp`` is the published stamp [s].
        Never raises: an estimator error is returned as ``error`` with an invalid state."""
        if self._estimator is None:
            return EstimationOutcome(self.unestimated(s, stamp, SOURCE_NONE), None, "", 0.0)
        t0 = time.perf_counter()
        try:
            est = self._estimator.update(self.measurement(s), expected_surfaces)
        except StateEstimationError as err:
            return self._failed(s, stamp, str(err), t0)
        except (ArithmeticError, ValueError, np.linalg.LinAlgError) as err:
            return self._failed(s, stamp, f"{type(err).__name__}: {err}", t0)
        self.updates += 1
        ms = 1e3 * (time.perf_counter() - t0)
        return EstimationOutcome(self.estimated(s, stamp, est), est, "", ms)

    def _failed(self, s: StateSample, stamp: float, text: str, t0: float) -> EstimationOutcome:
        self.errors += 1
        ms = 1e3 * (time.perf_counter() - t0)
        return EstimationOutcome(self.unestimated(s, stamp, SOURCE_ESTIMATED), None, text, ms)

    @staticmethod
    def unestimated(s: StateSample, stamp: float, pose_source: int) -> TrussStateSample:
        """The measured shape with FK nodes; every estimated group invalid."""
        return TrussStateSample(
            stamp=stamp,
            nodes=np.asarray(s.nodes, dtype=float),
            lengths=np.asarray(s.lengths, dtype=float),
            rates=np.asarray(s.rates, dtype=float),
            forces=np.asarray(s.forces, dtype=float),
            wheel_speeds=np.asarray(s.wheel_speeds, dtype=float),
            wheel_contact=np.zeros(N_WHEELS, dtype=bool),
            wheel_surface=np.zeros(N_WHEELS, dtype=np.uint8),
            wheel_normal_forces=np.zeros(N_WHEELS),
            axle_loads=np.zeros(2),
            phase=PHASE_UNKNOWN,
            source_shape=SOURCE_MEASURED,
            source_pose=pose_source,
            source_contacts=pose_source,
            source_loads=pose_source,
            source_tangential=pose_source,
            pose_valid=False,
            loads_valid=False,
            wheel_valid=np.zeros(N_WHEELS, dtype=bool),
            load_dof=0,
            pose_position=np.zeros(3),
            pose_orientation=np.array([0.0, 0.0, 0.0, 1.0]),
            pose_covariance=np.diag(np.full(6, UNKNOWN_VARIANCE)),
            load_chi2=0.0,
        )

    @staticmethod
    def estimated(s: StateSample, stamp: float, est: StateEstimate) -> TrussStateSample:
        """The published state of an estimate: measured shape, estimated everything else."""
        w = est.wheels
        on = np.asarray(w.contact, dtype=bool)
        return TrussStateSample(
            stamp=stamp,
            nodes=np.asarray(est.nodes_odom, dtype=float),
            lengths=np.asarray(s.lengths, dtype=float),
            rates=np.asarray(s.rates, dtype=float),
            forces=np.asarray(s.forces, dtype=float),
            wheel_speeds=np.asarray(s.wheel_speeds, dtype=float),
            wheel_contact=on.copy(),
            wheel_surface=np.where(on, w.surface, 0).astype(np.uint8),
            # a wheel flagged off carries no load: 0 N is the estimate, valid with the flag
            wheel_normal_forces=np.where(on, _finite(w.normal), 0.0),
            axle_loads=_finite(est.axle_loads),
            phase=int(est.phase),
            source_shape=SOURCE_MEASURED,
            source_pose=SOURCE_ESTIMATED,
            source_contacts=SOURCE_ESTIMATED,
            source_loads=SOURCE_ESTIMATED,
            source_tangential=SOURCE_ESTIMATED,
            pose_valid=bool(est.pose.valid),
            loads_valid=bool(est.loads.consistent),
            wheel_valid=np.asarray(w.valid, dtype=bool).copy(),
            load_dof=int(est.loads.dof),
            pose_position=np.asarray(est.pose.position, dtype=float),
            pose_orientation=quaternion_from_rotation(est.pose.rotation),
            pose_covariance=_finite(est.pose.covariance),
            load_chi2=float(_finite(est.loads.chi2)),
            wheel_rolling_forces=np.where(on, _finite(w.rolling), 0.0),
            wheel_lateral_forces=np.where(on, _finite(w.lateral), 0.0),
        )
