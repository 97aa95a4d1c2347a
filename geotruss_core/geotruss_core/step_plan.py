"""Small typed value objects that cross package boundaries (ROS-free).

Arrays carry units and shapes in the field comments.  Node order is
``geotruss_core.truss.NODE_NAMES``, member order ``geotruss_core.truss.MEMBERS``, wheel
order FL FR RL RR.  Message conversions live in :mod:`geotruss_rclpy.msg_conversions`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .truss.geometry import N_MEMBERS, N_NODES, N_WHEELS, FloatArray, TrussModelError

#: where a field group of a TrussState comes from (geotruss_msgs/TrussState SOURCE_*)
SOURCE_NONE = 0
SOURCE_SIMULATED = 1
SOURCE_MEASURED = 2
SOURCE_ESTIMATED = 3

PHASE_ORDER: tuple[str, ...] = (
    "P1_front_right_seating",
    "P2_front_left_seating",
    "P3_edge_clearance",
    "P4_rear_recovery",
    "restoration",
)


def _check(name: str, a: FloatArray, shape: tuple[int, ...]) -> FloatArray:
    arr = np.asarray(a, dtype=float)
    if arr.shape != shape:
        raise TrussModelError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise TrussModelError(f"{name} contains NaN or infinite values")
    return arr


def wheel_surfaces(values: object) -> tuple[int, int, int, int]:
    """One knot's Surface values under wheels FL, FR, RL, RR as a 4-tuple of ints (0..3)."""
    try:
        v = tuple(int(x) for x in values)  # type: ignore[attr-defined]
    except (TypeError, ValueError) as err:
        raise TrussModelError(f"wheel surfaces must be 4 integers in 0..3, got {values!r}") from err
    if len(v) != N_WHEELS or not all(0 <= x <= 3 for x in v):
        raise TrussModelError(f"wheel surfaces must be 4 integers in 0..3, got {values!r}")
    return v[0], v[1], v[2], v[3]


@dataclass(frozen=True)
class Configuration:
    """A closed truss configuration.  nodes: (9, 3) m; lengths: (21,) m."""

    nodes: FloatArray
    lengths: FloatArray

    def __post_init__(self) -> None:
        object.__setattr__(self, "nodes", _check("nodes", self.nodes, (N_NODES, 3)))
        object.__setattr__(self, "lengths", _check("lengths", self.lengths, (N_MEMBERS,)))


@dataclass(frozen=True)
class PlanStats:
    """Solver accounting of one synthesis method (IPOPT counters summed over its solves)."""

    computed: bool = False
    objective_evaluations: int = 0
    constraint_evaluations: int = 0
    jacobian_evaluations: int = 0
    iterations: int = 0
    synthesis_time_s: float = 0.0


@dataclass(frozen=True)
class PhasePlan:
    """One semantic phase of a plan.

    name: one of PHASE_ORDER.  contact_phase: ContactPhase value at the endpoint.
    method: "source" | "projected" | "recomputed"; reason: why recomputed ("" otherwise).
    endpoint: closed configuration at s = 1.  knots: continuation knots gamma_k(s), the last one
    equal to the endpoint.  knot_progress: (n_knots,) s in (0, 1], increasing.
    knot_surfaces: per knot, the Surface value under each wheel (0 = lifted).
    min_load_multiplier: min beta* over the knots [-]; min_stroke_reserve: [m].
    """

    name: str
    contact_phase: int
    method: str
    reason: str
    endpoint: Configuration
    knots: tuple[Configuration, ...]
    knot_progress: FloatArray
    knot_surfaces: tuple[tuple[int, int, int, int], ...] = ()
    min_load_multiplier: float = float("nan")
    min_stroke_reserve: float = float("nan")


@dataclass(frozen=True)
class StepPlan:
    """A complete step plan: five phases, the primitives B (21, 4) m, and its synthesis cost.

    source_height, target_height, step_distance (wall x) [m]; member_force_limit [N];
    friction [-]; nominal: start morphology (placed at the start position, front wheels at the
    wall).  primitives: (21, 4) consecutive endpoint differences (eq. primitive_extract).
    """

    source_height: float
    target_height: float
    step_distance: float
    member_force_limit: float
    friction: float
    nominal: Configuration
    phases: tuple[PhasePlan, ...]
    primitives: FloatArray
    primitive_stats: PlanStats = field(default_factory=PlanStats)
    full_stats: PlanStats = field(default_factory=PlanStats)
    cache_key: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "primitives", _check("primitives", self.primitives, (N_MEMBERS, 4))
        )
        for name in ("source_height", "target_height", "step_distance"):
            v = getattr(self, name)
            if not np.isfinite(v):
                raise TrussModelError(f"{name} must be finite, got {v}")

    def reference_lengths(self) -> list[FloatArray]:
        """Every knot's lengths in order, starting with the nominal: the path l_ref."""
        out = [self.nominal.lengths]
        for ph in self.phases:
            out.extend(k.lengths for k in ph.knots)
        return out


@dataclass(frozen=True)
class TrussStateSample:
    """Measured or simulated truss state (core twin of geotruss_msgs/TrussState).

    stamp [s]; nodes (9, 3) m; lengths, rates (21,) m, m/s; forces (21,) N tension +;
    wheel_speeds (4,) rad/s; wheel_contact (4,) bool; wheel_surface (4,) Surface values;
    wheel_normal_forces (4,) N; axle_loads (2,) N front, rear; phase: ContactPhase value or 255.

    Provenance and validity (the message's SOURCE_* per field group and its flags): the
    defaults describe a model or simulator state (shape, pose, contacts and loads SIMULATED and
    valid, no tangential forces).  The hardware bridge sets every one of them.  pose_position
    (3,) m and pose_orientation (4,) quaternion x y z w of base_link in the state's frame; None:
    derived from ``nodes`` (:func:`geotruss_core.truss.frames.base_frame`) where needed.
    pose_covariance (6, 6) over x y z [m] and the rotation vector [rad]; load_chi2 [-] with
    load_dof degrees of freedom (0: no test); wheel_rolling_forces, wheel_lateral_forces (4,) N.
    """

    stamp: float
    nodes: FloatArray
    lengths: FloatArray
    rates: FloatArray = field(default_factory=lambda: np.zeros(N_MEMBERS))
    forces: FloatArray = field(default_factory=lambda: np.zeros(N_MEMBERS))
    wheel_speeds: FloatArray = field(default_factory=lambda: np.zeros(N_WHEELS))
    wheel_contact: np.ndarray = field(default_factory=lambda: np.zeros(N_WHEELS, dtype=bool))
    wheel_surface: np.ndarray = field(default_factory=lambda: np.zeros(N_WHEELS, dtype=np.uint8))
    wheel_normal_forces: FloatArray = field(default_factory=lambda: np.zeros(N_WHEELS))
    axle_loads: FloatArray = field(default_factory=lambda: np.zeros(2))
    phase: int = 255
    source_shape: int = SOURCE_SIMULATED
    source_pose: int = SOURCE_SIMULATED
    source_contacts: int = SOURCE_SIMULATED
    source_loads: int = SOURCE_SIMULATED
    source_tangential: int = SOURCE_NONE
    pose_valid: bool = True
    loads_valid: bool = True
    wheel_valid: np.ndarray = field(default_factory=lambda: np.ones(N_WHEELS, dtype=bool))
    load_dof: int = 0
    pose_position: FloatArray | None = None
    pose_orientation: FloatArray | None = None
    pose_covariance: FloatArray = field(default_factory=lambda: np.zeros((6, 6)))
    load_chi2: float = 0.0
    wheel_rolling_forces: FloatArray = field(default_factory=lambda: np.zeros(N_WHEELS))
    wheel_lateral_forces: FloatArray = field(default_factory=lambda: np.zeros(N_WHEELS))


@dataclass(frozen=True)
class ActuatorCommandSample:
    """Command to the 25 actuators.  member_rates (21,) m/s; wheel_speeds (4,) rad/s."""

    stamp: float
    member_rates: FloatArray
    wheel_speeds: FloatArray
    stop: bool = False

    @staticmethod
    def zero(stamp: float = 0.0) -> ActuatorCommandSample:
        """All actuators stopped."""
        return ActuatorCommandSample(stamp, np.zeros(N_MEMBERS), np.zeros(N_WHEELS), True)
