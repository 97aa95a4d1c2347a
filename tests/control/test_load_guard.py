"""Load guard of the input box and the measurement filter (shared by pg, ps, rf).

Physics checked: a member near F_max is never commanded in the direction in which its actuator
does work against the load (extending under compression, shortening under tension), it may
still unload, the QP stays feasible, and length noise is filtered without lagging the
commanded motion.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from geotruss_control.config import ControllerConfig, default_config_path, load_config
from geotruss_control.controller_core import ControllerCore
from geotruss_control.errors import ConfigError
from geotruss_control.kinematic_robot import KinematicTruss
from geotruss_control.measurement_filter import MeasurementFilter
from geotruss_control.qp import make_controller
from geotruss_control.qp_problem import build_problem, input_box, load_guard_scale
from geotruss_control.sequencer import Sequencer
from geotruss_core.step_plan import StepPlan, TrussStateSample
from geotruss_core.truss.contact import Surface

G4 = (Surface.GROUND,) * 4
FMAX = 54.0
ATOL = 1e-9
MEMBER = 15  # RL-ML, the member of the perturbed-run peak


def _problem(plan: StepPlan, cfg: ControllerConfig, dl: float, forces=None, fmax=FMAX):
    """QP at the plan's nominal state whose reference moves MEMBER by ``dl`` [m] this cycle."""
    nodes, lengths = plan.nominal.nodes, plan.nominal.lengths
    seq = Sequencer(plan, cfg)
    ref = seq.reference_at(1, 0.5, KinematicTruss(nodes, lengths, G4).state())
    l_ref = lengths.copy()
    l_ref[MEMBER] += dl
    ref = dataclasses.replace(ref, sigma=G4, approach=(Surface.NONE,) * 4, l_ref=l_ref)
    prob, _ = build_problem(nodes, lengths, ref, np.zeros(25), cfg, forces=forces, force_limit=fmax)
    return prob


def _forces(value: float) -> np.ndarray:
    f = np.full(21, -10.0)
    f[MEMBER] = value
    return f


def test_guard_scale_ramps_between_start_and_full() -> None:
    cfg = ControllerConfig()  # start 0.85, full 0.95
    f = np.array([0.0, -0.80, 0.85, -0.90, 0.95, -0.98, 1.2]) * FMAX
    assert np.allclose(load_guard_scale(f, FMAX, cfg), [1, 1, 1, 0.5, 0, 0, 0])
    # the plan's limit wins; <= 0 falls back to the configured one
    assert load_guard_scale(np.array([-0.9 * 100.0]), 100.0, cfg)[0] == pytest.approx(0.5)
    other = cfg.replace(member_force_limit=100.0)
    assert load_guard_scale(np.array([-90.0]), 0.0, other)[0] == pytest.approx(0.5)


@pytest.mark.parametrize("sign", [-1.0, 1.0])
def test_box_blocks_only_the_loading_direction(sign: float) -> None:
    cfg = ControllerConfig()
    rng = np.random.default_rng(11)
    lengths = rng.uniform(0.50, 0.58, 21)
    lo0, hi0 = input_box(lengths, cfg)
    f = _forces(sign * 0.98 * FMAX)
    lo, hi = input_box(lengths, cfg, forces=f, force_limit=FMAX)
    others = np.arange(25) != MEMBER
    assert np.array_equal(lo[others], lo0[others]) and np.array_equal(hi[others], hi0[others])
    if sign < 0:  # compression: no extension, shortening (unloading) untouched
        assert hi[MEMBER] == 0.0 and lo[MEMBER] == lo0[MEMBER] < 0.0
    else:  # tension: no shortening, extension untouched
        assert lo[MEMBER] == 0.0 and hi[MEMBER] == hi0[MEMBER] > 0.0
    # below the start of the ramp nothing changes
    lo1, hi1 = input_box(lengths, cfg, forces=_forces(sign * 0.8 * FMAX), force_limit=FMAX)
    assert np.array_equal(lo1, lo0) and np.array_equal(hi1, hi0)


def test_box_never_empty() -> None:
    cfg = ControllerConfig()
    rng = np.random.default_rng(12)
    for _ in range(200):
        lengths = rng.uniform(0.4650, 0.6240, 21)  # across both stroke ends
        f = rng.uniform(-1.5, 1.5, 21) * FMAX
        lo, hi = input_box(lengths, cfg, forces=f, force_limit=FMAX)
        assert np.all(lo <= 0.0) and np.all(hi >= 0.0)


@pytest.mark.parametrize("name", ["pg", "rf", "ps"])
def test_member_at_098_fmax_in_compression_is_not_pushed_harder(plan: StepPlan, name: str) -> None:
    """The reference asks MEMBER to extend by 5 mm (a saturating demand) while it carries
    0.98 F_max in compression: every formulation solves, and none extends it."""
    cfg = ControllerConfig(controller=name)
    ctrl = make_controller(name, cfg, plan.primitives)
    free = ctrl.solve(_problem(plan, cfg, +0.005))
    prob = _problem(plan, cfg, +0.005, forces=_forces(-0.98 * FMAX))
    res = make_controller(name, cfg, plan.primitives).solve(prob)
    assert res.status == "PROXQP_SOLVED"
    assert res.data.max_violation(res.x) <= 1e-6
    assert res.member_rates[MEMBER] <= ATOL
    assert np.all(res.u >= prob.lo - ATOL) and np.all(res.u <= prob.hi + ATOL)
    if name == "pg":  # the unguarded PG-QP does push (the premise; rf ignores l_ref, ps B)
        assert free.member_rates[MEMBER] > 0.5 * cfg.member_rate_limit


def test_guarded_member_may_still_unload(plan: StepPlan) -> None:
    name = "pg"  # the formulation that follows l_ref member by member
    cfg = ControllerConfig(controller=name)
    shorten = _problem(plan, cfg, -0.005, forces=_forces(-0.98 * FMAX))
    res = make_controller(name, cfg, plan.primitives).solve(shorten)
    assert res.member_rates[MEMBER] < -0.5 * cfg.member_rate_limit  # relieves the compression
    # tension: shortening blocked, extending (unloading) allowed
    pull = make_controller(name, cfg, plan.primitives).solve(
        _problem(plan, cfg, -0.005, forces=_forces(+0.98 * FMAX))
    )
    assert pull.member_rates[MEMBER] >= -ATOL


@pytest.mark.parametrize("name", ["pg", "ps", "rf"])
def test_random_loads_every_formulation_feasible_and_guarded(plan: StepPlan, name: str) -> None:
    cfg = ControllerConfig(controller=name)
    ctrl = make_controller(name, cfg, plan.primitives)
    rng = np.random.default_rng(13)
    nodes, lengths = plan.nominal.nodes, plan.nominal.lengths
    seq = Sequencer(plan, cfg)
    robot = KinematicTruss(nodes, lengths, G4)
    for _ in range(20):
        ref = seq.reference_at(int(rng.integers(seq.n_knots)), float(rng.uniform()), robot.state())
        ref = dataclasses.replace(
            ref,
            sigma=G4,
            approach=(Surface.NONE,) * 4,
            l_ref=lengths + rng.normal(scale=0.005, size=21),
        )
        f = rng.uniform(-0.8, 0.8, 21) * FMAX
        hot = rng.choice(21, size=5, replace=False)
        f[hot] = rng.choice([-1.0, 1.0], size=5) * rng.uniform(0.95, 1.1, 5) * FMAX
        prob, _ = build_problem(nodes, lengths, ref, np.zeros(25), cfg, forces=f, force_limit=FMAX)
        res = ctrl.solve(prob)
        assert res.data.max_violation(res.x) <= 1e-6
        # no member at >= force_guard_full * F_max moves toward more load (tol: solver eps)
        ldot = res.member_rates
        assert np.all(ldot[hot] * np.sign(f[hot]) >= -1e-7)


def test_filter_passes_commanded_motion_and_attenuates_noise() -> None:
    cfg = ControllerConfig()  # tau 1 s at 50 Hz
    filt = MeasurementFilter(cfg)
    rng = np.random.default_rng(14)
    rate = np.linspace(-0.005, 0.005, 21)
    l0 = np.full(21, 0.54)
    sigma = 2e-4
    errs, ferrs = [], []
    for k in range(2000):
        true = l0 + k * cfg.dt * rate
        meas = true + rng.normal(scale=sigma, size=21)
        s = TrussStateSample(
            stamp=k * cfg.dt,
            nodes=np.zeros((9, 3)),
            lengths=meas,
            forces=np.full(21, -40.0) + rng.normal(size=21),
        )
        out = filt.update(s, rate)
        if k > 200:
            errs.append(out.lengths - true)
            ferrs.append(out.forces + 40.0)
    e = np.asarray(errs)
    a = filt.alpha
    assert float(np.std(ferrs)) == pytest.approx(np.sqrt(a / (2.0 - a)), rel=0.1)  # 1 N noise
    assert abs(float(np.mean(e))) < 1e-5  # no lag behind the commanded ramp
    expected = sigma * np.sqrt(a / (2.0 - a))
    assert float(np.std(e)) == pytest.approx(expected, rel=0.1)
    assert float(np.std(e)) < 0.3 * sigma


def test_filter_corrects_a_command_mismatch_and_restarts() -> None:
    cfg = ControllerConfig()
    filt = MeasurementFilter(cfg)
    nodes = np.zeros((9, 3))
    n = int(5 * cfg.state_filter_time_constant / cfg.dt)
    for k in range(n):  # the member stands still although 5 mm/s is commanded (stall)
        out = filt.update(TrussStateSample(k * cfg.dt, nodes, np.full(21, 0.5)), np.full(21, 0.005))
    # steady-state bias of the estimate: dt*v*(1-a)/a, about tau * v
    assert np.all(np.abs(out.lengths - 0.5) < 1.5 * cfg.state_filter_time_constant * 0.005)
    # a stamp going back (sim reset) restarts from the raw measurement
    out = filt.update(TrussStateSample(0.0, nodes, np.full(21, 0.6)), np.zeros(21))
    assert np.array_equal(out.lengths, np.full(21, 0.6))
    # tau = 0: the raw measurement
    raw = MeasurementFilter(cfg.replace(state_filter_time_constant=0.0))
    s = TrussStateSample(0.0, nodes, np.full(21, 0.55), forces=np.full(21, 3.0))
    assert raw.update(s, np.ones(21)) is s


def test_config_validation_and_yaml() -> None:
    with pytest.raises(ConfigError, match="force_guard_start"):
        ControllerConfig(force_guard_start=0.95, force_guard_full=0.9)
    with pytest.raises(ConfigError):
        ControllerConfig(state_filter_time_constant=-0.1)
    cfg = load_config(default_config_path())
    assert cfg.force_guard_start < cfg.force_guard_full <= 1.0
    assert cfg.state_filter_time_constant > 0.0 and cfg.member_force_limit == FMAX


def test_loop_applies_the_plans_force_limit(plan: StepPlan) -> None:
    """Through ControllerCore: the plan's member_force_limit and the measured forces reach the
    box (member 15 at 0.98 * the plan's limit in compression is not extended)."""
    core = ControllerCore(ControllerConfig(controller="pg"))
    limit = 30.0
    core.set_plan(dataclasses.replace(plan, member_force_limit=limit))
    robot = KinematicTruss(plan.nominal.nodes, plan.nominal.lengths, G4)
    for k in range(60):
        s = robot.state()
        f = np.full(21, -5.0)
        f[MEMBER] = -0.98 * limit
        s = dataclasses.replace(s, stamp=k * 0.02, forces=f)
        core.feed_state(s, k * 0.02)
        out = core.tick(k * 0.02)
        assert out.status.fault_code == 0, out.status.fault_text
        assert out.result is not None and out.result.member_rates[MEMBER] <= ATOL
        robot.step(np.r_[out.command.member_rates, out.command.wheel_speeds], 0.02)
