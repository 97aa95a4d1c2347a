"""MJCF of GeoTrussRover on a step, generated from the truss model and a scenario.

Every robot number comes from :mod:`geotruss_core.truss.geometry` (``TrussParams``,
``MEMBERS``, ``WHEEL_NODES``, ``node_masses``); only simulation numerics live in
:class:`SimOptions`.  Modelling choices (measured on prototypes, see ENVIRONMENT.md):

Nodes
    9 bodies, each with three slide joints (x, y, z) and no rotation: a spherical-joint hub is
    a point.  Mass per node = ``node_masses()`` (hub + half of every incident member + the wheel
    module on wheel nodes) + scenario payload.  Non-wheel hubs carry a small collision sphere
    (``hub_radius``) so the body can catch the step edge.

Members
    21 spatial tendons between node-centre sites (pin-to-pin length, as in the model), with
    end stops at ``[length_min, length_max]`` (tendon limits).  Each is driven by an
    ``intvelocity`` actuator: the commanded rate (ctrl, clamped by MuJoCo to
    ``+-member_rate_max``) is integrated into the target length (act, clamped to the stroke
    less ``end_stop_margin``) and a stiff servo (``member_kp``, critically damped) holds the
    tendon at the target.  The dual lead screw is modelled as **self-locking**: its force range
    is ``hold_force_ratio * member_force_max`` (it holds any load a screw can hold and does not
    backdrive), and the *thrust while moving* is limited to ``member_force_max`` by the
    simulator (:mod:`.sim`), which stalls a member whose load opposes its motion at the limit.
    Axial force is read from ``actuator_force`` (compression positive there; the state reports
    tension positive).  Tendons do not collide: a member bar can pass through the step edge;
    :mod:`.sim` reports how deep (``member_step_penetration``).

Wheels
    A sphere of the wheel radius centred on its node, so a wheel on a surface has its node one
    radius off it, exactly the planner's contact model, whatever the axle's tilt.  Each wheel
    body is a child of its node body with a hinge about the world y axis (node bodies are
    translation-only, so the axle stays parallel to y: + spin rolls forward on the ground and
    climbs on the wall).  The motor is a velocity servo with ``ctrlrange = +-wheel_speed_max``
    and ``forcerange = +-wheel_torque_max``.  Torque path: the motor's reaction torque goes
    through the node's slide joints to the world, not into the truss (the planner's model
    neglects the wheel module moment in the same way).  Only translation is transmitted to the
    truss: traction and normal forces act at the node centre.

Contacts
    Robot geoms collide only with the world (contype 2 / conaffinity 1 against 1 / 2).  Ground
    plane, step wall block and a thin top slab carry the scenario's friction (``priority`` so
    their friction is used); ``condim=3``; pyramidal cones; no contact margin (MuJoCo 4.0.1
    adds the margins of both geoms and ignores ``gap``, so a margin lifts the robot off the
    surface).  Contact *flags* are therefore geometric: :mod:`.sim` calls ``mj_geomDistance``
    between each wheel and each world geom and flags a wheel within ``contact_tolerance`` (1 mm)
    of it, so the flags do not flicker with sub-millimetre stick-slip chatter; normal forces
    come from the solver's contacts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import numpy as np

from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    MEMBER_NAMES,
    MEMBERS,
    N_NODES,
    NODE_NAMES,
    WHEEL_NAMES,
    WHEEL_NODES,
    FloatArray,
    TrussParams,
    node_masses,
)

from .errors import SimError
from .scenarios import Scenario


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
    member_visual_width: float = 0.012  # m, tendon drawing width
    step_depth: float = 2.5  # m, length of the step box beyond the wall
    step_halfwidth: float = 0.6  # m
    top_slab: float = 0.005  # m, thickness of the top-surface slab
    contact_tolerance: float = 0.001  # m, a wheel within this of a surface touches it
    solref: tuple[float, float] = (0.005, 1.0)  # contact / limit / equality reference
    substep: int = 2  # physics steps between stall checks in sim.TrussSim
    camera_distance: float = 2.4  # m, fixed side camera distance from the y = 0 plane
    render_width: int = 480  # px
    render_height: int = 320  # px

    def __post_init__(self) -> None:
        for name in ("timestep", "member_kp", "member_dampratio", "hold_force_ratio",
                     "wheel_kv", "wheel_rotor_mass", "hub_radius", "step_depth",
                     "step_halfwidth", "top_slab", "camera_distance"):  # fmt: skip
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise SimError(f"SimOptions.{name} must be finite and > 0, got {v!r}")
        if self.timestep > 0.002:
            raise SimError(f"SimOptions.timestep {self.timestep} s: the member servo needs <= 2 ms")
        if self.hold_force_ratio < 1.0:
            raise SimError("SimOptions.hold_force_ratio must be >= 1 (holding >= thrust)")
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


def wheel_geom(w: int) -> str:
    return f"wheel_geom_{WHEEL_NAMES[w]}"


def wheel_actuator(w: int) -> str:
    return f"act_wheel_{WHEEL_NAMES[w]}"


def hub_geom(i: int) -> str:
    return f"hub_{NODE_NAMES[i]}"


def _v(*xs: float) -> str:
    return " ".join(f"{x:.9g}" for x in xs)


def body_masses(
    scenario: Scenario, params: TrussParams = DEFAULT_PARAMS, options: SimOptions = DEFAULT_OPTIONS
) -> tuple[FloatArray, float]:
    """Mass of each node body (9,) and of each wheel rotor body [kg].

    node body + its wheel rotor = ``node_masses(params)`` + payload on that node.
    """
    if options.wheel_rotor_mass >= params.wheel_mass:
        raise SimError(
            f"wheel_rotor_mass {options.wheel_rotor_mass} kg must be below the wheel module mass "
            f"{params.wheel_mass} kg"
        )
    m = node_masses(params).copy()
    for n in WHEEL_NODES:
        m[n] -= options.wheel_rotor_mass
    for node, kg in scenario.payload:
        m[node] += kg
    return m, options.wheel_rotor_mass


def build_mjcf(
    scenario: Scenario,
    start_nodes: FloatArray,
    params: TrussParams | None = None,
    options: SimOptions = DEFAULT_OPTIONS,
) -> str:
    """The MJCF string of the robot (bodies placed at ``start_nodes`` (9, 3) m) on the step.

    ``params`` defaults to ``scenario.params()`` (the model with the scenario's force limit).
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

    out: list[str] = []
    a = out.append
    a(f'<mujoco model="geotrussrover_{scenario.name}">')
    a('  <compiler angle="radian" autolimits="true"/>')
    a(
        f'  <option timestep="{options.timestep:.9g}" integrator="implicitfast" solver="Newton" '
        f'cone="pyramidal" impratio="1" gravity="0 0 {-p.gravity:.9g}" iterations="50" '
        'ls_iterations="20"/>'
    )
    a('  <size memory="8M"/>')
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
    a(
        f'    <default class="robot"><geom contype="2" conaffinity="1" '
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
    for i in range(N_NODES):
        x, y, z = nodes[i]
        a(f'    <body name="{node_body(i)}" pos="{_v(x, y, z)}">')
        for ax, vec in (("x", "1 0 0"), ("y", "0 1 0"), ("z", "0 0 1")):
            a(
                f'      <joint name="{NODE_NAMES[i]}_{ax}" type="slide" axis="{vec}" '
                f'damping="{options.slide_damping:.9g}"/>'
            )
        a(f'      <inertial pos="0 0 0" mass="{masses[i]:.9g}" diaginertia="1e-4 1e-4 1e-4"/>')
        a(f'      <site name="{node_site(i)}" size="0.01"/>')
        if i in WHEEL_NODES:
            w = WHEEL_NODES.index(i)
            a(f'      <body name="wheel_body_{WHEEL_NAMES[w]}">')
            a(
                f'        <joint name="{wheel_joint(w)}" type="hinge" axis="0 1 0" '
                f'armature="{options.wheel_armature:.9g}" damping="{options.wheel_damping:.9g}"/>'
            )
            a(
                f'        <geom name="{wheel_geom(w)}" class="robot" type="sphere" size="{r:.9g}" '
                f'mass="{rotor:.9g}" material="wheel"/>'
            )
            # spokes: a visual cue of the wheel's rotation in renders (no collision, no mass)
            a(
                f'        <geom type="box" size="{_v(0.9 * r, 0.004, 0.008)}" contype="0" '
                f'conaffinity="0" mass="0" pos="0 {1.01 * r if i in (0, 6) else -1.01 * r} 0" '
                'rgba="0.9 0.8 0.2 1"/>'
            )
            a("      </body>")
        else:
            a(
                f'      <geom name="{hub_geom(i)}" class="robot" type="sphere" '
                f'size="{options.hub_radius:.9g}" mass="0" material="hub"/>'
            )
        a("    </body>")
    a("  </worldbody>")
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
