"""Scores of an estimator run against truth (model truth here; the sim's truth in hil_run).

Per cycle (one control period): contact flags agree when all four wheels' flags equal the
truth; surfaces agree when, in addition, every wheel in contact has the true surface; the phase
agrees when the estimated PHASE_* equals the true one.  Errors: base_link position [m] and
rotation angle [rad], each axis of the pose, the normal force and the force vector of every
wheel [N] (a wheel off the ground counts with a normal force of 0 on the side that says so).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from geotruss_core.truss.contact import surface_normal
from geotruss_core.truss.geometry import N_WHEELS

from .model_truth import TruthRecord
from .pose import rpy_of
from .types import StateEstimate


@dataclass(frozen=True)
class EstimatorScore:
    """Agreement fractions [-] and largest errors over a run; see the module docstring.

    pose_within_3sigma: fraction of cycles whose z, roll and pitch errors are within three of
    their reported standard deviations (is the covariance honest).
    """

    cycles: int
    contact_agreement: float
    wheel_contact_agreement: float
    surface_agreement: float
    phase_agreement: float
    valid_fraction: float
    max_position_error: float
    max_xy_error: float
    max_z_error: float
    max_angle_error: float
    max_roll_pitch_error: float
    max_yaw_error: float
    max_normal_force_error: float
    max_force_error: float
    rms_normal_force_error: float
    pose_within_3sigma: float
    max_gravity_tilt_error: float
    steady_cycles: int
    steady_max_normal_force_error: float

    def as_dict(self) -> dict[str, float | int]:
        return asdict(self)


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    c = (np.trace(a.T @ b) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


def score_run(
    records: Sequence[TruthRecord],
    estimates: Sequence[StateEstimate],
    lag: int = 0,
    settle: int = 10,
) -> EstimatorScore:
    """Score ``estimates`` against ``records`` of the same cycles (equal lengths, in order).

    lag: control periods between a measurement and the estimate built on it (the sensor
    latency); estimate k is compared with truth k - lag, so that a jump of the truth between
    two cycles is not counted as estimation error.  The first ``lag`` estimates are not scored.
    """
    if len(records) != len(estimates) or not records or not 0 <= lag < len(records):
        raise ValueError(
            f"need equal, non-empty runs longer than the lag, got {len(records)}, "
            f"{len(estimates)} and lag {lag}"
        )
    records = records[: len(records) - lag]
    estimates = estimates[lag:]
    flags, wheel_flags, surf, phase, valid = [], [], [], [], []
    pos, xy, z, ang, rp, yaw, nerr, ferr, within = [], [], [], [], [], [], [], [], []
    gtilt, steady_err = [], []
    since = 0
    last_knot = None
    for rec, est in zip(records, estimates, strict=True):
        since = since + 1 if rec.knot == last_knot else 0
        last_knot = rec.knot
        g = est.loads.gravity_body
        g_true = rec.rotation.T @ np.array([0.0, 0.0, -1.0])
        gtilt.append(float(np.arccos(np.clip(g @ g_true / np.linalg.norm(g), -1.0, 1.0))))
        c_est = est.wheels.contact
        agree = c_est == rec.contact
        flags.append(bool(agree.all()))
        wheel_flags.extend(agree.tolist())
        surf_ok = agree.all() and all(
            int(est.wheels.surface[w]) == int(rec.surfaces[w])
            for w in range(N_WHEELS)
            if rec.contact[w]
        )
        surf.append(bool(surf_ok))
        phase.append(est.phase == rec.phase)
        valid.append(est.valid)
        d = est.pose.position - rec.position
        pos.append(float(np.linalg.norm(d)))
        xy.append(float(np.linalg.norm(d[:2])))
        z.append(abs(float(d[2])))
        ang.append(_angle(est.pose.rotation, rec.rotation))
        drpy = rpy_of(est.pose.rotation) - rpy_of(rec.rotation)
        drpy = (drpy + np.pi) % (2 * np.pi) - np.pi
        rp.append(float(np.max(np.abs(drpy[:2]))))
        yaw.append(abs(float(drpy[2])))
        sig = np.sqrt(np.diag(est.pose.covariance))
        within.append(
            bool(abs(d[2]) <= 3 * sig[2] and np.all(np.abs(drpy[:2]) <= 3 * sig[3:5] + 1e-9))
        )
        for w in range(N_WHEELS):
            true_n = 0.0
            if rec.contact[w]:
                true_n = float(surface_normal(rec.surfaces[w]) @ rec.wheel_forces[w])
            est_n = float(est.wheels.normal[w]) if c_est[w] else 0.0
            nerr.append(abs(est_n - true_n))
            if since >= settle:
                steady_err.append(abs(est_n - true_n))
            f_est = est.wheels.force_odom[w] if c_est[w] else np.zeros(3)
            ferr.append(float(np.linalg.norm(f_est - rec.wheel_forces[w])))
    n = len(records)
    return EstimatorScore(
        cycles=n,
        contact_agreement=float(np.mean(flags)),
        wheel_contact_agreement=float(np.mean(wheel_flags)),
        surface_agreement=float(np.mean(surf)),
        phase_agreement=float(np.mean(phase)),
        valid_fraction=float(np.mean(valid)),
        max_position_error=max(pos),
        max_xy_error=max(xy),
        max_z_error=max(z),
        max_angle_error=max(ang),
        max_roll_pitch_error=max(rp),
        max_yaw_error=max(yaw),
        max_normal_force_error=max(nerr),
        max_force_error=max(ferr),
        rms_normal_force_error=float(np.sqrt(np.mean(np.square(nerr)))),
        pose_within_3sigma=float(np.mean(within)),
        max_gravity_tilt_error=max(gtilt),
        steady_cycles=len(steady_err) // N_WHEELS,
        steady_max_normal_force_error=max(steady_err, default=float("nan")),
    )
