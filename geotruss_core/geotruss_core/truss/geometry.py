"""Geometry, numbering and physical parameters of GeoTrussRover: the one place they are written.

Reconstruction of the robot from the paper's platform table (Table ``platform``), with the reason
for every number that the table does not give.

Topology (public interface: message arrays and CAN node ids follow it)
-------------------------------------------------------------------------
Two octahedral cells share a triangle. Three triangles stand across the direction of travel
(+x forward, +y left, +z up): front ``F``, shared middle ``M`` and rear ``R``.  The front and rear
triangles stand apex up; the middle one is inverted (apex down), so each cell is an octahedron
(a triangular antiprism).  Node indices::

    0 FL  front-left lower (wheel)     3 ML  middle upper-left     6 RL  rear-left lower (wheel)
    1 FR  front-right lower (wheel)    4 MR  middle upper-right    7 RR  rear-right lower (wheel)
    2 FT  front top                    5 MB  middle bottom         8 RT  rear top

Members (21) are listed in :data:`MEMBERS`: the three triangles, then the six lateral members of
the front cell, then the six of the rear cell.  Every node of a triangle is joined to the two
nodes of the middle triangle that are not antipodal to it in the octahedron.

Lengths
-------
``length`` everywhere in this project is the *pin-to-pin* distance between node centres, the
quantity in the closure equation.  The table's 0.342 m is the actuator's own retracted length;
each spherical-joint hub adds :data:`HUB_OFFSET` = 61.9 mm per end.  That offset is chosen so
that the all-retracted truss (regular octahedra, side 0.342 + 2*0.0619 = 0.4658 m) standing on
its wheels is exactly the table's retracted height: r + sqrt(3)/2 * 0.4658 = 0.496 m.

The table's extension ratio 1.46 is read as the *member's* ratio, pin to pin: l_max = 1.46 *
l_min = 0.6801 m, a stroke of 0.2143 m (the actuator body alone then extends 0.342 -> 0.556 m).
Reasons: the extension ratio of a VGT member is the ratio of its joint-to-joint lengths, the
number that sets the truss's workspace; and the prototype climbs 0.195 m (2.11 wheel radii,
Section 4.5), which the other reading cannot reproduce: with the ratio applied to the
actuator body alone (l_max = 0.342 * 1.46 + 2 * 0.0619 = 0.6231 m, a pin-to-pin ratio of only
1.34) no rear recovery above 0.114 m exists in our gait, because the middle bottom node MB is
boxed in by its six members.

Wheels
------
The four wheels (0.185 m diameter) are centred on the lower nodes of the front and rear
triangles, axle along the bottom member of their triangle.  The real robot needs a torque path
for the axle (a torque arm to the triangle's top node); in the model the wheel module's moment
about the node is neglected, so contact forces act at the node centre.

Nominal morphology
------------------
A regular double octahedron puts the middle bottom node a third of a triangle height *below*
the wheel axles, i.e. underground.  The nominal morphology is therefore irregular: the middle
triangle is raised so that MB sits 40 mm above the axle line, and every member keeps at least
23 mm from its retracted end (and 90 mm from its extended end; see :func:`nominal_nodes`).
The numbers minimise the spread of lengths about mid-stroke subject to MB clearance for the
shorter stroke of the actuator-ratio reading above, rounded to 5 mm; they lie inside the longer
stroke too, so one nominal morphology serves both readings.

Masses
------
Not in the paper.  Electric dual-lead-screw member with motor and encoder: 0.40 kg (half lumped
at each end node); spherical-joint hub: 0.12 kg; wheel module (hub motor, 0.185 m wheel, fork,
driver): 0.70 kg.  Total 12.3 kg, a weight of 120 N against 21 members of 54 N thrust.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import GeoTrussError

FloatArray = NDArray[np.float64]

NODE_NAMES: tuple[str, ...] = ("FL", "FR", "FT", "ML", "MR", "MB", "RL", "RR", "RT")
N_NODES = 9
N_MEMBERS = 21
N_WHEELS = 4
N_COORDS = 3 * N_NODES
N_INPUTS = N_MEMBERS + N_WHEELS

FL, FR, FT, ML, MR, MB, RL, RR, RT = range(9)

#: Member (edge) list: pairs of node indices.  Order is part of the public interface.
MEMBERS: NDArray[np.int64] = np.array(
    [
        (FL, FR),
        (FL, FT),
        (FR, FT),  # 0-2   front triangle
        (ML, MR),
        (ML, MB),
        (MR, MB),  # 3-5   middle triangle (shared)
        (RL, RR),
        (RL, RT),
        (RR, RT),  # 6-8   rear triangle
        (FL, ML),
        (FL, MB),
        (FR, MR),
        (FR, MB),
        (FT, ML),
        (FT, MR),  # 9-14  front cell laterals
        (RL, ML),
        (RL, MB),
        (RR, MR),
        (RR, MB),
        (RT, ML),
        (RT, MR),  # 15-20 rear cell laterals
    ],
    dtype=np.int64,
)

MEMBER_NAMES: tuple[str, ...] = tuple(f"{NODE_NAMES[i]}-{NODE_NAMES[j]}" for i, j in MEMBERS)

#: Wheel order (FL, FR, RL, RR) and the node each wheel is centred on.
WHEEL_NAMES: tuple[str, ...] = ("FL", "FR", "RL", "RR")
WHEEL_NODES: tuple[int, ...] = (FL, FR, RL, RR)
FRONT_WHEELS: tuple[int, ...] = (0, 1)  # indices into WHEEL_NODES
REAR_WHEELS: tuple[int, ...] = (2, 3)
#: Bottom member carrying each wheel's axle (its direction is the axle direction).
WHEEL_AXLE_MEMBER: tuple[int, ...] = (0, 0, 6, 6)

ACTUATOR_RETRACTED = 0.342  # m, table
EXTENSION_RATIO = 1.46  # -, table
HUB_OFFSET = 0.0619  # m per member end, fitted to the table's retracted height (see above)
WHEEL_RADIUS = 0.185 / 2.0  # m, table
RETRACTED_HEIGHT = 0.496  # m, table (reproduced by the numbers above; tested)
#: Outer diameter of a member's actuator housing [m].  Not in the paper: a dual-shaft motor and
#: two 8 mm lead screws in a tube, read from the proportions of the paper's actuator figure.
#: Used by the simulator's collision capsules and the verdict's member clearance.
ACTUATOR_OUTER_DIAMETER = 0.040

_NOMINAL_X = 0.40  # m, half wheelbase
_NOMINAL_W = 0.28  # m, half track (wheel node y)
_NOMINAL_H = 0.47  # m, top node height above the axle line
_NOMINAL_HM = 0.43  # m, middle upper nodes above the axle line
_NOMINAL_YM = 0.295  # m, middle upper nodes half width
_NOMINAL_HB = 0.04  # m, middle bottom node above the axle line


class TrussModelError(GeoTrussError, ValueError):
    """Root of every error raised by the truss model (bad parameters, bad input, no solution)."""


@dataclass(frozen=True)
class TrussParams:
    """Physical parameters of the robot.  Units in each field's comment.

    Defaults are the paper's table plus the reconstruction choices documented in this module.
    """

    actuator_retracted: float = ACTUATOR_RETRACTED  # m
    extension_ratio: float = EXTENSION_RATIO  # -, member, pin to pin
    hub_offset: float = HUB_OFFSET  # m, per member end
    wheel_radius: float = WHEEL_RADIUS  # m
    member_rate_max: float = 0.0065  # m/s, rated-load speed
    member_rate_unloaded: float = 0.007  # m/s
    member_force_max: float = 54.0  # N, bidirectional thrust
    wheel_speed_max: float = 4.034  # rad/s
    wheel_torque_max: float = 4.0  # N m, hub motor (not in the paper)
    member_mass: float = 0.40  # kg each
    node_mass: float = 0.12  # kg each
    wheel_mass: float = 0.70  # kg per wheel module
    friction: float = 0.8  # -, rubber wheel on wood/concrete step (stated, not tuned)
    gravity: float = 9.81  # m/s^2

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not np.isfinite(value) or value <= 0.0:
                raise TrussModelError(f"TrussParams.{f.name} must be finite and > 0, got {value!r}")
        if self.extension_ratio <= 1.0:
            raise TrussModelError(
                f"TrussParams.extension_ratio must be > 1, got {self.extension_ratio}"
            )

    @property
    def length_min(self) -> float:
        """Pin-to-pin length with the actuator fully retracted [m]."""
        return self.actuator_retracted + 2.0 * self.hub_offset

    @property
    def length_max(self) -> float:
        """Pin-to-pin length with the actuator fully extended [m]: extension_ratio * length_min
        (the member's ratio, joint to joint; see the module docstring)."""
        return self.extension_ratio * self.length_min

    @property
    def stroke(self) -> float:
        """Member (and actuator) stroke [m]."""
        return self.length_max - self.length_min

    @property
    def total_mass(self) -> float:
        """Robot mass [kg]."""
        return N_MEMBERS * self.member_mass + N_NODES * self.node_mass + N_WHEELS * self.wheel_mass

    def with_(self, **changes: Any) -> TrussParams:
        """Copy with some fields changed (validated)."""
        return replace(self, **changes)


DEFAULT_PARAMS = TrussParams()


def node_masses(params: TrussParams = DEFAULT_PARAMS) -> FloatArray:
    """Lumped mass at each node [kg], shape (9,): hub + half of each incident member + wheel."""
    m = np.full(N_NODES, params.node_mass)
    for i, j in MEMBERS:
        m[i] += 0.5 * params.member_mass
        m[j] += 0.5 * params.member_mass
    for n in WHEEL_NODES:
        m[n] += params.wheel_mass
    return m


def nominal_nodes(params: TrussParams = DEFAULT_PARAMS) -> FloatArray:
    """Nominal morphology on flat ground, shape (9, 3) [m].

    Origin on the ground below the truss centre, wheel axles at z = r.
    """
    r = params.wheel_radius
    x, w, h, hm, ym, hb = _NOMINAL_X, _NOMINAL_W, _NOMINAL_H, _NOMINAL_HM, _NOMINAL_YM, _NOMINAL_HB
    return np.array(
        [
            [x, w, r],
            [x, -w, r],
            [x, 0.0, r + h],
            [0.0, ym, r + hm],
            [0.0, -ym, r + hm],
            [0.0, 0.0, r + hb],
            [-x, w, r],
            [-x, -w, r],
            [-x, 0.0, r + h],
        ]
    )


def retracted_nodes(params: TrussParams = DEFAULT_PARAMS) -> FloatArray:
    """All members retracted: two regular octahedra, wheel axles at z = r, shape (9, 3) [m].

    The top nodes stand at the table's retracted height.  MB is then h/3 below the axle line,
    i.e. underground: this configuration is kinematic reference only, never a support pose.
    """
    a = params.length_min
    h = np.sqrt(3.0) / 2.0 * a  # triangle height
    sep = a * np.sqrt(2.0 / 3.0)  # distance between opposite faces of a regular octahedron
    r = params.wheel_radius
    tri_up = np.array([[a / 2, 0.0], [-a / 2, 0.0], [0.0, h]])  # (y, z) relative to axle line
    tri_dn = np.array([[a / 2, 2 * h / 3], [-a / 2, 2 * h / 3], [0.0, -h / 3]])  # point reflection
    nodes = np.zeros((N_NODES, 3))
    for k, (xk, tri) in enumerate(((sep, tri_up), (0.0, tri_dn), (-sep, tri_up))):
        nodes[3 * k : 3 * k + 3, 0] = xk
        nodes[3 * k : 3 * k + 3, 1:] = tri
    nodes[:, 2] += r
    return nodes
