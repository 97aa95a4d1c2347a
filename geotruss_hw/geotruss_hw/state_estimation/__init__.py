"""State estimation from what the hardware measures (ROS-free: geotruss_core, numpy, scipy).

:class:`StateEstimator` turns one :class:`BusMeasurement` per control period (member lengths and
force estimates, wheel angles and speeds) into a :class:`StateEstimate`: odom -> base_link pose
with covariance, node positions, wheel contact forces and flags, the surface under each wheel
and the contact phase, each with its validity.  Frames and units: :mod:`.types`.
"""

from .estimator import StateEstimator
from .shape import base_pose, to_base
from .types import (
    PHASE_UNKNOWN,
    BusMeasurement,
    EstimatorConfig,
    LoadEstimate,
    PoseEstimate,
    StateEstimate,
    StateEstimationError,
    WheelContactEstimate,
)

__all__ = [
    "PHASE_UNKNOWN",
    "BusMeasurement",
    "EstimatorConfig",
    "LoadEstimate",
    "PoseEstimate",
    "StateEstimate",
    "StateEstimationError",
    "StateEstimator",
    "WheelContactEstimate",
    "base_pose",
    "to_base",
]
