"""MJCF of GeoTrussRover on a step, generated from the truss model and a scenario.

Every robot number comes from :mod:`geotruss_planner.truss.geometry` (``TrussParams``,
``MEMBERS``, ``WHEEL_NODES``, ``node_masses``, ``ACTUATOR_OUTER_DIAMETER``); only simulation
numerics live in :class:`SimOptions`.  Modelling choices (prototypes measured in
ENVIRONMENT.md, "Modelling a wheeled truss in MuJoCo"):

Nodes
    The five hubs without a wheel (FT, ML, MR, MB, RT) are bodies with three slide joints and
    no rotation: a spherical-joint hub is a point.  Each carries a collision sphere
    (``hub_radius``) so it catches the step edge and the ground.  Mass per node =
    ``node_masses()`` (hub + half of every incident member + the wheel module on wheel nodes) +
    scenario payload; the small sleeve and torque-arm bodies below take their mass from the node
    they sit on, so every node keeps its model mass and the total is ``TrussParams.total_mass``.

Wheel modules: mounted on the bottom member, roll held by a torque arm
    On the robot each wheel module is clamped to its end of the bottom member of its triangle
    (front FL-FR, rear RL-RR) with its axle along that member, so a wheel turns with its axle
    member whatever the truss does.  The bottom member hangs between two spherical hubs, which
    leave it free to spin about its own axis: alone it cannot take the wheel motors' reaction
    torque (a prototype with ball joints at both ends spun the axle instead of driving: 0.32 m
    instead of 1.84 m).  The module therefore carries a **torque arm**: a telescopic link pinned
    to the axle (hinge about the axle's horizontal normal), sliding freely along itself, with its
    tip ball-jointed to the triangle's top node (FT, RT).  It fixes only the axle's roll (the top
    node stays in the plane through the axle and the arm) and transmits no axial force, so it
    leaves every member length free.  In the model:

    - the axle is the body ``node_FL`` (``node_RL``) with a free joint, its x axis along
      FL->FR (RL->RR), z towards the top node;
    - ``node_FR`` (``node_RR``) is its child on a slide joint along x: the bottom member as a
      prismatic joint (its tendon and actuator stay as for every member);
    - each wheel body hinges about the axle body's x (axis -x, so + spin rolls the robot
      forward, as before), a sphere of the wheel radius centred on the node: a wheel on a
      surface has its node one radius off it, exactly the planner's contact model; the sphere
      rolls freely along its rolling direction and resists sliding along its axle with the
      contact's Coulomb friction (it cannot roll sideways: its only rotation is the hinge);
    - the arm is a body on the axle with a hinge about the axle's y and a child on a slide along
      the arm; a ``connect`` equality ties the tip to the top node's site.
    The wheel motor (velocity servo, ``+-wheel_speed_max``, ``+-wheel_torque_max``) acts between
    the wheel and its axle body, so its reaction torque loads the axle, the arm and through them
    the members at FL, FR and FT (tested: driving against a block changes member forces).  The
    planner's statics neglects this moment; the sim carries it.

Members
    21 spatial tendons between node-centre sites (pin-to-pin length, as in the model), with
    end stops at ``[length_min, length_max]`` (tendon limits).  Each is driven by an
    ``intvelocity`` actuator: the commanded rate (ctrl, clamped by MuJoCo to
    ``+-member_rate_max``) is integrated into the target length (act, clamped to the stroke
    less ``end_stop_margin``) and a stiff servo (``member_kp``, critically damped) holds the
    tendon at the target.  Axial force is read from ``actuator_force`` (compression positive
    there; the state reports tension positive).

Lead screws: self-locking, thrust-limited while moving
    Each member is a dual lead screw (paper, Section 2: opposite-handed screws from one motor).
    A trapezoidal screw of this size (8 mm, 2 mm lead, mean diameter 7 mm: lead angle
    atan(2 / (pi 7)) = 5.2 deg) on a bronze or polymer nut (friction 0.15-0.2, 0.16-0.21 on the
    30 deg flank, friction angle 9-12 deg) has a lead angle below its friction angle: it is
    **self-locking**, a load cannot turn the screw, whatever the motor does.  So the member
    holds any load the structure carries; the limit is the nut, bearing and hub strength, not
    friction.  The model holds up to ``hold_force_ratio * member_force_max`` (10 x 54 = 540 N);
    above that the servo saturates and the member yields.  That number is not known for the
    prototype, so the verdict counts time at the holding limit and fails a run that spends any:
    no executed claim rests on it.  While the member *moves* against its load the motor's thrust
    is limited to ``member_force_max`` (the paper's 54 N): :mod:`.sim` stalls a member whose load
    opposes its motion at that limit.

Collisions
    Robot geoms collide with the world only (contype 2 / conaffinity 1 against 1 / 2): wheels,
    hubs, and capsules of the actuator's outer diameter (``ACTUATOR_OUTER_DIAMETER``) on the
    members that can reach the step or the ground, i.e. every member at the bottom of the truss:
    the two bottom members (a tube capsule on the axle body and a rod capsule on the FR/RR slide
    body) and the six members to the middle bottom node MB (:data:`SLEEVE_MEMBERS`: a tube body
    ball-jointed at MB, a rod body sliding in it, its tip tied to the far node by a ``connect``:
    the "sleeve" of ENVIRONMENT.md).  Tube and rod each cover ``length_min - 2 * capsule_gap``,
    so the member is covered end to end over its whole stroke.  The other 13 members run from a
    wheel node or MB upwards to the middle upper or top nodes and carry no collision geometry;
    :func:`.sim.member_step_penetration` measures how deep any member's surface would cut into the
    step or the ground and the verdict fails a run where one does.
    Robot-robot contacts are not modelled: at every hub the wheel sphere, the hub and the
    capsules of its members overlap by construction (the sphere stands for a wheel beside the
    node), so self-collision would lock the truss; member-member clearance is a planning
    matter (spherical hubs and the stroke keep adjacent members apart).  Ground plane, step wall
    block and a thin top slab carry the scenario's friction (``priority`` so their friction is
    used); ``condim=3``; elliptic friction cones with ``impratio`` 10 and two no-slip iterations:
    with MuJoCo's default pyramidal cone and ``impratio=1`` the soft contact let a braked wheel
    creep sideways at 1.2 mm/s under a steady push of half its friction limit (0.11 mm/s elliptic
    with ``impratio`` 10; 0.018 mm/s adding the no-slip pass; scripts/wheel_physics_check.py),
    which would be counted as slip; no contact margin (MuJoCo 4.0.1 adds the margins of
    both geoms and ignores ``gap``, so a margin lifts the robot off the surface).  Contact
    *flags* are geometric: :mod:`.sim` flags a wheel within ``contact_tolerance`` (1 mm) of a
    surface, so the flags do not flicker with sub-millimetre stick-slip chatter; normal forces
    come from the solver's contacts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import numpy as np

from geotruss_planner.truss.geometry import (
    ACTUATOR_OUTER_DIAMETER,
    DEFAULT_PARAMS,
    FL,
    FR,
    FT,
    MB,
    MEMBER_NAMES,
    MEMBERS,
    N_NODES,
    NODE_NAMES,
    RL,
    RR,
    RT,
    WHEEL_NAMES,
    WHEEL_NODES,
    FloatArray,
    TrussParams,
    node_masses,
)

from .errors import SimError
from .scenarios import Scenario

#: Wheel axles: (name, axle node, node on the axle's slide, top node of the torque arm).
AXLES: tuple[tuple[str, int, int, int], ...] = (("F", FL, FR, FT), ("R", RL, RR, RT))
#: Bottom member of each axle (the slide joint) in MEMBERS order.
AXLE_MEMBERS: tuple[int, ...] = (0, 6)
#: Members with a collision sleeve (ball-jointed at MB): ML-MB, MR-MB, FL-MB, FR-MB, RL-MB, RR-MB.
SLEEVE_MEMBERS: tuple[int, ...] = (4, 5, 10, 12, 16, 18)
#: Members with collision capsules (sleeves and the two bottom members).
COLLIDING_MEMBERS: tuple[int, ...] = tuple(sorted(AXLE_MEMBERS + SLEEVE_MEMBERS))
#: Nodes that are translation-only bodies (the others are on the axles).
FREE_NODES: tuple[int, ...] = tuple(
    i for i in range(N_NODES) if i not in {a[1] for a in AXLES} | {a[2] for a in AXLES}
)


@dataclass(frozen=True)
class SimOptions:
    """Simulation numerics (not robot parameters).  Units in the comments."""

    timestep: float = 0.001  # s
    member_kp: float = 3.0e5  # N/m, member servo stiffness (a 54 N load deflects 0.18 mm)
    member_dampratio: float = 1.0  # -, critical damping of the member servo
    hold_force_ratio: float = 10.0  # -, self-locking holding force / member_force_max
    end_stop_margin: float = 0.0005  # m, target clamp inside the mechanical end stops
    wheel_kv: float = 2.0  # N m s/rad, wheel velocity-servo gain
    wheel_rotor_mass: float = 0.30  # kg, rotating part of each 0.70 kg wheel module
    wheel_armature: float = 0.002  # kg m^2, reflected motor inertia
    wheel_damping: float = 0.002  # N m s/rad, bearing drag
    slide_damping: float = 0.05  # N s/m, node slide joints (numerical dissipation only)
    hub_radius: float = 0.03  # m, collision sphere of a non-wheel hub
    capsule_gap: float = 0.035  # m, member capsule ends this far from the node centres
    sleeve_mass: float = 0.02  # kg, each sleeve tube / rod body (taken from its end node)
    arm_mass: float = 0.01  # kg, each torque-arm body (taken from the node it sits on)
    link_armature: float = 1e-4  # kg m^2, sleeve ball and arm hinge (numerical)
    member_visual_width: float = 0.006  # m, tendon drawing width
    step_depth: float = 2.5  # m, length of the step box beyond the wall
    step_halfwidth: float = 0.6  # m
    top_slab: float = 0.005  # m, thickness of the top-surface slab
    contact_tolerance: float = 0.001  # m, a wheel within this of a surface touches it
    solref: tuple[float, float] = (0.005, 1.0)  # contact / limit / equality reference
    cone: str = "elliptic"  # friction cone ("elliptic" or "pyramidal")
    impratio: float = 10.0  # -, friction-to-normal impedance ratio (elliptic cones)
    noslip_iterations: int = 2  # -, post-solve friction iterations (no creep under static load)
    substep: int = 2  # physics steps between stall checks in sim.TrussSim
    camera_distance: float = 2.4  # m, fixed side camera distance from the y = 0 plane
    render_width: int = 480  # px
    render_height: int = 320  # px

    def __post_init__(self) -> None:
        for name in (
            "timestep",
            "member_kp",
            "member_dampratio",
            "hold_force_ratio",
            "wheel_kv",
            "wheel_rotor_mass",
            "hub_radius",
            "capsule_gap",
            "sleeve_mass",
            "arm_mass",
            "link_armature",
            "impratio",
            "step_depth",
            "step_halfwidth",
            "top_slab",
            "camera_distance",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise SimError(f"SimOptions.{name} must be finite and > 0, got {v!r}")
        if self.timestep > 0.002:
            raise SimError(f"SimOptions.timestep {self.timestep} s: the member servo needs <= 2 ms")
        if self.hold_force_ratio < 1.0:
            raise SimError("SimOptions.hold_force_ratio must be >= 1 (holding >= thrust)")
        if self.cone not in ("elliptic", "pyramidal"):
            raise SimError(f"SimOptions.cone must be 'elliptic' or 'pyramidal', got {self.cone!r}")
        if self.substep < 1 or self.substep > 20:
            raise SimError(f"SimOptions.substep must be in [1, 20], got {self.substep}")


DEFAULT_OPTIONS = SimOptions()

#: Names used in the MJCF (the simulator looks them up by name).
GROUND_GEOM = "ground"
WALL_GEOM = "step_wall"
TOP_GEOM = "step_top"
SIDE_CAMERA = "side"


def node_body(i: int) -> str:
    return f"node_{NODE_NAMES[i]}"


def node_site(i: int) -> str:
    return f"site_{NODE_NAMES[i]}"


def member_tendon(e: int) -> str:
    return f"member_{e:02d}_{MEMBER_NAMES[e]}"


def member_actuator(e: int) -> str:
    return f"act_member_{e:02d}"


def wheel_joint(w: int) -> str:
    return f"wheel_{WHEEL_NAMES[w]}"


def wheel_body(w: int) -> str:
    return f"wheel_body_{WHEEL_NAMES[w]}"


def wheel_geom(w: int) -> str:
    return f"wheel_geom_{WHEEL_NAMES[w]}"


def wheel_actuator(w: int) -> str:
    return f"act_wheel_{WHEEL_NAMES[w]}"


def hub_geom(i: int) -> str:
    return f"hub_{NODE_NAMES[i]}"


def axle_free_joint(name: str) -> str:
    return f"axle_{name}_free"


def axle_slide_joint(name: str) -> str:
    return f"axle_{name}_slide"


def arm_hinge_joint(name: str) -> str:
    return f"arm_{name}_hinge"


def arm_slide_joint(name: str) -> str:
    return f"arm_{name}_slide"


def sleeve_ball_joint(e: int) -> str:
    return f"sleeve_{e:02d}_ball"


def sleeve_slide_joint(e: int) -> str:
    return f"sleeve_{e:02d}_slide"


def member_geoms(e: int) -> tuple[str, str]:
    """Names of the two collision capsules (tube, rod) of a colliding member."""
    return f"member_{e:02d}_tube", f"member_{e:02d}_rod"


def _v(*xs: float) -> str:
    return " ".join(f"{x:.9g}" for x in xs)


def axle_frame(nodes: FloatArray, axle: int, top: int, other: int) -> FloatArray:
    """Rotation (3, 3) of an axle body (columns: x along axle->other, z towards ``top``)."""
    p = np.asarray(nodes, dtype=float)
    x = p[other] - p[axle]
    x = x / np.linalg.norm(x)
    t = p[top] - p[axle]
    z = t - (t @ x) * x
    nz = np.linalg.norm(z)
    if nz < 1e-9:
        raise SimError("the top node lies on the axle line: no axle frame")
    z = z / nz
    return np.column_stack([x, np.cross(z, x), z])


def mat_to_quat(r: FloatArray) -> FloatArray:
    """Unit quaternion (w, x, y, z) of a rotation matrix."""
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(r, dtype=float).ravel())
    return q


def quat_x_to(v: FloatArray) -> FloatArray:
    """The shortest-arc quaternion (w, x, y, z) turning +x onto the direction ``v``."""
    u = np.asarray(v, dtype=float) / np.linalg.norm(v)
    c = float(u[0])
    if c < -1.0 + 1e-12:
        return np.array([0.0, 0.0, 0.0, 1.0])
    q = np.array([1.0 + c, 0.0, -u[2], u[1]])  # axis e_x x u, angle acos(c)
    return q / np.linalg.norm(q)


def body_masses(
    scenario: Scenario, params: TrussParams = DEFAULT_PARAMS, options: SimOptions = DEFAULT_OPTIONS
) -> tuple[FloatArray, float]:
    """Mass of each node body (9,) and of each wheel rotor body [kg].

    node body + its wheel rotor + the sleeve / arm bodies taken from it = ``node_masses(params)``
    + payload on that node.
    """
    if options.wheel_rotor_mass >= params.wheel_mass:
        raise SimError(
            f"wheel_rotor_mass {options.wheel_rotor_mass} kg must be below the wheel module mass "
            f"{params.wheel_mass} kg"
        )
    m = node_masses(params).copy()
    for n in WHEEL_NODES:
        m[n] -= options.wheel_rotor_mass
    for e in SLEEVE_MEMBERS:
        i, j = (int(k) for k in MEMBERS[e])
        m[i] -= options.sleeve_mass
        m[j] -= options.sleeve_mass
    for _, a, _, top in AXLES:
        m[a] -= options.arm_mass
        m[top] -= options.arm_mass
    for node, kg in scenario.payload:
        m[node] += kg
    if np.any(m <= 0.0):
        raise SimError("sleeve / arm / rotor masses exceed a node's mass")
    return m, options.wheel_rotor_mass


def _sleeve_parent(e: int) -> tuple[int, int]:
    """(node with the sleeve's ball joint (MB), the far node) of a sleeve member."""
    i, j = (int(k) for k in MEMBERS[e])
    return (i, j) if i == MB else (j, i)


def build_mjcf(
    scenario: Scenario,
    start_nodes: FloatArray,
    params: TrussParams | None = None,
    options: SimOptions = DEFAULT_OPTIONS,
) -> str:
    """The MJCF string of the robot (bodies placed at ``start_nodes`` (9, 3) m) on the step.

    ``params`` defaults to ``scenario.params()`` (the model with the scenario's force limit).
    Joint positions of the axles, arms and sleeves are set by :mod:`.sim` from node positions.
    """
    p = scenario.params() if params is None else params
    nodes = np.asarray(start_nodes, dtype=float)
    if nodes.shape != (N_NODES, 3) or not np.all(np.isfinite(nodes)):
        raise SimError(f"start_nodes must be a finite (9, 3) array, got shape {nodes.shape}")
    masses, rotor = body_masses(scenario, p, options)
    r = p.wheel_radius
    h = scenario.height
    wx = scenario.wall_x
    fr = scenario.friction
    sr = _v(*options.solref)
    hold = options.hold_force_ratio * p.member_force_max
    lo = p.length_min + options.end_stop_margin
    hi = p.length_max - options.end_stop_margin
    d = options.step_depth
    hw = options.step_halfwidth
    slab = min(options.top_slab, 0.5 * h)
    wall_h = h - slab
    cam_x = wx + 0.1
    cam_z = 0.75 + 0.5 * h
    cr = 0.5 * ACTUATOR_OUTER_DIAMETER
    c0 = options.capsule_gap
    cl = p.length_min - 2.0 * c0  # tube / rod capsule length
    if cl <= 0.0:
        raise SimError(f"capsule_gap {c0} m leaves no member capsule")
    sm, am = options.sleeve_mass, options.arm_mass
    la = options.link_armature

    out: list[str] = []
    a = out.append
    a(f'<mujoco model="geotrussrover_{scenario.name}">')
    a('  <compiler angle="radian" autolimits="true"/>')
    a(
        f'  <option timestep="{options.timestep:.9g}" integrator="implicitfast" solver="Newton" '
        f'cone="{options.cone}" impratio="{options.impratio:.9g}" '
        f'noslip_iterations="{options.noslip_iterations:d}" gravity="0 0 {-p.gravity:.9g}" '
        'iterations="50" ls_iterations="20"/>'
    )
    a('  <size memory="16M"/>')
    a("  <visual>")
    a(
        f'    <global offwidth="{max(options.render_width, 640)}" '
        f'offheight="{max(options.render_height, 480)}"/>'
    )
    a('    <quality shadowsize="0"/>')
    a('    <headlight ambient="0.45 0.45 0.45" diffuse="0.5 0.5 0.5" specular="0 0 0"/>')
    a("  </visual>")
    a("  <default>")
    a(f'    <geom solref="{sr}" condim="3"/>')
    a(f'    <tendon solreflimit="{sr}"/>')
    a(f'    <equality solref="{sr}"/>')
    a(f'    <joint solreflimit="{sr}"/>')
    a(
        f'    <default class="robot"><geom contype="2" conaffinity="1" '
        f'friction="{p.friction:.9g} 0.005 0.0001"/></default>'
    )
    a(
        f'    <default class="member"><geom type="capsule" contype="2" conaffinity="1" '
        f'size="{cr:.9g}" mass="0" material="member" '
        f'friction="{p.friction:.9g} 0.005 0.0001"/></default>'
    )
    a('    <default class="world"><geom contype="1" conaffinity="2" priority="1"/></default>')
    a("  </default>")
    a("  <asset>")
    a(
        '    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.68 0.85" '
        'rgb2="0.95 0.95 0.97" width="64" height="64"/>'
    )
    a(
        '    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.82 0.78" '
        'rgb2="0.72 0.72 0.68" width="256" height="256"/>'
    )
    a('    <material name="ground" texture="grid" texrepeat="8 8" reflectance="0"/>')
    a('    <material name="step" rgba="0.62 0.52 0.42 1"/>')
    a('    <material name="top" rgba="0.70 0.60 0.48 1"/>')
    a('    <material name="hub" rgba="0.25 0.25 0.28 1"/>')
    a('    <material name="wheel" rgba="0.08 0.08 0.08 1"/>')
    a('    <material name="member" rgba="0.15 0.45 0.85 1"/>')
    a('    <material name="arm" rgba="0.85 0.45 0.15 1"/>')
    a("  </asset>")
    a("  <worldbody>")
    a(
        f'    <geom name="{GROUND_GEOM}" class="world" type="plane" size="6 3 0.1" '
        f'material="ground" friction="{fr.ground:.9g} 0.005 0.0001"/>'
    )
    a(
        f'    <geom name="{WALL_GEOM}" class="world" type="box" '
        f'pos="{_v(wx + d / 2, 0, wall_h / 2)}" size="{_v(d / 2, hw, wall_h / 2)}" '
        f'material="step" friction="{fr.wall:.9g} 0.005 0.0001"/>'
    )
    a(
        f'    <geom name="{TOP_GEOM}" class="world" type="box" '
        f'pos="{_v(wx + d / 2, 0, h - slab / 2)}" size="{_v(d / 2, hw, slab / 2)}" '
        f'material="top" friction="{fr.top:.9g} 0.005 0.0001"/>'
    )
    a(
        f'    <camera name="{SIDE_CAMERA}" mode="fixed" '
        f'pos="{_v(cam_x, -options.camera_distance, cam_z)}" xyaxes="1 0 0 0 0.2 0.98" '
        'fovy="45"/>'
    )
    a('    <light name="sun" directional="true" pos="0 -2 4" dir="0.2 0.5 -1" castshadow="false"/>')

    def inertial(mass: float, diag: tuple[float, float, float], ind: str) -> None:
        a(f'{ind}<inertial pos="0 0 0" mass="{mass:.9g}" diaginertia="{_v(*diag)}"/>')

    def wheel(w: int, ind: str) -> None:
        a(f'{ind}<body name="{wheel_body(w)}">')
        a(
            f'{ind}  <joint name="{wheel_joint(w)}" type="hinge" axis="-1 0 0" '
            f'armature="{options.wheel_armature:.9g}" damping="{options.wheel_damping:.9g}"/>'
        )
        a(
            f'{ind}  <geom name="{wheel_geom(w)}" class="robot" type="sphere" size="{r:.9g}" '
            f'mass="{rotor:.9g}" material="wheel"/>'
        )
        # spokes: a visual cue of the wheel's rotation in renders (no collision, no mass)
        off = -1.01 * r if WHEEL_NODES[w] in (FL, RL) else 1.01 * r  # outboard side
        a(
            f'{ind}  <geom type="box" size="{_v(0.004, 0.9 * r, 0.008)}" contype="0" '
            f'conaffinity="0" mass="0" pos="{_v(off, 0, 0)}" rgba="0.9 0.8 0.2 1"/>'
        )
        a(f"{ind}</body>")

    def sleeve(e: int, ind: str) -> None:
        tube, rod = member_geoms(e)
        a(f'{ind}<body name="sleeve_{e:02d}">')
        a(
            f'{ind}  <joint name="{sleeve_ball_joint(e)}" type="ball" '
            f'armature="{la:.9g}" damping="{la:.9g}"/>'
        )
        inertial(sm, (1e-6, sm * cl * cl / 12, sm * cl * cl / 12), ind + "  ")
        a(f'{ind}  <geom name="{tube}" class="member" fromto="{_v(c0, 0, 0, c0 + cl, 0, 0)}"/>')
        a(f'{ind}  <body name="sleeve_rod_{e:02d}">')
        a(
            f'{ind}    <joint name="{sleeve_slide_joint(e)}" type="slide" axis="1 0 0" '
            f'damping="{options.slide_damping:.9g}"/>'
        )
        inertial(sm, (1e-6, sm * cl * cl / 12, sm * cl * cl / 12), ind + "    ")
        a(f'{ind}    <geom name="{rod}" class="member" fromto="{_v(-c0 - cl, 0, 0, -c0, 0, 0)}"/>')
        a(f'{ind}    <site name="sleeve_tip_{e:02d}" size="0.005"/>')
        a(f"{ind}  </body>")
        a(f"{ind}</body>")

    for i in FREE_NODES:
        x, y, z = nodes[i]
        a(f'    <body name="{node_body(i)}" pos="{_v(x, y, z)}">')
        for ax, vec in (("x", "1 0 0"), ("y", "0 1 0"), ("z", "0 0 1")):
            a(
                f'      <joint name="{NODE_NAMES[i]}_{ax}" type="slide" axis="{vec}" '
                f'damping="{options.slide_damping:.9g}"/>'
            )
        inertial(masses[i], (1e-4, 1e-4, 1e-4), "      ")
        a(f'      <site name="{node_site(i)}" size="0.01"/>')
        a(
            f'      <geom name="{hub_geom(i)}" class="robot" type="sphere" '
            f'size="{options.hub_radius:.9g}" mass="0" material="hub"/>'
        )
        for e in SLEEVE_MEMBERS:
            if _sleeve_parent(e)[0] == i:
                sleeve(e, "      ")
        a("    </body>")
    for (name, ax_node, other, top), e in zip(AXLES, AXLE_MEMBERS, strict=True):
        rot = axle_frame(nodes, ax_node, top, other)
        q = mat_to_quat(rot)
        length = float(np.linalg.norm(nodes[other] - nodes[ax_node]))
        tube, rod = member_geoms(e)
        wa, wo = WHEEL_NODES.index(ax_node), WHEEL_NODES.index(other)
        a(f'    <body name="{node_body(ax_node)}" pos="{_v(*nodes[ax_node])}" quat="{_v(*q)}">')
        a(f'      <freejoint name="{axle_free_joint(name)}"/>')
        inertial(masses[ax_node], (1e-3, 1e-3, 1e-3), "      ")
        a(f'      <site name="{node_site(ax_node)}" size="0.01"/>')
        a(f'      <geom name="{tube}" class="member" fromto="{_v(c0, 0, 0, c0 + cl, 0, 0)}"/>')
        wheel(wa, "      ")
        a(f'      <body name="arm_{name}">')
        a(
            f'        <joint name="{arm_hinge_joint(name)}" type="hinge" axis="0 1 0" '
            f'armature="{la:.9g}" damping="{la:.9g}"/>'
        )
        inertial(am, (1e-5, 1e-5, 1e-5), "        ")
        a(f'        <body name="arm_tip_{name}">')
        a(
            f'          <joint name="{arm_slide_joint(name)}" type="slide" axis="0 0 1" '
            f'damping="{options.slide_damping:.9g}"/>'
        )
        inertial(am, (1e-5, 1e-5, 1e-5), "          ")
        a(
            f'          <geom type="capsule" fromto="0 0 {-0.3:.9g} 0 0 -0.05" size="0.006" '
            'contype="0" conaffinity="0" mass="0" material="arm"/>'
        )
        a(f'          <site name="arm_tip_{name}" size="0.005"/>')
        a("        </body>")
        a("      </body>")
        a(f'      <body name="{node_body(other)}" pos="{_v(length, 0, 0)}">')
        a(
            f'        <joint name="{axle_slide_joint(name)}" type="slide" axis="1 0 0" '
            f'damping="{options.slide_damping:.9g}"/>'
        )
        inertial(masses[other], (1e-3, 1e-3, 1e-3), "        ")
        a(f'        <site name="{node_site(other)}" size="0.01"/>')
        a(f'        <geom name="{rod}" class="member" fromto="{_v(-c0 - cl, 0, 0, -c0, 0, 0)}"/>')
        wheel(wo, "        ")
        for e2 in SLEEVE_MEMBERS:
            if _sleeve_parent(e2)[0] == other:
                sleeve(e2, "        ")
        a("      </body>")
        a("    </body>")
    a("  </worldbody>")
    a("  <equality>")
    for name, _, _, top in AXLES:
        a(
            f'    <connect name="torque_arm_{name}" site1="arm_tip_{name}" '
            f'site2="{node_site(top)}"/>'
        )
    for e in SLEEVE_MEMBERS:
        a(
            f'    <connect name="sleeve_{e:02d}" site1="sleeve_tip_{e:02d}" '
            f'site2="{node_site(_sleeve_parent(e)[1])}"/>'
        )
    a("  </equality>")
    a("  <tendon>")
    for e, (i, j) in enumerate(MEMBERS):
        a(
            f'    <spatial name="{member_tendon(e)}" limited="true" '
            f'range="{_v(p.length_min, p.length_max)}" width="{options.member_visual_width:.9g}" '
            f'material="member">'
        )
        a(f'      <site site="{node_site(int(i))}"/><site site="{node_site(int(j))}"/>')
        a("    </spatial>")
    a("  </tendon>")
    a("  <actuator>")
    for e in range(len(MEMBERS)):
        a(
            f'    <intvelocity name="{member_actuator(e)}" tendon="{member_tendon(e)}" '
            f'kp="{options.member_kp:.9g}" dampratio="{options.member_dampratio:.9g}" '
            f'ctrlrange="{_v(-p.member_rate_max, p.member_rate_max)}" '
            f'actrange="{_v(lo, hi)}" forcerange="{_v(-hold, hold)}"/>'
        )
    for w in range(len(WHEEL_NODES)):
        a(
            f'    <velocity name="{wheel_actuator(w)}" joint="{wheel_joint(w)}" '
            f'kv="{options.wheel_kv:.9g}" '
            f'ctrlrange="{_v(-p.wheel_speed_max, p.wheel_speed_max)}" '
            f'forcerange="{_v(-p.wheel_torque_max, p.wheel_torque_max)}"/>'
        )
    a("  </actuator>")
    a(f'  <custom><text name="scenario" data={quoteattr(scenario.name)}/></custom>')
    a("</mujoco>")
    return "\n".join(out) + "\n"
