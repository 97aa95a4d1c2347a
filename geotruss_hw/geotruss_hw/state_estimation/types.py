"""Value objects of the state estimator: what goes in (bus measurements), what comes out.

Frames (REP-105): ``odom`` is the step's frame (ground z = 0, wall at ``wall_x``, +x towards the
step, z up), set equal to it at the first sample from the known start stance; it is continuous
and drifts in x, y and yaw with wheel odometry.  ``base_link`` is fixed to the middle (shared)
triangle ML-MR-MB: origin at its centroid, x along the triangle's plane normal pointing to the
front triangle, y from MR towards ML (orthogonalised), z = x cross y (up when the robot stands).
Node order is ``geotruss_core.truss.NODE_NAMES``, member order ``MEMBERS``, wheels FL FR RL RR.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from geotruss_core.errors import GeoTrussError
from geotruss_core.truss.contact import Step, Surface
from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    N_MEMBERS,
    N_NODES,
    N_WHEELS,
    FloatArray,
    TrussParams,
)

PHASE_UNKNOWN = 255


class StateEstimationError(GeoTrussError, ValueError):
    """Bad input to the state estimator (wrong shape, NaN, out of range); names the valid range."""


def checked_array(name: str, value: object, shape: tuple[int, ...]) -> FloatArray:
    """``value`` as a float array of ``shape``, finite; else StateEstimationError naming both."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise StateEstimationError(f"{name} must be numbers of shape {shape}: {err}") from err
    if arr.shape != shape:
        raise StateEstimationError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr.reshape(-1)))[0])
        raise StateEstimationError(f"{name} must be finite, entry {bad} is {arr.reshape(-1)[bad]}")
    return arr


@dataclass(frozen=True)
class BusMeasurement:
    """One control period of what crosses the CAN bus (decoded, in SI units).

    stamp: sample time [s] (steady clock on the robot).  lengths: (21,) member pin-to-pin
    lengths [m] (encoder extension + retracted length + hub offsets).  forces: (21,) axial force
    estimates from motor current [N], + tension.  wheel_angles: (4,) wheel angles [rad], mod
    2 pi as on the bus (the estimator unwraps them).  wheel_speeds: (4,) [rad/s], + rolls
    forward.  force_ok: (21,) False where a module reports a fault or a stale frame (its force is
    then left out of the load estimate).
    """

    stamp: float
    lengths: FloatArray
    forces: FloatArray
    wheel_angles: FloatArray
    wheel_speeds: FloatArray
    force_ok: NDArray[np.bool_] = field(default_factory=lambda: np.ones(N_MEMBERS, dtype=bool))

    def __post_init__(self) -> None:
        stamp = float(self.stamp)
        if not np.isfinite(stamp):
            raise StateEstimationError(f"stamp must be a finite time in s, got {self.stamp!r}")
        object.__setattr__(self, "stamp", stamp)
        object.__setattr__(self, "lengths", checked_array("lengths", self.lengths, (N_MEMBERS,)))
        object.__setattr__(self, "forces", checked_array("forces", self.forces, (N_MEMBERS,)))
        for name in ("wheel_angles", "wheel_speeds"):
            object.__setattr__(self, name, checked_array(name, getattr(self, name), (N_WHEELS,)))
        ok = np.asarray(self.force_ok, dtype=bool)
        if ok.shape != (N_MEMBERS,):
            raise StateEstimationError(f"force_ok must have shape (21,), got {ok.shape}")
        object.__setattr__(self, "force_ok", ok)


@dataclass(frozen=True)
class EstimatorConfig:
    """Settings of the estimator.  Units in the comments; defaults are argued in
    docs/STATE_ESTIMATION.md (sensor figures) and in the module that uses each one.

    step: the known step (height, wall x in odom) [m].  params: the robot model (masses, wheel
    radius, friction; the calibrated values on the robot).  initial_nodes: (9, 3) odom node
    positions of the start stance (e.g. the plan's nominal configuration) [m], the prior of the
    first sample.  initial_surfaces: the surface under each wheel at the first sample (NONE:
    let the estimator identify it from geometry and force).
    """

    step: Step
    initial_nodes: FloatArray
    params: TrussParams = DEFAULT_PARAMS
    initial_surfaces: tuple[Surface, Surface, Surface, Surface] = (
        Surface.GROUND,
        Surface.GROUND,
        Surface.GROUND,
        Surface.GROUND,
    )
    force_sigma: float = 1.2  # N, 1-sigma member force error (noise and bias together)
    force_filter: float = 0.3  # -, EMA weight of a new force sample (1: no filtering)
    contact_on: float = 3.0  # N, estimated normal force that sets a contact flag
    contact_off: float = 1.5  # N, ... below which the flag clears (hysteresis)
    surface_gate: float = 0.03  # m, largest wheel-to-surface gap accepted for a touchdown
    lift_gap: float = 0.004  # m, rim clear of its surface (placed by three others): lifted
    touch_gap: float = 0.002  # m, rim this close to a higher-priority surface also touches it
    surface_sigma: float = 0.001  # m, wheel-on-surface fit (tyre deflection)
    anchor_sigma: float = 0.002  # m, stance-wheel contact-point repeatability per period
    slip_per_metre: float = 0.02  # m of odometry error per m rolled (1-sigma, x/y)
    yaw_slip_per_metre: float = 0.02  # rad per m rolled (1-sigma)
    prior_sigma_position: float = 0.05  # m, weak prior on the previous pose (unobserved axes)
    prior_sigma_angle: float = 0.1  # rad, same for the rotation
    friction_facets: int = 8  # generators of the linearised friction cone
    load_chi2_gate: float = 4.0  # chi^2 / dof above which member forces are inconsistent

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "initial_nodes", checked_array("initial_nodes", self.initial_nodes, (N_NODES, 3))
        )
        positive = (
            "force_sigma",
            "contact_on",
            "contact_off",
            "surface_gate",
            "lift_gap",
            "touch_gap",
            "surface_sigma",
            "anchor_sigma",
            "prior_sigma_position",
            "prior_sigma_angle",
            "load_chi2_gate",
        )
        for name in positive:
            v = float(getattr(self, name))
            if not np.isfinite(v) or v <= 0.0:
                raise StateEstimationError(
                    f"EstimatorConfig.{name} must be finite and > 0, got {v}"
                )
        if not 0.0 < self.force_filter <= 1.0:
            raise StateEstimationError(
                f"EstimatorConfig.force_filter must be in (0, 1], got {self.force_filter}"
            )
        if self.contact_off >= self.contact_on:
            raise StateEstimationError(
                f"contact_off ({self.contact_off} N) must be below contact_on ({self.contact_on} N)"
            )
        if self.friction_facets < 3:
            raise StateEstimationError(f"friction_facets must be >= 3, got {self.friction_facets}")


@dataclass(frozen=True)
class PoseEstimate:
    """odom -> base_link.  position (3,) m; rotation (3, 3) R_odom_base (columns: base axes in
    odom); covariance (6, 6) over (x, y, z [m], rotation vector in odom [rad]); roll, pitch, yaw
    [rad] (ZYX); valid: the solve converged and every axis has a finite covariance.
    observed: (6,) True where the axis is fixed by this sample's contacts and gravity rather
    than carried by odometry or the prior (x, y, z, roll, pitch, yaw)."""

    position: FloatArray
    rotation: FloatArray
    covariance: FloatArray
    rpy: FloatArray
    valid: bool
    observed: NDArray[np.bool_]


@dataclass(frozen=True)
class LoadEstimate:
    """Loads from member forces (quasi-static balance, base_link frame before the cone step).

    gravity_body: (3,) gravity acceleration in base_link [m/s^2] (its norm checks the masses).
    gravity_covariance: (3, 3).  wheel_forces_body: (4, 3) unconstrained contact forces on the
    wheels [N], wheel_covariance (4, 3, 3).  chi2: weighted residual of the 21 member forces,
    dof: its degrees of freedom (21 used forces - 9); consistent: chi2 / dof below the gate.
    rms_residual: [N].  n_forces: member forces used (faulted ones left out).
    """

    gravity_body: FloatArray
    gravity_covariance: FloatArray
    wheel_forces_body: FloatArray
    wheel_covariance: FloatArray
    chi2: float
    dof: int
    rms_residual: float
    consistent: bool
    n_forces: int


@dataclass(frozen=True)
class WheelContactEstimate:
    """Per wheel (FL FR RL RR), odom frame after projection onto the friction cone.

    contact: (4,) flags (hysteresis on normal).  surface: (4,) Surface values (0 NONE when off
    or unidentified).  normal: (4,) normal force [N].  rolling, lateral: (4,) tangential force
    components along the rolling and the lateral direction [N].  force_odom: (4, 3) [N].
    normal_sigma: (4,) 1-sigma of the normal force [N].  cone_distance: (4,) Mahalanobis
    distance of the unconstrained force to the surface's friction cone [-] (0 inside).
    surface_gap: (4,) wheel rim to its surface [m] (nan when off).  valid: (4,) surface known
    and the force consistent with its cone.
    """

    contact: NDArray[np.bool_]
    surface: NDArray[np.uint8]
    normal: FloatArray
    rolling: FloatArray
    lateral: FloatArray
    force_odom: FloatArray
    normal_sigma: FloatArray
    cone_distance: FloatArray
    surface_gap: FloatArray
    valid: NDArray[np.bool_]


@dataclass(frozen=True)
class StateEstimate:
    """Everything the estimator gives for one bus sample.

    stamp [s]; nodes_odom (9, 3) m; nodes_body (9, 3) m (base_link, from the encoders alone);
    closure_residual [m]; pose, loads, wheels: see their types; axle_loads (2,) N (front, rear
    summed normal forces); phase: ContactPhase value or 255 (PHASE_UNKNOWN); valid: pose, loads
    and every contacting wheel valid and the phase known.  message: why not valid ("" if valid).
    """

    stamp: float
    nodes_odom: FloatArray
    nodes_body: FloatArray
    closure_residual: float
    pose: PoseEstimate
    loads: LoadEstimate
    wheels: WheelContactEstimate
    axle_loads: FloatArray
    phase: int
    valid: bool
    message: str
