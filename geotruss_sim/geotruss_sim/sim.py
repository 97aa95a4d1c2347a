"""ROS-free MuJoCo simulator of GeoTrussRover: :class:`TrussSim`.

::

    sim = TrussSim(get_scenario("source"))
    sim.reset()                                   # plan start pose, gravity ramp, settle
    sim.step(ActuatorCommandSample(0.0, rates, wheel_speeds), 0.02)
    s = sim.state()                               # TrussStateSample (noise-free)

Actuator semantics (the "hardware" the controller talks to)
-----------------------------------------------------------
- Member rate commands are clamped to ``+-member_rate_max`` (non-finite -> 0) and integrated
  into a target length that never leaves ``[length_min, length_max]`` (less a 0.5 mm margin);
  a stiff servo holds the bar at its target and the tendon end stops bound it.  Whatever is
  commanded, no member leaves its stroke or moves faster than its rated speed.
- Self-locking lead screw: a member whose load opposes its motion stalls (its target stops)
  when moving would take more than ``member_force_max`` of thrust; it keeps holding the load
  (no backdriving) up to ``hold_force_ratio * member_force_max``.
- Wheel speed commands are clamped to ``+-wheel_speed_max``; the wheel motor is a velocity
  servo limited to ``wheel_torque_max``.
- ``stop`` holds every member and stops every wheel.

Every :meth:`TrussSim.step` checks MuJoCo's warning counters and the state: a bad acceleration
(MuJoCo silently resets the data then) or a non-finite value raises :class:`SimInstabilityError`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import mujoco
import numpy as np

from geotruss_core.step_plan import (
    SOURCE_NONE,
    SOURCE_SIMULATED,
    ActuatorCommandSample,
    StepPlan,
    TrussStateSample,
)
from geotruss_core.truss.contact import PHASE_UNKNOWN, Surface, classify_phase
from geotruss_core.truss.geometry import (
    ACTUATOR_OUTER_DIAMETER,
    MEMBER_NAMES,
    MEMBERS,
    N_MEMBERS,
    N_NODES,
    N_WHEELS,
    NODE_NAMES,
    WHEEL_NODES,
    FloatArray,
    TrussParams,
)

from . import mjcf
from .errors import SimError, SimInstabilityError
from .scenarios import Noise, Scenario

_I = MEMBERS[:, 0]
_J = MEMBERS[:, 1]
#: Surface priority when a wheel touches several (TrussState: "highest-priority one").
_PRIORITY = {Surface.NONE: 0, Surface.GROUND: 1, Surface.WALL: 2, Surface.TOP: 3}


def default_start_nodes(scenario: Scenario, params: TrussParams) -> FloatArray:
    """The planner's start pose (nominal morphology, front rims just before the wall) plus the
    scenario's start offset, (9, 3) [m]."""
    from geotruss_core.truss.outcomes import start_nodes

    return offset_nodes(start_nodes(scenario.wall_x, params), scenario)


def offset_nodes(nodes: FloatArray, scenario: Scenario) -> FloatArray:
    """Nodes (9, 3) turned by the scenario's start yaw about the vertical through the wheel
    centroid, then shifted by its start offset (dx, dy)."""
    p = np.array(nodes, dtype=float).reshape(N_NODES, 3)
    if scenario.start_yaw_deg != 0.0:
        c = p[list(WHEEL_NODES)].mean(axis=0)
        a = math.radians(scenario.start_yaw_deg)
        rz = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
        p[:, :2] = (p[:, :2] - c[:2]) @ rz.T + c[:2]
    p[:, 0] += scenario.start_offset[0]
    p[:, 1] += scenario.start_offset[1]
    return p


def plan_start_nodes(plan: StepPlan, scenario: Scenario) -> FloatArray:
    """Start pose of a plan: its nominal configuration plus the scenario's start offset."""
    return offset_nodes(plan.nominal.nodes, scenario)


@dataclass(frozen=True)
class SimDiagnostics:
    """Simulator-side facts the published state does not carry.

    targets (21,) m: integrated member target lengths; stalled (21,) bool: stalled in the last
    substep; stall_time_s (21,) s: accumulated stall time; hold_saturated_time_s (21,) s: time
    at the holding-force limit (the screw slipping); member_step_penetration_m: deepest member
    bar axis inside the step or ground now (0 = clear), max_member_step_penetration_m: the
    deepest over the diagnostics taken since the reset; hub_contacts: names of hubs touching
    the world now; bad_commands: non-finite command entries replaced by 0 so far;
    wheel_slip_m (4,) m: each wheel's sideways slip along its axle since the reset (path length
    of its contact point's velocity along the axle, integrated every substep);
    max_contact_penetration_m: deepest solver contact of a hub or member capsule with the world
    since the reset (the soft contacts' give; the geoms themselves stop at the surface).
    """

    time: float
    targets: FloatArray
    stalled: np.ndarray
    stall_time_s: FloatArray
    hold_saturated_time_s: FloatArray
    member_step_penetration_m: float
    max_member_step_penetration_m: float
    hub_contacts: tuple[str, ...]
    bad_commands: int
    wheel_slip_m: FloatArray
    max_contact_penetration_m: float


class _PoseMap:
    """Joint positions of the model for given node positions (9, 3) m.

    Translation-only nodes: slide offsets from their build positions; each axle: free-joint
    position and orientation (:func:`.mjcf.axle_frame`), the bottom member's slide, the torque
    arm's hinge angle and length (its tip on the top node); each sleeve: the ball joint turning
    the tube onto the member and the rod's slide (the tip on the far node).
    """

    def __init__(self, m: mujoco.MjModel, build_nodes: FloatArray) -> None:
        jid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)  # noqa: E731
        q = lambda n: int(m.jnt_qposadr[jid(n)])  # noqa: E731
        self.p0 = np.array(build_nodes, dtype=float)
        self.free = [(i, [q(f"{NODE_NAMES[i]}_{a}") for a in "xyz"]) for i in mjcf.FREE_NODES]
        self.axles = []
        for name, a, o, top in mjcf.AXLES:
            body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, mjcf.node_body(o))
            self.axles.append(
                (
                    a,
                    o,
                    top,
                    q(mjcf.axle_free_joint(name)),
                    q(mjcf.axle_slide_joint(name)),
                    float(m.body_pos[body][0]),
                    q(mjcf.arm_hinge_joint(name)),
                    q(mjcf.arm_slide_joint(name)),
                )
            )
        self.sleeves = []
        for e in mjcf.SLEEVE_MEMBERS:
            i, j = mjcf._sleeve_parent(e)
            self.sleeves.append((i, j, q(mjcf.sleeve_ball_joint(e)), q(mjcf.sleeve_slide_joint(e))))

    def set_qpos(self, qpos: np.ndarray, p: FloatArray) -> None:
        rot: dict[int, FloatArray] = {}
        for i, adr in self.free:
            qpos[adr] = p[i] - self.p0[i]
        for a, o, top, fadr, sadr, l0, hadr, tadr in self.axles:
            r = mjcf.axle_frame(p, a, top, o)
            rot[a] = rot[o] = r
            qpos[fadr : fadr + 3] = p[a]
            qpos[fadr + 3 : fadr + 7] = mjcf.mat_to_quat(r)
            qpos[sadr] = float(np.linalg.norm(p[o] - p[a])) - l0
            t = r.T @ (p[top] - p[a])  # top node in the axle frame: (tx, 0, tz)
            qpos[hadr] = math.atan2(t[0], t[2])
            qpos[tadr] = math.hypot(t[0], t[2])
        for i, j, badr, sadr in self.sleeves:
            r = rot.get(i, np.eye(3))
            u = r.T @ (p[j] - p[i])
            qpos[badr : badr + 4] = mjcf.quat_x_to(u)
            qpos[sadr] = float(np.linalg.norm(u))


class TrussSim:
    """MuJoCo model of the robot on the scenario's step, stepped with actuator commands.

    ``start_nodes`` (9, 3) m places the model's bodies (default: the planner's start pose plus
    the scenario's offset); :meth:`reset` may place the robot anywhere afterwards.
    """

    def __init__(
        self,
        scenario: Scenario,
        params: TrussParams | None = None,
        options: mjcf.SimOptions = mjcf.DEFAULT_OPTIONS,
        start_nodes: FloatArray | None = None,
    ) -> None:
        self.scenario = scenario
        self.params = scenario.params() if params is None else params
        self.options = options
        p0 = default_start_nodes(scenario, self.params) if start_nodes is None else start_nodes
        self.start_nodes = np.array(p0, dtype=float).reshape(N_NODES, 3)
        self.xml = mjcf.build_mjcf(scenario, self.start_nodes, self.params, options)
        try:
            self.model = mujoco.MjModel.from_xml_string(self.xml)
        except ValueError as err:
            raise SimError(f"MuJoCo rejected the generated model: {err}") from err
        self.data = mujoco.MjData(self.model)
        m = self.model
        name = mujoco.mj_name2id
        obj = mujoco.mjtObj
        self._body_pos0 = self.start_nodes.copy()
        self._pose = _PoseMap(m, self.start_nodes)
        self._node_site = np.array(
            [name(m, obj.mjOBJ_SITE, mjcf.node_site(i)) for i in range(N_NODES)], dtype=np.int64
        )
        self._wheel_vadr = np.array(
            [m.jnt_dofadr[name(m, obj.mjOBJ_JOINT, mjcf.wheel_joint(w))] for w in range(N_WHEELS)]
        )
        self._wheel_body = np.array(
            [name(m, obj.mjOBJ_BODY, mjcf.wheel_body(w)) for w in range(N_WHEELS)], dtype=np.int64
        )
        self._wheel_axle_body = np.array(
            [m.body_parentid[b] for b in self._wheel_body], dtype=np.int64
        )
        self._member_act = np.array(
            [name(m, obj.mjOBJ_ACTUATOR, mjcf.member_actuator(e)) for e in range(N_MEMBERS)]
        )
        self._member_actadr = m.actuator_actadr[self._member_act].astype(np.int64)
        self._wheel_act = np.array(
            [name(m, obj.mjOBJ_ACTUATOR, mjcf.wheel_actuator(w)) for w in range(N_WHEELS)]
        )
        self._wheel_geom = {
            int(name(m, obj.mjOBJ_GEOM, mjcf.wheel_geom(w))): w for w in range(N_WHEELS)
        }
        self._hub_geom = {
            int(name(m, obj.mjOBJ_GEOM, mjcf.hub_geom(i))): NODE_NAMES[i]
            for i in range(N_NODES)
            if i not in WHEEL_NODES
        }
        self._member_geom = {
            int(name(m, obj.mjOBJ_GEOM, g)): MEMBER_NAMES[e]
            for e in mjcf.COLLIDING_MEMBERS
            for g in mjcf.member_geoms(e)
        }
        # robot geoms whose penetration of the world is measured from the solver's contacts
        self._body_geom = np.zeros(m.ngeom, dtype=bool)
        self._body_geom[list(self._hub_geom) + list(self._member_geom)] = True
        self._ground = int(name(m, obj.mjOBJ_GEOM, mjcf.GROUND_GEOM))
        self._gravity = np.array(m.opt.gravity)
        self._dt = float(m.opt.timestep)
        self._rate_max = self.params.member_rate_max
        self._wheel_max = self.params.wheel_speed_max
        self._fmax = self.params.member_force_max
        self._hold = options.hold_force_ratio * self._fmax
        self._kp = options.member_kp
        self._f6 = np.zeros(6)
        wall_id = int(name(m, obj.mjOBJ_GEOM, mjcf.WALL_GEOM))
        top_id = int(name(m, obj.mjOBJ_GEOM, mjcf.TOP_GEOM))
        self._ground_z = float(m.geom_pos[self._ground][2])
        self._boxes = tuple(
            (np.array(m.geom_pos[g]), np.array(m.geom_size[g]), g == top_id)
            for g in (wall_id, top_id)
        )
        self._stall_time = np.zeros(N_MEMBERS)
        self._hold_time = np.zeros(N_MEMBERS)
        self._stalled = np.zeros(N_MEMBERS, dtype=bool)
        # per-step work: the member actuators as a slice when their ids are contiguous (views
        # into MjData instead of fancy-index copies) and a geom -> wheel lookup for the
        # contact-force loop
        ids = self._member_act
        self._ma: slice | np.ndarray = ids
        if np.array_equal(ids, np.arange(ids[0], ids[0] + N_MEMBERS)):
            self._ma = slice(int(ids[0]), int(ids[0]) + N_MEMBERS)
        self._geom_wheel = np.full(m.ngeom, -1, dtype=np.int64)
        for g, w in self._wheel_geom.items():
            self._geom_wheel[g] = w
        self._bad_commands = 0
        self._max_pen = 0.0
        self._max_contact_pen = 0.0
        self._slip = np.zeros(N_WHEELS)
        self._vel6 = np.zeros(6)
        self._warn0 = 0
        self.reset(settle_s=0.0)

    # --- placement ------------------------------------------------------------------------

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return float(self.data.time)

    def place(self, nodes: FloatArray, *, keep_time: bool = True) -> None:
        """Put the nodes at ``nodes`` (9, 3) m at rest, members held at the resulting lengths."""
        p = np.asarray(nodes, dtype=float)
        if p.shape != (N_NODES, 3) or not np.all(np.isfinite(p)):
            raise SimError(f"nodes must be a finite (9, 3) array, got shape {p.shape}")
        lengths = np.linalg.norm(p[_I] - p[_J], axis=1)
        lo, hi = self.params.length_min, self.params.length_max
        bad = np.flatnonzero((lengths < lo - 1e-6) | (lengths > hi + 1e-6))
        if bad.size:
            k = int(bad[0])
            raise SimError(
                f"start pose puts member {k} at {lengths[k]:.4f} m, outside its stroke "
                f"[{lo:.4f}, {hi:.4f}] m"
            )
        t = self.time if keep_time else 0.0
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.time = t
        self._pose.set_qpos(d.qpos, p)
        mujoco.mj_forward(m, d)
        d.act[self._member_actadr] = np.clip(
            d.ten_length, lo + self.options.end_stop_margin, hi - self.options.end_stop_margin
        )
        d.ctrl[:] = 0.0
        mujoco.mj_forward(m, d)
        self._warn0 = self._warnings()
        self._stalled[:] = False

    def settle(self, duration: float = 1.0, gravity_ramp_s: float = 0.3) -> None:
        """Hold every member, brake every wheel, ramp gravity in, and let the truss come to rest."""
        n = int(round(duration / self._dt))
        ramp = max(gravity_ramp_s, 0.0)
        self.data.ctrl[:] = 0.0
        try:
            t0 = self.time
            for _ in range(0, n, 10):
                frac = 1.0 if ramp <= 0 else min(1.0, (self.time - t0) / ramp)
                self.model.opt.gravity[:] = self._gravity * frac
                mujoco.mj_step(self.model, self.data, nstep=10)
                self._check()
        finally:
            self.model.opt.gravity[:] = self._gravity

    def reset(
        self, nodes: FloatArray | None = None, settle_s: float = 1.0, *, keep_time: bool = True
    ) -> TrussStateSample:
        """Place the robot at ``nodes`` (default: the start pose given at construction), settle
        it for ``settle_s`` and return its state.  Time keeps running unless ``keep_time`` is
        False (so /clock stays monotonic across resets)."""
        self.place(self.start_nodes if nodes is None else nodes, keep_time=keep_time)
        self._stall_time[:] = 0.0
        self._hold_time[:] = 0.0
        self._bad_commands = 0
        self._max_pen = 0.0
        self._max_contact_pen = 0.0
        self._slip[:] = 0.0
        if settle_s > 0.0:
            self.settle(settle_s)
        return self.state()

    def reset_to_plan(self, plan: StepPlan, settle_s: float = 1.0) -> TrussStateSample:
        """Place the robot at the plan's start pose (its nominal, at the wall) plus the
        scenario's start offset, and settle it."""
        if abs(plan.step_distance - self.scenario.wall_x) > 1e-6:
            raise SimError(
                f"plan step_distance {plan.step_distance} m does not match the sim's wall_x "
                f"{self.scenario.wall_x} m: rebuild the sim for the plan"
            )
        return self.reset(plan_start_nodes(plan, self.scenario), settle_s)

    # --- stepping -------------------------------------------------------------------------

    def clamp_command(self, cmd: ActuatorCommandSample) -> tuple[FloatArray, FloatArray]:
        """Member rates (21,) m/s and wheel speeds (4,) rad/s actually applied for ``cmd``:
        non-finite -> 0, clamped to the rated limits; ``stop`` -> all zero."""
        rates = np.asarray(cmd.member_rates, dtype=float).reshape(-1)
        wheels = np.asarray(cmd.wheel_speeds, dtype=float).reshape(-1)
        if rates.shape != (N_MEMBERS,) or wheels.shape != (N_WHEELS,):
            raise SimError(
                f"command needs 21 member rates and 4 wheel speeds, got {rates.shape} and "
                f"{wheels.shape}"
            )
        if cmd.stop:
            return np.zeros(N_MEMBERS), np.zeros(N_WHEELS)
        bad = ~np.isfinite(rates)
        badw = ~np.isfinite(wheels)
        self._bad_commands += int(bad.sum() + badw.sum())
        rates = np.where(bad, 0.0, np.clip(rates, -self._rate_max, self._rate_max))
        wheels = np.where(badw, 0.0, np.clip(wheels, -self._wheel_max, self._wheel_max))
        return rates, wheels

    def step(self, cmd: ActuatorCommandSample, duration: float) -> None:
        """Apply ``cmd`` for ``duration`` seconds (rounded to whole physics steps)."""
        if not (math.isfinite(duration) and duration >= 0.0):
            raise SimError(f"step duration must be finite and >= 0, got {duration!r}")
        rates, wheels = self.clamp_command(cmd)
        n = int(round(duration / self._dt))
        m, d = self.model, self.data
        d.ctrl[self._wheel_act] = wheels
        sub = self.options.substep
        dt_sub = sub * self._dt
        lead = self._kp * np.abs(rates) * dt_sub  # force the target adds over one substep
        fmax, hold = self._fmax, self._hold - 1e-9
        ma = self._ma
        moving = rates != 0.0
        done = 0
        while done < n:
            k = min(sub, n - done)
            f = d.actuator_force[ma]  # compression +
            if moving.any():
                stalled = (rates * f > 0.0) & (np.abs(f) + lead >= fmax)
                d.ctrl[ma] = np.where(stalled, 0.0, rates)
            else:  # nothing moves: nothing can stall (rates * f > 0 is false everywhere)
                stalled = np.zeros(N_MEMBERS, dtype=bool)
                d.ctrl[ma] = rates
            self._stalled = stalled
            mujoco.mj_step(m, d, nstep=k)
            kdt = k * self._dt
            self._accumulate_slip(kdt)
            if stalled.any():
                self._stall_time += stalled * kdt
            held = np.abs(d.actuator_force[ma]) >= hold
            if held.any():
                self._hold_time += held * kdt
            done += k
        self._check()
        self._track_contact_penetration()

    def _accumulate_slip(self, dt: float) -> None:
        """Add each wheel's sideways slip over ``dt``: the speed of the wheel's material point at
        each of its contacts along the axle direction projected into the contact plane."""
        m, d = self.model, self.data
        ncon = d.ncon
        if not ncon:
            return
        con = d.contact
        g1 = self._geom_wheel[con.geom1[:ncon]]
        g2 = self._geom_wheel[con.geom2[:ncon]]
        wheel = np.where(g1 >= 0, g1, g2)
        idx = np.flatnonzero(wheel >= 0)
        if idx.size == 0:
            return
        xmat, xpos, v6, pos_all, frame = d.xmat, d.xpos, self._vel6, con.pos, con.frame
        seen = -1
        wx = wy = wz = vx = vy = vz = cx = cy = cz = 0.0
        for i in idx.tolist():
            w = int(wheel[i])
            b = int(self._wheel_body[w])
            if w != seen:
                mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, b, v6, 0)
                wx, wy, wz, vx, vy, vz = v6.tolist()
                cx, cy, cz = xpos[b].tolist()
                seen = w
            px, py, pz = pos_all[i].tolist()
            rx, ry, rz = px - cx, py - cy, pz - cz
            ux = vx + wy * rz - wz * ry  # v + omega x r: the wheel's material point
            uy = vy + wz * rx - wx * rz
            uz = vz + wx * ry - wy * rx
            nx, ny, nz = frame[i, :3].tolist()
            mat = xmat[self._wheel_axle_body[w]]
            ax, ay, az = float(mat[0]), float(mat[3]), float(mat[6])  # axle direction (column x)
            an = ax * nx + ay * ny + az * nz
            tx, ty, tz = ax - an * nx, ay - an * ny, az - an * nz  # axle in the contact plane
            tn = math.sqrt(tx * tx + ty * ty + tz * tz)
            if tn > 1e-6:
                self._slip[w] += abs(ux * tx + uy * ty + uz * tz) / tn * dt

    def _track_contact_penetration(self) -> None:
        """Deepest penetration of a hub or member capsule into the world, from the contacts."""
        d = self.data
        ncon = d.ncon
        if not ncon:
            return
        con = d.contact
        mask = self._body_geom[con.geom1[:ncon]] | self._body_geom[con.geom2[:ncon]]
        if mask.any():
            pen = float(-con.dist[:ncon][mask].min())
            if pen > self._max_contact_pen:
                self._max_contact_pen = pen

    def _warnings(self) -> int:
        w = self.data.warning
        return (
            int(w[mujoco.mjtWarning.mjWARN_BADQACC].number)
            + int(w[mujoco.mjtWarning.mjWARN_BADQPOS].number)
            + int(w[mujoco.mjtWarning.mjWARN_BADQVEL].number)
        )

    def _check(self) -> None:
        d = self.data
        if self._warnings() > self._warn0:
            raise SimInstabilityError(
                f"MuJoCo reported a bad acceleration/position/velocity near t={d.time:.3f} s "
                "(the data was reset by MuJoCo): the run is invalid"
            )
        if not (
            np.all(np.isfinite(d.qpos))
            and np.all(np.isfinite(d.qvel))
            and np.all(np.isfinite(d.act))
        ):
            raise SimInstabilityError(f"non-finite simulator state at t={d.time:.3f} s")

    # --- state ----------------------------------------------------------------------------

    def node_positions(self) -> FloatArray:
        """Node centres (9, 3) [m] (exact: forward kinematics of the current qpos)."""
        mujoco.mj_kinematics(self.model, self.data)
        return np.array(self.data.site_xpos[self._node_site])

    def axle_directions(self) -> FloatArray:
        """Unit axle directions (4, 3) of the wheels (FL->FR front, RL->RR rear)."""
        mujoco.mj_kinematics(self.model, self.data)
        return np.array(self.data.xmat[self._wheel_axle_body].reshape(N_WHEELS, 3, 3)[:, :, 0])

    def set_pose_qpos(self, qpos: FloatArray, nodes: FloatArray) -> None:
        """Write the joint positions that put the nodes at ``nodes`` (9, 3) m into ``qpos``
        (wheel angles untouched)."""
        self._pose.set_qpos(qpos, np.asarray(nodes, dtype=float))

    def state(self) -> TrussStateSample:
        """The noise-free truss state now."""
        m, d = self.model, self.data
        mujoco.mj_forward(m, d)  # consistent forces and contacts at the current qpos
        p = np.array(d.site_xpos[self._node_site])
        lengths = np.linalg.norm(p[_I] - p[_J], axis=1)
        rates = np.array(d.ten_velocity)
        forces = -np.array(d.actuator_force[self._ma])  # tension +
        normal = np.zeros(N_WHEELS)
        ncon = d.ncon
        if ncon:
            con = d.contact
            g1 = self._geom_wheel[con.geom1[:ncon]]
            g2 = self._geom_wheel[con.geom2[:ncon]]
            wheel = np.where(g1 >= 0, g1, g2)  # the wheel of each contact, -1 for none
            for i in np.flatnonzero(wheel >= 0).tolist():
                mujoco.mj_contactForce(m, d, i, self._f6)
                normal[wheel[i]] += self._f6[0]
        contact, surface = self._wheel_surfaces(p)
        phase = classify_phase(tuple(Surface(int(s)) for s in surface))
        return TrussStateSample(
            stamp=float(d.time),
            nodes=p,
            lengths=lengths,
            rates=rates,
            forces=forces,
            wheel_speeds=np.array(d.qvel[self._wheel_vadr]),
            wheel_contact=contact,
            wheel_surface=surface,
            wheel_normal_forces=normal,
            axle_loads=np.array([normal[0] + normal[1], normal[2] + normal[3]]),
            phase=PHASE_UNKNOWN if phase is None else int(phase),
            # every group from the simulator, exact; the pose is base_link of the published
            # nodes (None: derived where it is written); no tangential contact forces
            source_shape=SOURCE_SIMULATED,
            source_pose=SOURCE_SIMULATED,
            source_contacts=SOURCE_SIMULATED,
            source_loads=SOURCE_SIMULATED,
            source_tangential=SOURCE_NONE,
            pose_valid=True,
            loads_valid=True,
            wheel_valid=np.ones(N_WHEELS, dtype=bool),
        )

    def _wheel_surfaces(self, nodes: FloatArray) -> tuple[np.ndarray, np.ndarray]:
        """Contact flag (4,) and Surface code (4,) of each wheel, from its distance to each world
        geom (ground plane, wall block, top slab, as compiled in the model): a wheel within
        ``contact_tolerance`` of a geom touches it.  Touching the top slab is TOP when the
        nearest point is on its upper face, WALL on its front face.  Several: TOP > WALL >
        GROUND."""
        c = nodes[list(WHEEL_NODES)]  # (4, 3) wheel centres
        r = self.params.wheel_radius
        tol = self.options.contact_tolerance
        surface = np.zeros(N_WHEELS, dtype=np.uint8)
        on_ground = c[:, 2] - self._ground_z - r <= tol
        surface[on_ground] = int(Surface.GROUND)
        for centre, half, is_top in self._boxes:
            near = np.clip(c, centre - half, centre + half)
            gap = np.linalg.norm(c - near, axis=1) - r  # centre inside: -r (deep contact)
            out = c - near
            for w in np.flatnonzero(gap <= tol):
                vertical = abs(out[w, 2]) >= abs(out[w, 0])
                s = Surface.TOP if (is_top and vertical) else Surface.WALL
                if _PRIORITY[s] > _PRIORITY[Surface(int(surface[w]))]:
                    surface[w] = int(s)
        return surface > 0, surface

    def diagnostics(self) -> SimDiagnostics:
        d = self.data
        hubs = []
        for i in range(d.ncon):
            c = d.contact[i]
            for g in (int(c.geom1), int(c.geom2)):
                if g in self._hub_geom:
                    hubs.append(self._hub_geom[g])
        pen = member_step_penetration(
            self.node_positions(),
            self.scenario.height,
            self.scenario.wall_x,
            exclude=mjcf.COLLIDING_MEMBERS,
        )
        self._max_pen = max(self._max_pen, pen)
        return SimDiagnostics(
            time=self.time,
            targets=np.array(d.act[self._member_actadr]),
            stalled=self._stalled.copy(),
            stall_time_s=self._stall_time.copy(),
            hold_saturated_time_s=self._hold_time.copy(),
            member_step_penetration_m=pen,
            max_member_step_penetration_m=self._max_pen,
            hub_contacts=tuple(sorted(set(hubs))),
            bad_commands=self._bad_commands,
            wheel_slip_m=self._slip.copy(),
            max_contact_penetration_m=self._max_contact_pen,
        )


def diagnostics_vector(d: SimDiagnostics, extra_bad_commands: int = 0) -> list[float]:
    """The ``/sim/diagnostics`` row (50 values): [time s, stall time (21) s, time at the holding
    limit (21) s, deepest geometric penetration of a member without collision geometry m, bad
    command entries, sideways slip per wheel FL FR RL RR (4) m, deepest hub / member-capsule
    contact penetration m] (layout read by geotruss_recording.execution)."""
    return [
        d.time,
        *d.stall_time_s.tolist(),
        *d.hold_saturated_time_s.tolist(),
        d.max_member_step_penetration_m,
        float(d.bad_commands + extra_bad_commands),
        *d.wheel_slip_m.tolist(),
        d.max_contact_penetration_m,
    ]


def member_step_penetration(
    nodes: FloatArray,
    height: float,
    wall_x: float,
    samples: int = 41,
    radius: float = 0.5 * ACTUATOR_OUTER_DIAMETER,
    exclude: tuple[int, ...] = (),
) -> float:
    """Deepest point of any member's surface (a cylinder of ``radius`` about the pin-to-pin
    axis) inside the step block or below the ground [m] (0: clear), members in ``exclude`` left
    out (those that collide in the sim).  The step is the quarter-space x > wall_x, z < height.

    Members without collision geometry pass through the step in the sim; this measures how far
    such a bar would have cut into it.
    """
    p = np.asarray(nodes, dtype=float).reshape(N_NODES, 3)
    keep = np.array([e for e in range(N_MEMBERS) if e not in set(exclude)], dtype=np.int64)
    if keep.size == 0:
        return 0.0
    s = np.linspace(0.0, 1.0, samples)[None, :, None]
    pts = p[_I[keep]][:, None, :] * (1.0 - s) + p[_J[keep]][:, None, :] * s  # (k, samples, 3)
    x, z = pts[..., 0], pts[..., 2]
    # signed distance of an axis point to the step quarter-space (negative inside)
    dx, dz = wall_x - x, z - height
    outside = np.hypot(np.maximum(dx, 0.0), np.maximum(dz, 0.0))
    inside = np.minimum(np.maximum(dx, dz), 0.0)
    sd_step = outside + inside
    depth_step = np.maximum(radius - sd_step, 0.0)
    depth_ground = np.maximum(radius - z, 0.0)
    return float(max(depth_step.max(), depth_ground.max()))


def add_noise(sample: TrussStateSample, noise: Noise, rng: np.random.Generator) -> TrussStateSample:
    """The sample with the scenario's Gaussian measurement noise added (contacts unchanged)."""
    if not noise.enabled:
        return sample

    def n(a: FloatArray, sd: float) -> FloatArray:
        a = np.asarray(a, dtype=float)
        return a + rng.normal(0.0, sd, a.shape) if sd > 0.0 else a.copy()

    normals = n(sample.wheel_normal_forces, noise.normal_force_n)
    return replace(
        sample,
        nodes=n(sample.nodes, noise.node_position_m),
        lengths=n(sample.lengths, noise.length_m),
        rates=n(sample.rates, noise.rate_mps),
        forces=n(sample.forces, noise.force_n),
        wheel_speeds=n(sample.wheel_speeds, noise.wheel_speed_rps),
        wheel_normal_forces=normals,
        axle_loads=np.array([normals[0] + normals[1], normals[2] + normals[3]]),
    )
