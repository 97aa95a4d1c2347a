"""Test fixtures built from the truss model: a synthetic flat-ground plan and a kinematic robot.

Used by ``tests/control`` and as the benchmark's fallback when the planner cannot produce a
plan.  Nothing here is used by the controller itself.

- :func:`synthetic_plan`: five phases whose knots are closed configurations reached from the
  nominal morphology by *compatible* motions with all four wheels on the ground (member changes
  projected onto the null space of the compatibility conditions C, plus wheel rolling), so the
  whole plan is feasible for the flat-ground support model; the restoration phase returns to the
  nominal lengths.
- :class:`KinematicTruss`: integrates a command with the controller's own contact model:
  l <- clip(l + dt ldot), q <- FK(l, guess q + dt K_sigma u).  Wheel surfaces are fixed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from geotruss_core.step_plan import (
    PHASE_ORDER,
    Configuration,
    PhasePlan,
    StepPlan,
    TrussStateSample,
)
from geotruss_core.truss.contact import PHASE_SURFACES, ContactPhase, Surface, classify_phase
from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    N_MEMBERS,
    N_WHEELS,
    WHEEL_NODES,
    FloatArray,
    TrussParams,
    nominal_nodes,
)
from geotruss_core.truss.kinematics import forward_kinematics, member_lengths, place_on_ground
from geotruss_core.truss.tasks import input_map

GROUND4 = PHASE_SURFACES[ContactPhase.GROUND]


def compatible_input(
    nodes: FloatArray,
    u_des: FloatArray,
    surfaces: tuple[Surface, ...] = GROUND4,
    params: TrussParams = DEFAULT_PARAMS,
) -> FloatArray:
    """Orthogonal projection of u_des (25,) onto {u : C_sigma(q) u = 0}."""
    c = input_map(nodes, surfaces, params).C
    if c.shape[0] == 0:
        return np.asarray(u_des, dtype=float).copy()
    _, s, vt = np.linalg.svd(c)
    r = int(np.sum(s > 1e-9 * s[0]))
    n = vt[r:].T
    return n @ (n.T @ u_des)


def integrate_compatible(
    nodes: FloatArray,
    lengths: FloatArray,
    u: FloatArray,
    duration: float,
    steps: int,
    surfaces: tuple[Surface, ...] = GROUND4,
    params: TrussParams = DEFAULT_PARAMS,
) -> tuple[FloatArray, FloatArray]:
    """Move for ``duration`` s with the compatible part of ``u`` (re-projected each step)."""
    q = np.asarray(nodes, dtype=float).copy()
    ln = np.asarray(lengths, dtype=float).copy()
    h = duration / steps
    for _ in range(steps):
        uc = compatible_input(q, u, surfaces, params)
        k = input_map(q, surfaces, params).K
        ln = ln + h * uc[:N_MEMBERS]
        guess = q + h * (k @ uc).reshape(9, 3)
        q = forward_kinematics(ln, guess, params=params, check_stroke=False).nodes
    q = place_on_ground(q, WHEEL_NODES, params.wheel_radius)
    return q, member_lengths(q)


def planner_knot_counts() -> tuple[int, ...]:
    """Knots per phase of the planner's semantic sequence (what StepPlan messages carry)."""
    from geotruss_core.truss.outcomes import knot_surfaces_of_phase

    return tuple(len(knot_surfaces_of_phase(p)) for p in range(len(PHASE_ORDER)))


def synthetic_plan(
    seed: int = 0,
    scale: float = 0.012,
    drive: float = 0.03,
    params: TrussParams = DEFAULT_PARAMS,
    knots_per_phase: tuple[int, ...] = (2, 2, 2, 2, 2),
    planner_surfaces: bool = False,
) -> StepPlan:
    """A feasible five-phase flat-ground plan, primitives from the phase endpoints.

    Each of P1-P4 applies a random compatible member change of about ``scale`` m (inf-norm) and
    rolls forward by ``drive`` m, spread over its knots; the restoration returns to the nominal
    lengths.  ``knots_per_phase`` sets the knot counts; ``planner_surfaces`` labels the knots with
    the planner's semantic support sequence (:func:`geotruss_core.truss.outcomes.
    knot_surfaces_of_phase`, the knot counts must then be the planner's) instead of all-ground:
    what a plan that went through a StepPlan message looks like to the controller.
    """
    rng = np.random.default_rng(seed)
    q0 = nominal_nodes(params)
    l0 = member_lengths(q0)
    q, ln = q0.copy(), l0.copy()
    phases = []
    endpoints = [l0]
    r = params.wheel_radius
    for p, name in enumerate(PHASE_ORDER):
        knots = []
        nk = knots_per_phase[p]
        for i in range(nk):
            if p < 4:
                shape = np.zeros(N_MEMBERS + N_WHEELS)
                shape[:N_MEMBERS] = rng.normal(size=N_MEMBERS)
                shape = compatible_input(q, shape, params=params)
                shape *= scale / nk / max(float(np.max(np.abs(shape[:N_MEMBERS]))), 1e-12)
                roll = np.zeros(N_MEMBERS + N_WHEELS)
                roll[N_MEMBERS:] = drive / nk / r  # rad over the 1 s knot segment
                uc = shape + compatible_input(q, roll, params=params)
            else:  # restoration: back to the nominal lengths in equal parts
                u = np.zeros(N_MEMBERS + N_WHEELS)
                u[:N_MEMBERS] = (l0 - ln) / (nk - i)
                uc = compatible_input(q, u, params=params)
            q, ln = integrate_compatible(q, ln, uc, 1.0, 10, params=params)
            knots.append(Configuration(q.copy(), ln.copy()))
        endpoints.append(ln.copy())
        if planner_surfaces:
            from geotruss_core.truss.outcomes import knot_surfaces_of_phase

            surf = knot_surfaces_of_phase(p)
            if len(surf) != nk:
                raise ValueError(f"phase {name}: the planner has {len(surf)} knots, not {nk}")
        else:
            g = int(Surface.GROUND)
            surf = tuple((g, g, g, g) for _ in knots)
        phases.append(
            PhasePlan(
                name=name,
                contact_phase=int(ContactPhase.GROUND),
                method="source",
                reason="",
                endpoint=knots[-1],
                knots=tuple(knots),
                knot_progress=np.arange(1, nk + 1, dtype=float) / nk,
                knot_surfaces=surf,
            )
        )
    b = np.column_stack([endpoints[k + 1] - endpoints[k] for k in range(4)])
    return StepPlan(
        source_height=0.10,
        target_height=0.10,
        step_distance=5.0,
        member_force_limit=54.0,
        friction=0.8,
        nominal=Configuration(q0, l0),
        phases=tuple(phases),
        primitives=b,
    )


@dataclass
class KinematicTruss:
    """Kinematic robot: member lengths integrate the commanded rates, the body follows K u."""

    nodes: FloatArray
    lengths: FloatArray
    surfaces: tuple[Surface, ...] = GROUND4
    params: TrussParams = DEFAULT_PARAMS
    t: float = 0.0

    def step(self, u: FloatArray, dt: float) -> None:
        u = np.asarray(u, dtype=float)
        k = input_map(self.nodes, self.surfaces, self.params).K
        ln = np.clip(
            self.lengths + dt * u[:N_MEMBERS], self.params.length_min, self.params.length_max
        )
        guess = self.nodes + dt * (k @ u).reshape(9, 3)
        self.nodes = forward_kinematics(ln, guess, params=self.params, check_stroke=False).nodes
        self.lengths = member_lengths(self.nodes)
        self.t += dt

    def state(self, noise: float = 0.0, rng: np.random.Generator | None = None) -> TrussStateSample:
        nodes, lengths = self.nodes.copy(), self.lengths.copy()
        if noise > 0.0:
            g = rng or np.random.default_rng()
            nodes = nodes + g.normal(scale=noise, size=nodes.shape)
            lengths = lengths + g.normal(scale=noise, size=lengths.shape)
        surf = np.array([int(s) for s in self.surfaces], dtype=np.uint8)
        ph = classify_phase(self.surfaces)
        return TrussStateSample(
            stamp=self.t,
            nodes=nodes,
            lengths=lengths,
            wheel_contact=surf != 0,
            wheel_surface=surf,
            phase=255 if ph is None else int(ph),
        )


class KinematicStepTruss:
    """Kinematic robot at a step with unilateral wheel contacts (benchmark traversals, tests).

    Per step: the supports S are the wheels in contact, except a wheel the controller no longer
    counts as a support (``release[w]`` NONE) whose motion without it separates it from its
    surface faster than ``release_speed``; the body follows qdot = K_S u; the lengths follow the
    commanded rates (clipped to the stroke); a Gauss-Newton pass re-closes the truss and keeps
    the support wheels on their surfaces; a free wheel that reaches a surface (rim gap <= 0)
    becomes a contact.  No collision with the step corner or the wall is modelled: use the
    MuJoCo sim for closed-loop results.
    """

    def __init__(
        self,
        nodes: FloatArray,
        step_height: float,
        wall_x: float,
        params: TrussParams = DEFAULT_PARAMS,
        contact_tol: float = 1e-3,
        release_speed: float = 1e-4,
    ) -> None:
        from geotruss_core.truss.contact import Step

        self.params = params
        self.step = Step(step_height, wall_x)
        self.nodes = np.asarray(nodes, dtype=float).copy()
        self.lengths = member_lengths(self.nodes)
        self.t = 0.0
        self.contact_tol = contact_tol
        self.release_speed = release_speed
        self.surfaces: list[Surface] = [self._touching(w) for w in range(N_WHEELS)]

    def _gap(self, w: int, s: Surface, nodes: FloatArray | None = None) -> float:
        from geotruss_core.truss.contact import wheel_surface_gap

        return wheel_surface_gap(
            self.nodes if nodes is None else nodes, w, s, self.step, self.params
        )

    def _touching(self, w: int, nodes: FloatArray | None = None) -> Surface:
        p = (self.nodes if nodes is None else nodes)[WHEEL_NODES[w]]
        s = Surface.TOP if p[0] > self.step.wall_x else Surface.GROUND
        return s if self._gap(w, s, nodes) <= self.contact_tol else Surface.NONE

    def _supports(self, u: FloatArray, release: tuple[Surface, ...] | None) -> tuple[Surface, ...]:
        from geotruss_core.truss.contact import surface_normal

        sup = list(self.surfaces)
        if release is None:
            return tuple(sup)
        for w in range(N_WHEELS):
            if sup[w] == Surface.NONE or release[w] != Surface.NONE:
                continue
            trial = list(sup)
            trial[w] = Surface.NONE
            k = input_map(self.nodes, tuple(trial), self.params).K
            v = (k @ u)[3 * WHEEL_NODES[w] : 3 * WHEEL_NODES[w] + 3]
            if float(surface_normal(sup[w]) @ v) > self.release_speed:
                sup[w] = Surface.NONE
        return tuple(sup)

    def step_command(
        self, u: FloatArray, dt: float, release: tuple[Surface, ...] | None = None
    ) -> None:
        from geotruss_core.truss.contact import surface_normal
        from geotruss_core.truss.kinematics import closure_jacobian, closure_residual

        u = np.asarray(u, dtype=float)
        sup = self._supports(u, release)
        k = input_map(self.nodes, sup, self.params).K
        ln = np.clip(
            self.lengths + dt * u[:N_MEMBERS], self.params.length_min, self.params.length_max
        )
        q = (self.nodes + dt * (k @ u).reshape(9, 3)).reshape(-1)
        active = [w for w in range(N_WHEELS) if sup[w] != Surface.NONE]
        for _ in range(8):
            g = closure_residual(q, ln) / ln
            jac = closure_jacobian(q) / ln[:, None]
            rows_r, rows_j = [g], [jac]
            for w in active:
                n = surface_normal(sup[w])
                jr = np.zeros((1, 27))
                jr[0, 3 * WHEEL_NODES[w] : 3 * WHEEL_NODES[w] + 3] = n
                rows_r.append(np.array([self._gap(w, sup[w], q.reshape(9, 3))]))
                rows_j.append(0.3 * jr)
                rows_r[-1] = 0.3 * rows_r[-1]
            r = np.concatenate(rows_r)
            if float(np.max(np.abs(r))) < 1e-12:
                break
            step, *_ = np.linalg.lstsq(np.vstack(rows_j), -r, rcond=None)
            q = q + step
        self.nodes = q.reshape(9, 3)
        self.lengths = member_lengths(self.nodes)
        self.surfaces = [
            sup[w] if sup[w] != Surface.NONE else self._touching(w) for w in range(N_WHEELS)
        ]
        self.t += dt

    def state(self) -> TrussStateSample:
        surf = np.array([int(s) for s in self.surfaces], dtype=np.uint8)
        ph = classify_phase(tuple(self.surfaces))
        return TrussStateSample(
            stamp=self.t,
            nodes=self.nodes.copy(),
            lengths=self.lengths.copy(),
            wheel_contact=surf != 0,
            wheel_surface=surf,
            phase=255 if ph is None else int(ph),
        )
