"""Planner core (ROS-free): Primitive (projection + recompute of failing phases) against Full,
membership of every returned configuration, primitives B, recompute policies, option checks.

The membership conditions are re-derived here from the raw solver output
(node positions and member lengths), not read back from the planner's own MembershipResult:
closure from the node distances, stroke from the length limits, rank from an SVD of the rigidity
matrix built here, contact from the wheel positions; only beta* uses the project's LP (it is the
definition of the load multiplier).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace

import numpy as np
import pytest

from geotruss_core.truss import constraints, outcomes
from geotruss_core.truss.contact import Surface
from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    MEMBERS,
    N_MEMBERS,
    N_NODES,
    WHEEL_NODES,
    FloatArray,
    TrussModelError,
)
from geotruss_core.truss.statics import load_multiplier
from geotruss_planner.planning.core import (
    PlannerError,
    PlannerOptions,
    SolvedPlan,
    crosses_outcome,
    plan_full,
    plan_source,
    project_plan,
    with_alternates,
)

SOURCE_H = 0.10
TARGET_H = 0.075
#: Paper Section 4.3: objective evaluations fall by at least 63.7% against Full.
EVALUATION_TARGET = 1.0 - 0.637
#: Heights used to tune nothing (the tuning heights are 0.075, 0.10, 0.20, 0.30).
UNTUNED_HEIGHTS = (0.06, 0.085, 0.12)
CLOSURE_TOL = 1e-6  # m
CONTACT_TOL = 1e-5  # m


# --------------------------------------------------------------------------- helpers


def independent_violations(
    nodes: FloatArray,
    lengths: FloatArray,
    surfaces: tuple[Surface, ...],
    height: float,
    opt: PlannerOptions,
) -> list[str]:
    """Conditions of M_{sigma,H} the configuration violates, computed from scratch."""
    p = DEFAULT_PARAMS
    q = np.asarray(nodes, dtype=float)
    ell = np.asarray(lengths, dtype=float)
    out: list[str] = []
    if q.shape != (N_NODES, 3) or ell.shape != (N_MEMBERS,):
        return [f"shapes nodes {q.shape}, lengths {ell.shape}"]
    d = q[MEMBERS[:, 0]] - q[MEMBERS[:, 1]]
    dist = np.linalg.norm(d, axis=1)
    clo = float(np.max(np.abs(dist - ell)))
    if not clo < CLOSURE_TOL:
        out.append(f"closure residual {clo:.2e} m")
    if np.any(ell < p.length_min) or np.any(ell > p.length_max):
        out.append(
            f"stroke: lengths in [{ell.min():.4f}, {ell.max():.4f}] m, "
            f"limits [{p.length_min:.4f}, {p.length_max:.4f}] m"
        )
    rig = np.zeros((N_MEMBERS, 3 * N_NODES))
    u = d / dist[:, None]
    for e, (i, j) in enumerate(MEMBERS):
        rig[e, 3 * i : 3 * i + 3] = u[e]
        rig[e, 3 * j : 3 * j + 3] = -u[e]
    sv = np.linalg.svd(rig, compute_uv=False)
    rank = int(np.sum(sv > 1e-8 * sv[0]))
    if rank != N_MEMBERS:
        out.append(f"rank {rank}")
    r = p.wheel_radius
    for w, s in enumerate(surfaces):
        c = q[WHEEL_NODES[w]]
        gap = {
            Surface.GROUND: c[2] - r,
            Surface.TOP: c[2] - height - r,
            Surface.WALL: opt.wall_x - r - c[0],
        }.get(Surface(s))
        if gap is not None and abs(gap) > CONTACT_TOL:
            out.append(f"wheel {w} {Surface(s).name} gap {gap:.2e} m")
    beta = load_multiplier(q, surfaces, force_limit=opt.force_limit, mu=opt.friction).beta
    if not beta >= 1.0:
        out.append(f"beta* = {beta:.3f}")
    return out


def assert_honest(plan: SolvedPlan) -> int:
    """Every knot the plan calls good passes the independent checks; the plan's feasibility is
    the conjunction of its knots'; an infeasible phase says which knot failed.  Returns the
    number of knots checked."""
    n = 0
    for ph in plan.phases:
        for k in ph.knots:
            n += 1
            reported_ok = k.solution.success and k.membership.ok
            viol = independent_violations(
                k.solution.nodes, k.solution.lengths, k.spec.surfaces, plan.height, plan.options
            )
            assert not (reported_ok and viol), (
                f"H={plan.height}: {ph.name} knot s={k.spec.s:.2f} reported in M but {viol}"
            )
        if not ph.feasible:
            assert ph.failure().startswith("knot s="), ph.failure()
    assert plan.feasible == all(ph.feasible for ph in plan.phases)
    return n


def evaluations(plan: SolvedPlan) -> int:
    return plan.stats.objective_evaluations


# --------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def source() -> SolvedPlan:
    plan = plan_source(SOURCE_H, PlannerOptions())
    assert plan.feasible, [ph.failure() for ph in plan.phases]
    return plan


@pytest.fixture(scope="module")
def transfer(source: SolvedPlan) -> tuple[SolvedPlan, SolvedPlan]:
    """0.10 -> 0.075 m: Primitive, then Full, in this process with the same options."""
    prim = project_plan(source, TARGET_H)
    full = plan_full(TARGET_H, source.options, source.params)
    return prim, full


_UNTUNED: dict[tuple[str, float], SolvedPlan] = {}


def untuned_plan(source: SolvedPlan, method: str, height: float) -> SolvedPlan:
    key = (method, height)
    if key not in _UNTUNED:
        if method == "primitive":
            _UNTUNED[key] = project_plan(source, height)
        else:
            _UNTUNED[key] = plan_full(height, source.options, source.params)
    return _UNTUNED[key]


# --------------------------------------------------------------------------- 0.10 -> 0.075 m


def test_transfer_0075_projects_every_phase(transfer: tuple[SolvedPlan, SolvedPlan]) -> None:
    prim, full = transfer
    assert [ph.method for ph in prim.phases] == ["projected"] * len(prim.phases), [
        (ph.name, ph.method, ph.reason) for ph in prim.phases
    ]
    assert all(ph.reason == "" for ph in prim.phases)
    assert prim.feasible, [ph.failure() for ph in prim.phases]
    assert full.feasible, [ph.failure() for ph in full.phases]
    assert [ph.method for ph in full.phases] == ["recomputed"] * len(full.phases)


def test_transfer_0075_objective_evaluations_fall_by_637_percent(
    transfer: tuple[SolvedPlan, SolvedPlan],
) -> None:
    """The paper's 63.7 %: deterministic counts, so a plain assertion (no timing involved)."""
    prim, full = transfer
    ratio = evaluations(prim) / evaluations(full)
    assert evaluations(prim) <= EVALUATION_TARGET * evaluations(full), (
        f"Primitive {evaluations(prim)} vs Full {evaluations(full)} objective evaluations: "
        f"ratio {ratio:.3f} > {EVALUATION_TARGET:.3f}"
    )


def test_transfer_0075_accounting_is_the_sum_of_the_phases(
    transfer: tuple[SolvedPlan, SolvedPlan],
) -> None:
    for plan in transfer:
        assert evaluations(plan) == sum(ph.stats.objective_evaluations for ph in plan.phases)
        assert plan.stats.iterations == sum(ph.stats.iterations for ph in plan.phases)
        assert plan.time_s > 0


def test_transfer_0075_primitive_is_faster(
    source: SolvedPlan, transfer: tuple[SolvedPlan, SolvedPlan]
) -> None:
    """Synthesis wall time, same run; on a loaded machine best of up to three runs of each."""
    prim, full = transfer
    tp, tf = prim.time_s, full.time_s
    for _ in range(2):
        if tp < tf:
            break
        tp = min(tp, project_plan(source, TARGET_H).time_s)
        tf = min(tf, plan_full(TARGET_H, source.options, source.params).time_s)
    assert tp < tf, f"Primitive {tp:.3f} s is not faster than Full {tf:.3f} s"


# --------------------------------------------------------------------------- membership


@pytest.mark.parametrize("method", ["primitive", "full"])
@pytest.mark.parametrize("height", UNTUNED_HEIGHTS)
def test_every_returned_configuration_is_in_M(
    source: SolvedPlan, method: str, height: float
) -> None:
    plan = untuned_plan(source, method, height)
    n = assert_honest(plan)
    assert n == sum(len(ph.knots) for ph in plan.phases) > len(plan.phases)
    if plan.feasible:
        for ph in plan.phases:
            for k in ph.knots:
                assert k.solution.success, (ph.name, k.spec.s, k.solution.message)
                viol = independent_violations(
                    k.solution.nodes, k.solution.lengths, k.spec.surfaces, height, plan.options
                )
                assert viol == [], (ph.name, k.spec.s, viol)
                assert k.membership.rank == N_MEMBERS
                assert k.membership.beta >= 1.0
                assert k.membership.closure_residual < CLOSURE_TOL
                assert k.membership.stroke_reserve >= 0.0
    else:
        failures = [ph.failure() for ph in plan.phases if not ph.feasible]
        assert failures and all(failures), "an infeasible plan must say which knot failed"


def test_independent_check_detects_violations(source: SolvedPlan) -> None:
    """The checker above is not vacuous: it flags closure, stroke, contact and load failures."""
    k = source.phases[0].endpoint
    args = (k.spec.surfaces, source.height, source.options)
    assert independent_violations(k.solution.nodes, k.solution.lengths, *args) == []
    bad = independent_violations(k.solution.nodes, k.solution.lengths + 1e-5, *args)
    assert any(v.startswith("closure") for v in bad)
    stretched = 1.01 * k.solution.nodes  # uniform scaling keeps rank, breaks contact
    long = np.full(N_MEMBERS, DEFAULT_PARAMS.length_max + 1e-3)
    assert any(v.startswith("stroke") for v in independent_violations(stretched, long, *args))
    assert any(
        v.startswith("wheel") for v in independent_violations(stretched, k.solution.lengths, *args)
    )
    airborne = (Surface.NONE,) * 4  # no support at all: no equilibrium, beta* = 0
    floating = independent_violations(
        k.solution.nodes, k.solution.lengths, airborne, source.height, source.options
    )
    assert any(v.startswith("beta") for v in floating)


def test_untuned_heights_are_not_all_infeasible(source: SolvedPlan) -> None:
    """Keeps the membership test above from passing vacuously."""
    feasible = [h for h in UNTUNED_HEIGHTS if untuned_plan(source, "primitive", h).feasible]
    assert feasible, "no projected plan at the untuned heights is feasible"


@pytest.mark.parametrize("method", ["primitive", "full"])
def test_supported_wheels_do_not_slip_sideways(source: SolvedPlan, method: str) -> None:
    """A wheel supported in two consecutive configurations rolls without lateral slip: on the
    ground or the top its horizontal displacement has no component along its axle (the axle
    averaged over the two configurations); on the wall it keeps its y.  Checked from the node
    positions alone, and the axles do yaw in these plans (so a fixed-y check would fail)."""
    from geotruss_core.truss.geometry import MEMBERS, WHEEL_AXLE_MEMBER

    plan = untuned_plan(source, method, 0.085)
    prev, prev_surf = plan.start, (Surface.GROUND,) * 4
    slips, yaw = [], 0.0
    for ph in plan.phases:
        for k in ph.knots:
            p = k.solution.nodes
            for w in range(4):
                s0, s1 = prev_surf[w], k.spec.surfaces[w]
                if s1 == Surface.NONE or s0 == Surface.NONE:
                    continue
                n = WHEEL_NODES[w]
                i, j = MEMBERS[WHEEL_AXLE_MEMBER[w]]
                if Surface.WALL in (s0, s1):
                    side = abs(p[n, 1] - prev[n, 1])
                else:
                    a = 0.5 * ((prev[i, :2] - prev[j, :2]) + (p[i, :2] - p[j, :2]))
                    side = abs((p[n, :2] - prev[n, :2]) @ a) / np.linalg.norm(a)
                    yaw = max(yaw, abs(np.arctan2(a[0], a[1])))
                if side > 1e-5:
                    slips.append((ph.name, round(k.spec.s, 2), w, f"{1e3 * side:.2f} mm"))
            prev, prev_surf = p, k.spec.surfaces
    assert slips == []
    assert yaw > np.radians(1.0), "no axle yawed: the test does not exercise the rolling form"


def support_distances(plan: SolvedPlan) -> tuple[float, int]:
    """The smallest distance [m] of the centre of mass inside an edge of a three-wheel support
    on the ground or the top, over every knot, from the node positions and the masses, and the
    number of such knots.  Also asserts that every ground wheel keeps GROUND_WALL_GAP from the
    wall."""
    from geotruss_core.truss.geometry import node_masses
    from geotruss_planner.planning.core import GROUND_WALL_GAP

    m = node_masses(plan.params)
    r = plan.params.wheel_radius
    worst, n3 = np.inf, 0
    for ph in plan.phases:
        for k in ph.knots:
            p = k.solution.nodes
            sup = [w for w in range(4) if k.spec.surfaces[w] != Surface.NONE]
            for w in sup:
                if k.spec.surfaces[w] == Surface.GROUND:
                    gap = plan.options.wall_x - p[WHEEL_NODES[w], 0] - r
                    assert gap >= GROUND_WALL_GAP - 1e-6, (ph.name, k.spec.s, w, gap)
            if len(sup) != 3 or Surface.WALL in k.spec.surfaces:
                continue
            n3 += 1
            c = (m @ p / m.sum())[:2]
            tri = [p[WHEEL_NODES[w], :2] for w in sup]
            for i in range(3):
                a, b, o = tri[i], tri[(i + 1) % 3], tri[(i + 2) % 3]
                e = b - a
                nrm = np.array([-e[1], e[0]]) / np.linalg.norm(e)
                if nrm @ (o - a) < 0:
                    nrm = -nrm
                worst = min(worst, float(nrm @ (c - a)))
    return worst, n3


@pytest.mark.parametrize("method", ["primitive", "full"])
def test_three_wheel_supports_keep_the_centre_of_mass_inside(
    source: SolvedPlan, method: str
) -> None:
    """On every three-wheel support on the ground or the top the centre of mass projects at
    least SUPPORT_DISTANCE inside each edge of the support triangle, and every ground wheel
    keeps GROUND_WALL_GAP from the wall."""
    from geotruss_planner.planning.core import SUPPORT_DISTANCE

    worst, n3 = support_distances(untuned_plan(source, method, 0.085))
    assert n3 >= 10, "the plan has three-wheel supports (the four lifts)"
    assert worst >= SUPPORT_DISTANCE - 1e-6, f"centre of mass {worst * 1e3:.1f} mm inside an edge"


@pytest.mark.parametrize("method", ["primitive", "full"])
def test_front_and_rear_wheels_never_overlap(source: SolvedPlan, method: str) -> None:
    """Every knot keeps each front wheel a wheel diameter (plus the 2 cm gap) from each rear
    wheel, measured here from the node positions (wheels as spheres of radius r)."""
    from geotruss_core.truss.constraints import WHEEL_GAP

    plan = untuned_plan(source, method, 0.085)
    r = DEFAULT_PARAMS.wheel_radius
    worst = min(
        float(np.linalg.norm(k.solution.nodes[i] - k.solution.nodes[j]))
        for ph in plan.phases
        for k in ph.knots
        for i in WHEEL_NODES[:2]
        for j in WHEEL_NODES[2:]
    )
    assert worst >= 2 * r + WHEEL_GAP - 1e-6, f"front-rear wheel centres {worst:.4f} m apart"


def test_edge_clearance_never_rolls_backwards(source: SolvedPlan) -> None:
    """P3 moves forward only: the rear wheels (on the ground throughout P3) never roll back
    between knots by more than the solver's tolerance (a former bug rolled them 0.18 m back)."""
    p3 = source.phases[2]
    prev = source.phases[1].endpoint.solution.nodes
    for k in p3.knots:
        for n in WHEEL_NODES[2:]:
            assert k.solution.nodes[n, 0] >= prev[n, 0] - 2e-3, (k.spec.s, n)
        prev = k.solution.nodes


# --------------------------------------------------------------------------- primitives


@pytest.mark.parametrize("which", ["source", "projected"])
def test_primitives_reconstruct_the_endpoints(
    source: SolvedPlan, transfer: tuple[SolvedPlan, SolvedPlan], which: str
) -> None:
    plan = source if which == "source" else transfer[0]
    b = plan.primitives()
    assert b.shape == (N_MEMBERS, 4)
    assert np.all(np.isfinite(b))
    nominal = np.linalg.norm(plan.start[MEMBERS[:, 0]] - plan.start[MEMBERS[:, 1]], axis=1)
    for k in range(4):
        rebuilt = nominal + b[:, : k + 1].sum(axis=1)
        np.testing.assert_allclose(
            rebuilt, plan.phases[k].endpoint.solution.lengths, rtol=0, atol=1e-12
        )
    # the primitives are not trivial: every phase changes the shape
    assert np.all(np.max(np.abs(b), axis=0) > 1e-4)


# --------------------------------------------------------------------------- recompute policies


def test_recompute_never_cannot_cross_the_high_step_switch(source: SolvedPlan) -> None:
    """From 0.10 m to 0.25 m rear recovery is another knot sequence (RL lifted first, RR rolled
    to the wall: outcomes.HIGH_STEP_HEIGHT).  With no recomputation allowed there is nothing
    to project it from, and the planner says so instead of returning a plan."""
    with pytest.raises(PlannerError, match="another knot sequence on each side of 0.205 m"):
        project_plan(source, 0.25, replace(source.options, recompute_policy="never"))


def test_recompute_always_is_full(source: SolvedPlan) -> None:
    plan = project_plan(source, 0.085, replace(source.options, recompute_policy="always"))
    assert all(
        ph.method == "recomputed" and ph.reason == "recompute_policy=always" for ph in plan.phases
    )
    full = untuned_plan(source, "full", 0.085)
    assert evaluations(plan) == evaluations(full)
    for a, b in zip(plan.phases, full.phases, strict=True):
        np.testing.assert_allclose(
            a.endpoint.solution.lengths, b.endpoint.solution.lengths, atol=1e-9
        )


# --------------------------------------------------------------------------- option validation


@pytest.mark.parametrize(
    ("field", "value", "needle"),
    [
        ("eps_y", 0.0, "eps_y must be finite and > 0"),
        ("eps_y", -1e-3, "eps_y must be finite and > 0"),
        ("eps_y", float("nan"), "eps_y must be finite and > 0"),
        ("w_y", float("inf"), "w_y must be finite and > 0"),
        ("lam", -1.0, "lam must be finite and > 0"),
        ("mu_q", 0.0, "mu_q must be finite and > 0"),
        ("proj_wq", -2.0, "proj_wq must be finite and > 0"),
        ("proj_lam", float("nan"), "proj_lam must be finite and > 0"),
        ("force_limit", 0.0, "force_limit must be finite and > 0"),
        ("force_limit", float("inf"), "force_limit must be finite and > 0"),
        ("friction", 0.0, "friction must be in (0, 3]"),
        ("friction", 3.5, "friction must be in (0, 3]"),
        ("friction", float("nan"), "friction must be in (0, 3]"),
        ("recompute_policy", "sometimes", "one of ('auto', 'never', 'always')"),
        ("continuation_barrier", "fast", "one of ('monotone', 'adaptive')"),
        ("wall_x", float("inf"), "wall_x must be finite"),
        ("wall_x", float("nan"), "wall_x must be finite"),
    ],
)
def test_planner_options_reject_bad_values(field: str, value: object, needle: str) -> None:
    with pytest.raises(PlannerError) as err:
        PlannerOptions(**{field: value})  # type: ignore[arg-type]
    assert needle in str(err.value)
    assert repr(value) in str(err.value) or str(value) in str(err.value)


def test_planner_options_accept_the_range_ends() -> None:
    assert PlannerOptions(friction=3.0).friction == 3.0
    assert PlannerOptions(eps_y=1e-9, recompute_policy="never").recompute_policy == "never"


@pytest.mark.parametrize("height", [float("nan"), float("inf"), -0.1, 0.0, 0.75])
def test_bad_heights_are_rejected_before_any_solve(source: SolvedPlan, height: float) -> None:
    for call in (
        lambda: project_plan(source, height),
        lambda: plan_full(height),
        lambda: plan_source(height),
    ):
        with pytest.raises(TrussModelError, match=r"\(0, 0\.700\] m"):
            call()


# --------------------------------------------------------------------------- phase outcomes


def test_load_caps_on_several_wheels_combine() -> None:
    """KnotSpec.load_fractions caps several wheels at once, and with ``unload`` on the same
    wheel the smaller cap wins; the cap is the fraction of the weight at beta_req."""
    from geotruss_core.truss.outcomes import KnotSpec
    from geotruss_core.truss.phase_solve import BETA_REQUIRED
    from geotruss_planner.planning.core import _load_cap

    g = Surface.GROUND
    weight = BETA_REQUIRED * DEFAULT_PARAMS.total_mass * DEFAULT_PARAMS.gravity
    assert _load_cap(KnotSpec(0.5, (g, g, g, g), ()), DEFAULT_PARAMS) is None
    spec = KnotSpec(0.5, (g, g, g, g), (), unload=(2, 0.10), load_fractions=((2, 0.3), (3, 0.2)))
    caps = _load_cap(spec, DEFAULT_PARAMS)
    assert caps is not None
    np.testing.assert_allclose(caps[2:], [0.10 * weight, 0.2 * weight])
    assert np.all(np.isinf(caps[:2]))


def test_p3_outcome_switches_at_its_height() -> None:
    """P3 carries MB 5 cm past the edge up to MB_STOP_HEIGHT and stops it 5 cm before the edge
    above; the knot targets follow."""
    from geotruss_core.truss import outcomes
    from geotruss_core.truss.geometry import MB

    assert outcomes.mb_beyond_edge(0.20) == pytest.approx(0.05)
    assert outcomes.mb_beyond_edge(0.25) == pytest.approx(-0.05)
    start = outcomes.start_nodes(0.0)
    for h, want in ((0.10, 0.05), (0.30, -0.05)):
        last = outcomes.phase_knots(2, start, h, 0.0, DEFAULT_PARAMS, 0)[-1]
        x = [t.value for t in last.targets if t.node == MB and t.axis == 0]
        assert x == [pytest.approx(want)]


def test_rear_recovery_outcome_switches_at_the_high_step_height() -> None:
    """Below HIGH_STEP_HEIGHT P4 lifts RR, then RL; from it on RL is lifted first, RR rolls
    towards the wall (soft targets, all four wheels supporting) and is lifted last.  The knot
    surfaces a plan message falls back on follow the same switch."""
    from geotruss_core.truss import outcomes

    start = outcomes.start_nodes(0.0)
    r = DEFAULT_PARAMS.wheel_radius

    def lifted(h: float, seg: int) -> set[int]:
        specs = outcomes.phase_knots(3, start, h, 0.0, DEFAULT_PARAMS, seg)
        return {w for k in specs for w in range(4) if k.surfaces[w] == Surface.NONE}

    assert outcomes.phase_segments(3, 0.20) == 2 and outcomes.phase_segments(3, 0.25) == 3
    assert [lifted(0.20, 0), lifted(0.20, 1)] == [{3}, {2}]  # RR, then RL
    assert [lifted(0.25, 0), lifted(0.25, 1), lifted(0.25, 2)] == [{2}, set(), {3}]
    roll = outcomes.phase_knots(3, start, 0.25, 0.0, DEFAULT_PARAMS, 1)
    assert all(k.surfaces == (Surface.TOP, Surface.TOP, Surface.TOP, Surface.GROUND) for k in roll)
    goal = -r - outcomes.REAR_APPROACH_GAP
    xs = [t.value for k in roll for t in k.targets if t.node == WHEEL_NODES[3] and t.axis == 0]
    assert all(t.soft for k in roll for t in k.targets)
    assert xs[-1] == pytest.approx(goal) and np.all(
        np.diff(xs) * (goal - start[WHEEL_NODES[3], 0]) > 0
    )
    assert outcomes.knot_surfaces_of_phase(3) == outcomes.knot_surfaces_of_phase(3, 0.20)
    assert outcomes.knot_surfaces_of_phase(3, 0.25) != outcomes.knot_surfaces_of_phase(3, 0.20)
    for phase in (0, 1, 2, 4):
        assert outcomes.knot_surfaces_of_phase(phase, 0.25) == outcomes.knot_surfaces_of_phase(
            phase
        )


def test_the_secant_predictor_crosses_a_change_of_support(source: SolvedPlan) -> None:
    """Across a change of support the NLP vectors differ in length (one cone per supporting
    wheel): the previous knot's correction then moves the shape variables (nodes, lengths,
    tensions) and leaves the contact forces at the source knot's."""
    from geotruss_planner.planning.core import SHAPE_VARIABLES, _secant_start

    before, lift = source.phases[0].knots[2].solution, source.phases[0].knots[3].solution
    assert before.x.size > lift.x.size  # FR leaves the ground at its lift-off knot
    delta = np.linspace(-1e-3, 1e-3, before.x.size)
    start = _secant_start(lift, delta)
    np.testing.assert_array_equal(
        start.x[:SHAPE_VARIABLES], lift.x[:SHAPE_VARIABLES] + delta[:SHAPE_VARIABLES]
    )
    np.testing.assert_array_equal(start.x[SHAPE_VARIABLES:], lift.x[SHAPE_VARIABLES:])
    assert start.lam_g is lift.lam_g
    same = _secant_start(before, delta)
    np.testing.assert_array_equal(same.x, before.x + delta)
    assert _secant_start(lift, None) is lift


@pytest.mark.parametrize("bad", [-0.01, 0.25, float("nan"), float("inf")])
def test_support_distance_outside_its_range_is_refused(bad: float) -> None:
    with pytest.raises(PlannerError, match=r"support_distance must be in \[0, 0.2\] m"):
        PlannerOptions(support_distance=bad)


def test_a_weight_shift_is_bisected_in_load_as_well() -> None:
    """The adaptive continuation's half step puts a load cap half-way between the wheel's load
    in the current solution and the cap (a cap already met stays), as it puts point targets
    half-way between their current and their target values."""
    from geotruss_core.truss import outcomes
    from geotruss_core.truss.phase_solve import BETA_REQUIRED, wheel_normals
    from geotruss_planner.planning.core import _half_step

    p = DEFAULT_PARAMS
    plan = plan_source(0.10, PlannerOptions())
    knots = plan.phases[0].knots  # P1: FR's weight shift (caps 0.15, 0.08, 0.03), then its lift
    first, second = knots[0], knots[1]
    assert first.spec.unload == (1, outcomes.UNLOAD_FRACTIONS[0])
    weight = BETA_REQUIRED * p.total_mass * p.gravity
    now = wheel_normals(first.solution, first.spec.surfaces) / weight
    assert np.nansum(now) == pytest.approx(1.0, abs=1e-6)  # the wheels carry the weight
    assert now[1] <= outcomes.UNLOAD_FRACTIONS[0] + 1e-6  # the cap holds
    half = _half_step(second.spec, first.solution, first.solution.nodes, p)
    assert half.unload is not None and half.unload[0] == 1
    assert half.unload[1] == pytest.approx(0.5 * (second.spec.unload[1] + now[1]))
    met = replace(second.spec, unload=(1, 0.9))  # a cap above the wheel's load stays
    assert _half_step(met, first.solution, first.solution.nodes, p).unload == (1, 0.9)


#: the trust radius of the seven-row planner
SEVEN_ROW_OPTIONS = PlannerOptions(trust_radius=0.24)


class TestTheHighStepOutcomeOnTheSevenRowPlanner:
    """The high-step rear recovery (RL first, above outcomes.HIGH_STEP_HEIGHT), its alternates
    and what a request pays for them, on the planner's settings before the step corner and the
    cells were kept (7 clearance rows per member, no cell rows, rear offset -0.21 m, trust radius
    0.24 m).  With the corner and the cells kept no height above the switch has a plan (0.21 m:
    P4 infeasible; docs/RESULTS.md, "0.195 m with the step corner and the cells kept"), so the
    bookkeeping is tested where that outcome plans.  The settings hold for this class's tests
    only."""

    @pytest.fixture(scope="class")
    @classmethod
    def seven_row_settings(cls) -> Iterator[None]:
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(constraints, "MEMBER_SAMPLES", tuple(k / 8 for k in range(1, 8)))
            mp.setattr(constraints, "CELL_HEIGHT_MIN", 0.0)
            mp.setattr(outcomes, "REAR_OFFSET", -0.21)
            yield

    @pytest.fixture(scope="class")
    @classmethod
    def seven_row_source(cls, seven_row_settings: None) -> SolvedPlan:
        plan = plan_source(SOURCE_H, SEVEN_ROW_OPTIONS)
        assert plan.feasible, [ph.failure() for ph in plan.phases]
        return plan

    def test_recompute_auto_across_the_switch_recomputes_rear_recovery(
        self,
        seven_row_source: SolvedPlan,
    ) -> None:
        """At 0.25 m from 0.10 m: P1-P3 are the same knot sequence and project (or are recomputed,
        saying why); P4 is recomputed because its outcome is another knot sequence and the 0.10 m
        source's own high-step rear recovery is infeasible (its alternate stops at the first failing
        knot), and the restoration after it is solved from its endpoint.  Every phase says why it
        was recomputed, and the plan is feasible and honest."""
        source = seven_row_source
        assert crosses_outcome(source, 0.25) and not crosses_outcome(source, 0.20)
        lib = with_alternates(source)
        assert lib.phases is source.phases and lib.stats == source.stats
        alt = lib.alternates
        assert [ph.name for ph in alt] == ["P4_rear_recovery"] and not alt[0].feasible
        assert len(alt[0].knots) < len(outcomes.knot_surfaces_of_phase(3, 0.25))
        *ok, last = alt[0].knots
        assert all(k.solution.success and k.membership.ok for k in ok)
        assert not (last.solution.success and last.membership.ok)  # the first failing knot
        assert lib.alternate_stats.objective_evaluations == alt[0].stats.objective_evaluations > 0
        auto = project_plan(lib, 0.25, replace(source.options, recompute_policy="auto"))
        methods = [ph.method for ph in auto.phases]
        assert methods[3:] == ["recomputed", "recomputed"], methods
        structural = (
            "the outcome at 0.25 m is another knot sequence than at 0.1 m and the source's "
            "other rear recovery is infeasible at 0.1 m (P4_rear_recovery: knot s="
        )
        widened = "recomputed together with P4_rear_recovery"
        reason = auto.phases[3].reason
        assert reason.startswith(structural) or reason.startswith(widened), reason
        assert auto.phases[4].reason == "it starts from the recomputed rear recovery's endpoint"
        lo = methods.index("recomputed")
        assert all(m == "projected" for m in methods[:lo]), methods
        if lo < 3:  # P4's recomputation failed from the projected P3: widened back
            for ph in auto.phases[lo:4]:
                assert ph.reason.startswith(widened), ph.reason
        kept = sum(ph.stats.objective_evaluations for ph in auto.phases)
        assert auto.stats.objective_evaluations >= kept
        assert auto.feasible, [ph.failure() for ph in auto.phases]
        assert_honest(auto)

    @pytest.fixture(scope="class")
    @classmethod
    def high_transfer(cls, seven_row_settings: None) -> tuple[SolvedPlan, SolvedPlan, SolvedPlan]:
        """0.20 -> 0.30 m at a 1.5 cm support distance: the source with its alternates, Primitive,
        then Full, in this process with the same options."""
        opt = replace(SEVEN_ROW_OPTIONS, support_distance=0.015)
        src = with_alternates(plan_source(0.20, opt))
        return src, project_plan(src, 0.30, opt), plan_full(0.30, opt)

    @pytest.mark.parametrize("method", [1, 2], ids=["primitive", "full"])
    def test_a_plan_at_030_m_with_the_reduced_support_distance(
        self, high_transfer: tuple[SolvedPlan, SolvedPlan, SolvedPlan], method: int
    ) -> None:
        """0.30 m plans with the centre of mass 1.5 cm (not 3.5 cm) inside the three-wheel supports
        (RR's lift-off reaches 1.5-2.2 cm), by either method.  Every
        knot passes the independent checks, and the margin the plan was asked for holds, measured
        from the nodes."""
        plan = high_transfer[method]
        assert plan.feasible, [ph.failure() for ph in plan.phases]
        assert assert_honest(plan) >= 30
        worst, n3 = support_distances(plan)
        assert n3 >= 10
        assert worst >= plan.options.support_distance - 1e-6, f"{worst * 1e3:.1f} mm"

    def test_transfer_020_030_projects_rear_recovery_from_the_alternate(
        self,
        high_transfer: tuple[SolvedPlan, SolvedPlan, SolvedPlan],
    ) -> None:
        """The issue's 0.20 -> 0.30 m: the 0.20 m source's own P4 lifts RR first, 0.30 m lifts RL
        first; the source's alternate (the high-step P4 solved at 0.20 m) is feasible, so every
        phase projects, P4 and the restoration from the alternates, and Primitive needs at least
        32.5 % fewer objective evaluations than Full (the paper: 13,688 against 20,271)."""
        src, prim, full = high_transfer
        assert crosses_outcome(src, 0.30)
        assert [ph.name for ph in src.alternates] == ["P4_rear_recovery", "restoration"]
        assert all(ph.feasible for ph in src.alternates)
        assert src.alternates[0].knot_surfaces() == outcomes.knot_surfaces_of_phase(3, 0.30)
        assert [ph.method for ph in prim.phases] == ["projected"] * 5, [
            (ph.name, ph.method, ph.reason) for ph in prim.phases
        ]
        assert prim.phases[3].knot_surfaces() == src.alternates[0].knot_surfaces()
        why = "from the source's alternate (the high-step rear recovery solved at 0.2 m)"
        assert [ph.reason for ph in prim.phases[3:]] == [
            why,
            why,
        ]  # where P4 and restoration came from
        assert all(ph.reason == "" for ph in prim.phases[:3])
        assert evaluations(prim) <= (1 - 0.325) * evaluations(full), (
            f"Primitive {evaluations(prim)} vs Full {evaluations(full)}"
        )
        # without the alternates the same transfer recomputes P4 (and the restoration), as before
        bare = project_plan(replace(src, alternates=()), 0.30)
        assert [ph.method for ph in bare.phases][3:] == ["recomputed", "recomputed"]
        assert "holds no other rear-recovery outcome" in bare.phases[3].reason

    def test_the_service_solves_the_alternates_on_first_need(
        self,
        high_transfer: tuple[SolvedPlan, SolvedPlan, SolvedPlan],
    ) -> None:
        """plan_step from a 0.20 m source solved ahead without alternates: a target below the
        switch is projected without them; the first target across it has them solved, kept in the
        cache and used, so that P4 is projected and the reply says every phase was.  That request
        pays for them: its cost is the projection's plus the alternates', and it says so; the source
        solved ahead is the library's cost, amortised over the transfers it served.  A later request
        across the switch pays only its projection, and the library then holds the alternates."""
        from geotruss_planner.planning.service import PlanCache, PlanRequest, plan_step

        src = replace(high_transfer[0], alternates=())
        opt = src.options
        cache = PlanCache()
        cache.adopt(src)  # as if solved on start
        below = plan_step(PlanRequest(0.19, 0.20), cache, default_source=0.10, base=opt)
        assert below.success, below.message
        assert not cache.source(0.20, opt).alternates  # not needed below the switch
        assert below.cost.paid == ()
        assert below.plan is not None
        assert below.cost.request.objective_evaluations == (
            below.plan.primitive_stats.objective_evaluations
        )
        assert below.cost.library.objective_evaluations == evaluations(src)
        assert below.cost.library_uses == 1
        res = plan_step(PlanRequest(0.30, 0.20), cache, default_source=0.10, base=opt)
        assert res.success and res.message == (
            "plan 0.200 -> 0.300 m: all phases projected (this request also solved the source "
            "library's alternates)"
        )
        kept = cache.source(0.20, opt)
        assert [ph.name for ph in kept.alternates] == ["P4_rear_recovery", "restoration"]
        assert res.plan is not None
        own = res.plan.primitive_stats.objective_evaluations
        assert own <= 0.675 * evaluations(high_transfer[2])
        assert res.cost.paid == ("alternates",)
        assert res.cost.request.objective_evaluations == (
            own + kept.alternate_stats.objective_evaluations
        )
        assert res.cost.library.objective_evaluations == evaluations(src)  # not the alternates
        assert res.cost.library_uses == 2
        # the same transfer under another policy: another plan key, the same library
        later = plan_step(
            PlanRequest(0.30, 0.20, recompute_policy="never"), cache, default_source=0.10, base=opt
        )
        assert later.success, later.message
        assert later.cost.paid == ()
        assert later.cost.library.objective_evaluations == (
            evaluations(src) + kept.alternate_stats.objective_evaluations
        )
        assert later.cost.library_uses == 3
        assert later.cost.amortised.objective_evaluations == round(
            later.cost.library.objective_evaluations / 3
        )
        assert cache.source_for(0.20, opt, 0.30) is kept  # solved once
