"""The single ROS-free truss model of GeoTrussRover (imports no rclpy).

Modules: :mod:`.geometry` (numbering, parameters, nominal morphology), :mod:`.kinematics`
(closure, rigidity matrix, forward kinematics), :mod:`.contact` (support phases, contact
Jacobians, rolling), :mod:`.statics` (load multiplier beta*), :mod:`.tasks` (task outputs,
input map G_sigma, task-achievement ratio alpha*), :mod:`.phase_solve` (CasADi/IPOPT
configuration solve), :mod:`.morphology` (membership test of M_{sigma,H}),
:mod:`.outcomes` (the semantic phase outcomes P1-P4 and restoration).
"""

from .geometry import (
    DEFAULT_PARAMS,
    MEMBER_NAMES,
    MEMBERS,
    N_MEMBERS,
    N_NODES,
    N_WHEELS,
    NODE_NAMES,
    WHEEL_NAMES,
    WHEEL_NODES,
    TrussModelError,
    TrussParams,
    nominal_nodes,
)

__all__ = [
    "DEFAULT_PARAMS",
    "MEMBERS",
    "MEMBER_NAMES",
    "NODE_NAMES",
    "N_MEMBERS",
    "N_NODES",
    "N_WHEELS",
    "TrussModelError",
    "TrussParams",
    "WHEEL_NAMES",
    "WHEEL_NODES",
    "nominal_nodes",
]
