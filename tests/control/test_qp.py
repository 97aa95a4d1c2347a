"""QP build and solve: every bound respected, slack absorbs infeasible support rows."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from geotruss_control.config import ControllerConfig
from geotruss_control.errors import ControlError, SolverError
from geotruss_control.kinematic_robot import KinematicTruss
from geotruss_control.metrics import e_perp_ratio, primitive_projector
from geotruss_control.qp import QPController, make_controller
from geotruss_control.qp_problem import build_problem
from geotruss_control.sequencer import Sequencer
from geotruss_control.support_constraints import N_SLACK, N_SUPPORT_ROWS
from geotruss_core.step_plan import StepPlan
from geotruss_core.truss.contact import Surface
from geotruss_core.truss.geometry import DEFAULT_PARAMS as P
from geotruss_core.truss.kinematics import forward_kinematics, member_lengths

G4 = (Surface.GROUND,) * 4
LIFT_FR = (Surface.GROUND, Surface.NONE, Surface.GROUND, Surface.GROUND)
ATOL = 1e-9


def _random_state(plan: StepPlan, rng: np.random.Generator, near_stroke: bool = False):
    """A closed configuration near a random knot; optionally with members at a stroke end."""
    knots = [k for ph in plan.phases for k in ph.knots]
    k = knots[rng.integers(len(knots))]
    ln = k.lengths + rng.normal(scale=0.003, size=21)
    if near_stroke:
        i = rng.choice(21, size=3, replace=False)
        ln[i[0]] = P.length_min + rng.uniform(-0.0003, 0.0003)
        ln[i[1]] = P.length_max + rng.uniform(-0.0003, 0.0003)
        ln[i[2]] = P.length_max - 0.0001
    ln = np.clip(ln, P.length_min - 0.0003, P.length_max + 0.0003)
    fk = forward_kinematics(ln, k.nodes, check_stroke=False)
    return fk.nodes, member_lengths(fk.nodes)


def _reference(plan: StepPlan, rng: np.random.Generator, nodes, lengths, sigma, approach=None):
    seq = Sequencer(plan, ControllerConfig())
    robot = KinematicTruss(nodes, lengths, sigma)
    ref = seq.reference_at(int(rng.integers(seq.n_knots)), float(rng.uniform()), robot.state())
    return dataclasses.replace(ref, sigma=sigma, approach=approach or (Surface.NONE,) * 4)


def _check_solution(res, prob, cfg: ControllerConfig) -> None:
    u = res.u
    ldot, omega = u[:21], u[21:]
    assert np.all(np.abs(ldot) <= cfg.member_rate_limit + ATOL)
    assert np.all(np.abs(omega) <= cfg.wheel_speed_limit + ATOL)
    assert np.all(u >= prob.lo - ATOL) and np.all(u <= prob.hi + ATOL)
    # stroke over one step: a member inside its stroke stays inside; one outside never moves out
    nxt = prob.lengths + cfg.dt * ldot
    lmin, lmax = P.length_min + cfg.stroke_margin, P.length_max - cfg.stroke_margin
    inside = (prob.lengths >= lmin) & (prob.lengths <= lmax)
    assert np.all(nxt[inside] >= lmin - ATOL) and np.all(nxt[inside] <= lmax + ATOL)
    assert np.all(ldot[prob.lengths < lmin] >= -ATOL)
    assert np.all(ldot[prob.lengths > lmax] <= ATOL)
    assert np.all(res.xi >= 0.0)
    # support rows hold with the reported slack (to solver accuracy, in m/s)
    sup = prob.support
    lhs = sup.A @ u - res.xi[sup.slack_of_row]
    assert np.all(lhs <= sup.b + 1e-6)
    # the QP data's own bounds and rows hold at the solver's solution (solver accuracy)
    assert res.data.max_violation(res.x) <= 1e-6


@pytest.mark.parametrize("name", ["pg", "ps", "rf"])
def test_every_solution_respects_every_bound(plan: StepPlan, name: str) -> None:
    rng = np.random.default_rng(1)
    cfg = ControllerConfig(controller=name)
    ctrl = make_controller(name, cfg, plan.primitives)
    qp_object = ctrl._qp
    u_prev = np.zeros(25)
    for i in range(60):
        nodes, lengths = _random_state(plan, rng, near_stroke=i % 3 == 0)
        sigma = G4 if i % 2 else LIFT_FR
        approach = (
            (Surface.NONE, Surface.GROUND, Surface.NONE, Surface.NONE) if i % 4 == 1 else None
        )
        ref = _reference(plan, rng, nodes, lengths, sigma, approach if sigma == LIFT_FR else None)
        # random previous command and feed-forward push the QP toward its limits
        u_prev = (
            rng.uniform(-1.5, 1.5, 25)
            * np.r_[np.full(21, cfg.member_rate_limit), np.full(4, cfg.wheel_speed_limit)]
        )
        ref = dataclasses.replace(
            ref,
            ydot_ff=rng.normal(scale=0.05, size=12),
            l_ref=ref.l_ref + rng.normal(scale=0.01, size=21),
        )
        prob, _ = build_problem(nodes, lengths, ref, u_prev, cfg)
        res = ctrl.solve(prob)
        _check_solution(res, prob, cfg)
        if name == "ps":
            assert e_perp_ratio(res.member_rates, primitive_projector(plan.primitives)) < 1e-8
    assert ctrl._qp is qp_object  # one QP object, updated in place


def test_fixed_dimensions_across_supports(plan: StepPlan, config: ControllerConfig) -> None:
    rng = np.random.default_rng(2)
    nodes, lengths = plan.nominal.nodes, plan.nominal.lengths
    sizes = set()
    for sigma in (G4, LIFT_FR, (Surface.NONE, Surface.GROUND, Surface.GROUND, Surface.GROUND)):
        ref = _reference(plan, rng, nodes, lengths, sigma)
        prob, _ = build_problem(nodes, lengths, ref, np.zeros(25), config)
        for name in ("pg", "ps", "rf"):
            d = make_controller(name, config, plan.primitives).formulate(prob)
            sizes.add((name, d.n, d.n_in, d.slack.stop - d.slack.start))
        sup = prob.support
        assert sup.A.shape == (N_SUPPORT_ROWS, 25) and len(sup.labels) == N_SUPPORT_ROWS
        n_support = sum(s != Surface.NONE for s in sigma)
        assert int(sup.active.sum()) == 7 * n_support  # 6 residual rows + 1 no-separation row
        assert all(
            lab == "inactive" for lab, a in zip(sup.labels, sup.active, strict=True) if not a
        )
    assert sizes == {("pg", 41, 28, N_SLACK), ("rf", 41, 28, N_SLACK), ("ps", 24, 49, N_SLACK)}


def test_rf_has_no_primitive_term(plan: StepPlan, config: ControllerConfig) -> None:
    rng = np.random.default_rng(3)
    nodes, lengths = plan.nominal.nodes, plan.nominal.lengths
    ref = _reference(plan, rng, nodes, lengths, G4)
    prob, _ = build_problem(nodes, lengths, ref, np.zeros(25), config)
    hp = make_controller("pg", config).formulate(prob).H
    hr = make_controller("rf", config).formulate(prob).H
    diff = hp - hr
    assert np.allclose(diff[:21, :21], 2.0 * config.primitive_weight * np.eye(21))
    diff[:21, :21] = 0.0
    assert np.allclose(diff, 0.0)


def test_infeasible_support_is_absorbed_by_slack(plan: StepPlan) -> None:
    """An approach faster than the actuators can move a wheel: solved, slack reported."""
    cfg = ControllerConfig(approach_speed=0.5)  # 0.5 m/s: ~75x the member rate limit
    rng = np.random.default_rng(4)
    nodes, lengths = plan.nominal.nodes, plan.nominal.lengths
    approach = (Surface.NONE, Surface.GROUND, Surface.NONE, Surface.NONE)
    ref = _reference(plan, rng, nodes, lengths, LIFT_FR, approach)
    prob, _ = build_problem(nodes, lengths, ref, np.zeros(25), cfg)
    assert "approach GROUND" in prob.support.labels[N_SUPPORT_ROWS - 3]
    for name in ("pg", "ps", "rf"):
        res = make_controller(name, cfg, plan.primitives).solve(prob)
        assert res.slack_norm > 1e-3, name
        _check_solution(res, prob, cfg)
    # rows made contradictory on purpose: r <= -1 and -r <= -1 on the same residual
    sup = prob.support
    b = sup.b.copy()
    b[0] = b[1] = -1.0
    bad = dataclasses.replace(prob, support=dataclasses.replace(sup, b=b))
    res = make_controller("pg", cfg, plan.primitives).solve(bad)
    assert res.slack_norm >= 1.0 - 1e-6
    assert np.all(np.isfinite(res.u))


def test_solver_failure_is_wrapped(plan: StepPlan, config: ControllerConfig) -> None:
    rng = np.random.default_rng(5)
    nodes, lengths = plan.nominal.nodes, plan.nominal.lengths
    ref = _reference(plan, rng, nodes, lengths, G4)
    prob, _ = build_problem(nodes, lengths, ref, np.zeros(25), config)
    bad = dataclasses.replace(prob, ydot_star=np.full(12, np.nan))
    ctrl = make_controller("pg", config)
    with pytest.raises(SolverError) as info:
        ctrl.solve(bad)
    assert isinstance(info.value, ControlError)
    # the same object solves the next (good) problem
    res = ctrl.solve(prob)
    assert res.status == "PROXQP_SOLVED"


def test_unknown_controller() -> None:
    with pytest.raises(ControlError):
        make_controller("xx", ControllerConfig())
    assert issubclass(type(make_controller("pg", ControllerConfig())), QPController)
