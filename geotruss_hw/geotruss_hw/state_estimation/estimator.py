"""The state estimator: one bus sample in, one StateEstimate out (ROS-free, deterministic).

Per sample, as named steps:
1. shape: forward kinematics of the 21 lengths, in base_link (:mod:`.shape`);
2. loads: member forces (low-pass filtered) -> wheel forces and gravity in base_link, with a
   chi^2 consistency test (:mod:`.loads`);
3. stance pose: anchors of the wheels that were in contact, advanced by their wheel-angle
   increments, with their surfaces and the gravity direction -> odom pose (:mod:`.pose`);
4. contacts: hysteresis flags on the normal force in odom; a wheel that touches down gets its
   surface from geometry and force direction (:mod:`.contacts`);
5. final pose with every contacting wheel; wheel forces projected onto their friction cones
   (a contact is reported on the highest-priority surface it touches: top > wall > ground);
   in a four-wheel support the three others place each wheel: more than ``lift_gap`` off its
   surface is lifted, on it is a contact (also when lightly loaded);
6. odometry drift added to the x, y, yaw covariance; anchors kept for the next sample.

What is observable (docs/STATE_ESTIMATION.md): z, roll and pitch from three or more wheels on
known surfaces (every support of the plan) and, more coarsely, from gravity in the member
forces; x, y, yaw only by wheel odometry (they drift; the covariance grows with distance rolled)
except that a wheel on the wall fixes x.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from geotruss_core.truss.contact import Surface, surface_normal
from geotruss_core.truss.geometry import (
    MEMBERS,
    N_WHEELS,
    WHEEL_AXLE_MEMBER,
    WHEEL_NODES,
    FloatArray,
)
from geotruss_core.truss.kinematics import member_lengths

from .contacts import choose_surface, contact_flag, contact_phase, reported_surface
from .loads import estimate_loads, fit_cone, surface_tangents
from .pose import PoseProblem, PoseSolution, rpy_of, solve_pose, surface_gap
from .shape import base_pose, shape_from_lengths, to_base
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

CONE_GATE = 3.0  # Mahalanobis distance beyond which a wheel force does not fit its cone


def _wrap(a: FloatArray) -> FloatArray:
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


class StateEstimator:
    """Stateful estimator; :meth:`update` once per control period, in time order.

    Holds the previous shape (forward-kinematics guess), the filtered forces, the pose, the
    contact flags and surfaces, the stance anchors and the accumulated odometry variance.
    """

    def __init__(self, config: EstimatorConfig) -> None:
        self.config = config
        self._body = to_base(config.initial_nodes)
        pos, rot = base_pose(config.initial_nodes)
        self._position = pos
        self._rotation = rot
        self._forces: FloatArray | None = None
        self._lengths: FloatArray | None = member_lengths(config.initial_nodes)
        self._angles: FloatArray | None = None
        self._stamp: float | None = None
        self._contact = np.zeros(N_WHEELS, dtype=bool)
        self._surface = np.zeros(N_WHEELS, dtype=np.uint8)
        self._anchors: dict[int, FloatArray] = {}
        self._drift = np.zeros(3)  # variances of x [m^2], y [m^2], yaw [rad^2]
        self._first = True

    # -- steps -----------------------------------------------------------------------------

    def _filtered_forces(self, m: BusMeasurement) -> FloatArray:
        a = self.config.force_filter
        if self._forces is None:
            self._forces = m.forces.copy()
        else:
            self._forces = np.where(m.force_ok, (1 - a) * self._forces + a * m.forces, self._forces)
        return self._forces

    def _force_sigma(self) -> float:
        """1-sigma error of a filtered force: the white part shrinks with the EMA, the bias
        part (the larger one) does not; the config's sigma is taken as all bias (cautious)."""
        return self.config.force_sigma

    def _axle(self, rot: FloatArray, body: FloatArray, wheel: int) -> FloatArray:
        i, j = MEMBERS[WHEEL_AXLE_MEMBER[wheel]]
        a = rot @ (body[i] - body[j])
        return a / np.linalg.norm(a)

    def _advance_anchors(
        self, body_prev: FloatArray, angles: FloatArray
    ) -> tuple[dict[int, FloatArray], float]:
        """Stance anchors moved by r * dphi along each wheel's rolling direction (odom)."""
        if self._angles is None:
            return dict(self._anchors), 0.0
        dphi = _wrap(angles - self._angles)
        r = self.config.params.wheel_radius
        out: dict[int, FloatArray] = {}
        rolled = []
        for w, a in self._anchors.items():
            n = surface_normal(Surface(int(self._surface[w])))
            roll_dir, _ = surface_tangents(n, self._axle(self._rotation, body_prev, w))
            out[w] = a + r * float(dphi[w]) * roll_dir
            rolled.append(abs(r * float(dphi[w])))
        return out, float(np.mean(rolled)) if rolled else 0.0

    def _gravity_direction(self, loads: LoadEstimate) -> tuple[FloatArray | None, float]:
        g = loads.gravity_body
        if not np.all(np.isfinite(g)) or np.linalg.norm(g) < 0.3 * self.config.params.gravity:
            return None, math.inf
        norm = float(np.linalg.norm(g))
        u = g / norm
        transverse = float(np.trace(loads.gravity_covariance) - u @ loads.gravity_covariance @ u)
        return u, max(math.sqrt(max(transverse, 0.0) / 2.0) / norm, 1e-3)

    def _solve(
        self,
        body: FloatArray,
        surfaces: dict[int, Surface],
        anchors: dict[int, FloatArray],
        gravity: FloatArray | None,
        gsigma: float,
    ) -> PoseSolution:
        c = self.config
        prob = PoseProblem(
            nodes_body=body,
            surfaces=tuple(sorted(surfaces.items())),
            anchors=tuple(sorted(anchors.items())),
            gravity_body=gravity,
            gravity_sigma=gsigma,
            prior_position=self._position,
            prior_rotation=self._rotation,
            step=c.step,
            wheel_radius=c.params.wheel_radius,
            surface_sigma=c.surface_sigma,
            anchor_sigma=c.anchor_sigma,
            prior_sigma_position=c.prior_sigma_position,
            prior_sigma_angle=c.prior_sigma_angle,
        )
        return solve_pose(prob)

    # -- the update ------------------------------------------------------------------------

    def update(
        self, m: BusMeasurement, expected_surfaces: tuple[int, int, int, int] | None = None
    ) -> StateEstimate:
        """Estimate the state at ``m.stamp``; raises StateEstimationError on bad input.

        expected_surfaces: the active plan knot's surface per wheel (Surface values, 0 = the
        plan lifts it), or None.  Used only where the force is within its error of zero in a
        four-wheel support: there the geometry keeps a lightly loaded wheel in contact unless
        the plan is lifting it (see :meth:`_four_wheel_geometry`).
        """
        if expected_surfaces is not None and len(tuple(expected_surfaces)) != N_WHEELS:
            raise StateEstimationError(
                f"expected_surfaces must have 4 Surface values, got {expected_surfaces!r}"
            )
        if not isinstance(m, BusMeasurement):
            raise StateEstimationError(f"update needs a BusMeasurement, got {type(m).__name__}")
        if self._stamp is not None and m.stamp <= self._stamp:
            raise StateEstimationError(
                f"samples must be in time order: {m.stamp} s after {self._stamp} s"
            )
        c = self.config
        body_prev = self._body
        shape = shape_from_lengths(m.lengths, body_prev, c.params, self._lengths)
        body = shape.nodes_body
        forces = self._filtered_forces(m)
        loads = estimate_loads(
            body, forces, m.force_ok, self._force_sigma(), c.params, c.load_chi2_gate
        )
        gravity, gsigma = self._gravity_direction(loads)
        anchors, rolled = self._advance_anchors(body_prev, m.wheel_angles)

        stance: dict[int, Surface]
        if self._first:
            stance = {w: Surface(s) for w, s in enumerate(c.initial_surfaces) if s != Surface.NONE}
        else:
            stance = {w: Surface(int(self._surface[w])) for w in anchors}
        pose1 = self._solve(body, stance, anchors, gravity, gsigma)

        contact, surface, gaps, normals = self._contacts(body, loads, pose1, stance)
        self._four_wheel_geometry(
            body, anchors, gravity, gsigma, contact, surface, normals, expected_surfaces
        )
        on = {w: Surface(int(surface[w])) for w in range(N_WHEELS) if contact[w] and surface[w]}
        kept = {w: a for w, a in anchors.items() if w in on}
        pose = self._solve(body, on, kept, gravity, gsigma)
        wheels = self._wheel_forces(body, loads, pose, contact, surface, gaps)

        self._commit(m, body, pose, contact, surface, kept, rolled)
        wheels = self._reported(body, pose, wheels)
        return self._estimate(m, shape.closure_residual, shape.success, body, pose, loads, wheels)

    def _reported(
        self, body: FloatArray, pose: PoseSolution, wheels: WheelContactEstimate
    ) -> WheelContactEstimate:
        """The wheels with each contact on the highest-priority surface it touches
        (:func:`~.contacts.reported_surface`); the estimator keeps its own surfaces."""
        c = self.config
        out = wheels.surface.copy()
        for w in range(N_WHEELS):
            if wheels.contact[w] and out[w]:
                point = pose.rotation @ body[WHEEL_NODES[w]] + pose.position
                s = reported_surface(
                    point, Surface(int(out[w])), c.step, c.params.wheel_radius, c.touch_gap
                )
                out[w] = int(s)
        return replace(wheels, surface=out)

    def _contacts(
        self, body: FloatArray, loads: LoadEstimate, pose: PoseSolution, stance: dict[int, Surface]
    ) -> tuple[np.ndarray, np.ndarray, FloatArray, FloatArray]:
        """Force flags with hysteresis, each contact's surface and rim gap, and each wheel's
        normal force estimate [N] on its known surface (NaN where the force is unknown)."""
        c = self.config
        r = c.params.wheel_radius
        contact = np.zeros(N_WHEELS, dtype=bool)
        surface = np.zeros(N_WHEELS, dtype=np.uint8)
        gaps = np.full(N_WHEELS, np.nan)
        normals = np.full(N_WHEELS, np.nan)
        for w in range(N_WHEELS):
            f = pose.rotation @ loads.wheel_forces_body[w]
            cov = pose.rotation @ loads.wheel_covariance[w] @ pose.rotation.T
            point = pose.rotation @ body[WHEEL_NODES[w]] + pose.position
            axle = self._axle(pose.rotation, body, w)
            if not np.all(np.isfinite(f)):
                continue
            known = Surface(int(self._surface[w])) if self._contact[w] else stance.get(w)
            if known:
                normal = float(surface_normal(known) @ f)
            else:
                normal = max(float(f[2]), float(-f[0]))
            normals[w] = normal
            was = bool(self._contact[w]) or (self._first and w in stance)
            contact[w] = contact_flag(was, normal, c.contact_on, c.contact_off)
            if not contact[w]:
                continue
            if known:
                surface[w] = int(known)
                gaps[w] = surface_gap(point, known, c.step, r)
                continue
            choice = choose_surface(
                point, f, cov, axle, c.step, r, c.params.friction, c.surface_gate, c.friction_facets
            )
            surface[w] = int(choice.surface)
            gaps[w] = choice.gap
            if choice.surface == Surface.NONE:
                # far from every known surface: a contact only on strong evidence (the step's
                # edge, an obstacle), not on a force estimate within its own error
                sigma = float(np.sqrt(max(float(f @ cov @ f) / max(float(f @ f), 1e-12), 0.0)))
                contact[w] = float(np.linalg.norm(f)) > c.contact_on + 3.0 * sigma
        return contact, surface, gaps, normals

    def _four_wheel_geometry(
        self,
        body: FloatArray,
        anchors: dict[int, FloatArray],
        gravity: FloatArray | None,
        gsigma: float,
        contact: np.ndarray,
        surface: np.ndarray,
        normals: FloatArray,
        expected: tuple[int, int, int, int] | None = None,
    ) -> None:
        """In a four-wheel support the geometry, not the force, decides the flags.

        Candidates: every wheel with a known surface (in contact at the last sample, or touching
        down now).  With all four candidates, each wheel's rim is placed by the other three
        (leave-one-out pose).  One wheel off by more than ``lift_gap`` twists the support, and the
        shape alone does not say which corner is off: the wheel diagonally opposite is placed
        about as far off by the other three.  Of the wheels placed more than ``lift_gap`` off,
        the one with the smallest normal force estimate is lifted (a hovering wheel carries
        nothing, its diagonal partner carries load); the others are on their surfaces, also
        when their force estimate is small: a four-wheel support is statically indeterminate,
        and a lightly loaded wheel (a few N, within the force error) is still a contact, unless
        the plan (``expected``) lifts it: a wheel unloaded and lifted in place has the same
        geometry and only its force says it is off.  With fewer candidates the force flags
        stand.  Edits ``contact`` and ``surface`` in place.
        """
        c = self.config
        cand: dict[int, Surface] = {}
        for w in range(N_WHEELS):
            if contact[w] and surface[w]:
                cand[w] = Surface(int(surface[w]))
            elif self._contact[w] and self._surface[w]:
                if expected is not None and int(expected[w]) == int(Surface.NONE):
                    continue  # the plan lifts it and the force agrees: off
                cand[w] = Surface(int(self._surface[w]))
        if len(cand) < N_WHEELS:
            return
        gaps = {}
        for w, s in cand.items():
            others = {k: v for k, v in cand.items() if k != w}
            kept = {k: a for k, a in anchors.items() if k in others}
            pose = self._solve(body, others, kept, gravity, gsigma)
            point = pose.rotation @ body[WHEEL_NODES[w]] + pose.position
            gaps[w] = surface_gap(point, s, c.step, c.params.wheel_radius)
        off = [w for w in cand if gaps[w] > c.lift_gap]
        unknown = math.inf  # a wheel without a force estimate is the last to be taken as off
        lifted_wheel = min(
            off,
            key=lambda k: (normals[k] if np.isfinite(normals[k]) else unknown, -gaps[k]),
            default=None,
        )
        for w, s in cand.items():
            lifted = w == lifted_wheel
            contact[w] = not lifted
            surface[w] = int(Surface.NONE) if lifted else int(s)

    def _wheel_forces(
        self,
        body: FloatArray,
        loads: LoadEstimate,
        pose: PoseSolution,
        contact: np.ndarray,
        surface: np.ndarray,
        gaps: FloatArray,
    ) -> WheelContactEstimate:
        c = self.config
        r = c.params.wheel_radius
        force = np.zeros((N_WHEELS, 3))
        normal = np.zeros(N_WHEELS)
        rolling = np.zeros(N_WHEELS)
        lateral = np.zeros(N_WHEELS)
        nsig = np.full(N_WHEELS, np.nan)
        dist = np.zeros(N_WHEELS)
        valid = np.ones(N_WHEELS, dtype=bool)
        for w in range(N_WHEELS):
            f = pose.rotation @ loads.wheel_forces_body[w]
            cov = pose.rotation @ loads.wheel_covariance[w] @ pose.rotation.T
            s = Surface(int(surface[w]))
            if not np.all(np.isfinite(f)):
                valid[w] = False
                continue
            if not contact[w] or s == Surface.NONE:
                force[w] = f
                normal[w] = max(float(f[2]), float(-f[0]), 0.0)
                nsig[w] = float(np.sqrt(cov[2, 2]))
                valid[w] = not contact[w]
                continue
            axle = self._axle(pose.rotation, body, w)
            fit = fit_cone(f, cov, s, axle, c.params.friction, c.friction_facets)
            n = surface_normal(s)
            t, lat = surface_tangents(n, axle)
            force[w] = fit.force
            normal[w] = float(n @ fit.force)
            rolling[w] = float(t @ fit.force)
            lateral[w] = float(lat @ fit.force)
            nsig[w] = float(np.sqrt(n @ cov @ n))
            dist[w] = fit.distance
            point = pose.rotation @ body[WHEEL_NODES[w]] + pose.position
            gaps[w] = surface_gap(point, s, c.step, r)
            valid[w] = fit.distance < CONE_GATE and abs(gaps[w]) <= c.surface_gate
        return WheelContactEstimate(
            contact,
            surface.astype(np.uint8),
            normal,
            rolling,
            lateral,
            force,
            nsig,
            dist,
            gaps,
            valid,
        )

    def _commit(
        self,
        m: BusMeasurement,
        body: FloatArray,
        pose: PoseSolution,
        contact: np.ndarray,
        surface: np.ndarray,
        kept: dict[int, FloatArray],
        rolled: float,
    ) -> None:
        r = self.config.params.wheel_radius
        anchors: dict[int, FloatArray] = {}
        for w in range(N_WHEELS):
            if not (contact[w] and surface[w]):
                continue
            # anchored where this sample's pose puts it, on its surface: the odometry of the
            # next period is an increment from here, so the stance wheels' disagreements (slip)
            # do not accumulate as stress in the pose solve; the drift is in the covariance
            point = pose.rotation @ body[WHEEL_NODES[w]] + pose.position
            s = Surface(int(surface[w]))
            anchors[w] = point - surface_gap(point, s, self.config.step, r) * surface_normal(s)
        c = self.config
        self._drift += (
            np.array([c.slip_per_metre, c.slip_per_metre, c.yaw_slip_per_metre]) * rolled
        ) ** 2
        self._body = body
        self._position = pose.position
        self._rotation = pose.rotation
        self._contact = contact
        self._surface = surface
        self._anchors = anchors
        self._angles = m.wheel_angles.copy()
        self._lengths = m.lengths.copy()
        self._stamp = m.stamp
        self._first = False

    def _estimate(
        self,
        m: BusMeasurement,
        closure: float,
        shape_ok: bool,
        body: FloatArray,
        pose: PoseSolution,
        loads: LoadEstimate,
        wheels: WheelContactEstimate,
    ) -> StateEstimate:
        cov = pose.covariance.copy()
        cov[0, 0] += self._drift[0]
        cov[1, 1] += self._drift[1]
        cov[5, 5] += self._drift[2]
        pose_valid = bool(pose.success and shape_ok and pose.observed[2:5].all())
        pose_est = PoseEstimate(
            pose.position, pose.rotation, cov, rpy_of(pose.rotation), pose_valid, pose.observed
        )
        nodes_odom = body @ pose.rotation.T + pose.position
        normal = np.where(wheels.contact, wheels.normal, 0.0)
        axle = np.array([normal[0] + normal[1], normal[2] + normal[3]])
        phase = contact_phase(wheels.contact, wheels.surface)
        reasons = []
        if not shape_ok:
            reasons.append(f"forward kinematics: closure residual {closure:.2e} m")
        if not pose_valid:
            reasons.append("pose: z, roll or pitch not fixed by contacts and gravity")
        if not loads.consistent:
            reasons.append(
                f"member forces inconsistent: chi2/dof {loads.chi2 / max(loads.dof, 1):.1f}"
            )
        bad = [w for w in range(N_WHEELS) if not wheels.valid[w]]
        if bad:
            reasons.append(f"wheels {bad}: surface unknown or force outside its friction cone")
        if phase == PHASE_UNKNOWN:
            reasons.append("contact phase not one of the five")
        return StateEstimate(
            m.stamp,
            nodes_odom,
            body,
            closure,
            pose_est,
            loads,
            wheels,
            axle,
            phase,
            not reasons,
            "; ".join(reasons),
        )
