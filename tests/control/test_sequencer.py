"""Sequencer: plan validation, reachable reference, hold on a missing contact, finish."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from geotruss_control.config import ControllerConfig
from geotruss_control.controller_core import ControllerCore, Fault
from geotruss_control.errors import PlanError
from geotruss_control.kinematic_robot import KinematicTruss
from geotruss_control.plan_checks import validate_plan
from geotruss_control.sequencer import FINISHED_PHASE, Sequencer, SequencerMode
from geotruss_core.step_plan import Configuration, StepPlan
from geotruss_core.truss.contact import Surface


def _with_phase(plan: StepPlan, p: int, **changes) -> StepPlan:
    phases = list(plan.phases)
    phases[p] = dataclasses.replace(phases[p], **changes)
    return dataclasses.replace(plan, phases=tuple(phases))


def _bad_plans(plan: StepPlan) -> dict[str, StepPlan]:
    nan_knot = Configuration(plan.phases[0].knots[0].nodes, plan.phases[0].knots[0].lengths)
    object.__setattr__(nan_knot, "lengths", np.full(21, np.nan))
    short = Configuration(plan.phases[0].knots[0].nodes, plan.phases[0].knots[0].lengths)
    object.__setattr__(short, "lengths", np.zeros(20))
    far = Configuration(plan.phases[1].knots[0].nodes, plan.phases[1].knots[0].lengths + 0.2)
    moved = Configuration(
        plan.phases[1].knots[0].nodes + 0.0, plan.phases[1].knots[0].lengths + 0.005
    )
    return {
        "four phases": dataclasses.replace(plan, phases=plan.phases[:4]),
        "progress length": _with_phase(plan, 0, knot_progress=np.array([1.0])),
        "progress order": _with_phase(plan, 2, knot_progress=np.array([0.7, 0.5])),
        "progress nan": _with_phase(plan, 2, knot_progress=np.array([0.5, np.nan])),
        "no knots": _with_phase(plan, 3, knots=(), knot_progress=np.zeros(0), knot_surfaces=()),
        "surfaces count": _with_phase(plan, 1, knot_surfaces=((1, 1, 1, 1),)),
        "surface value": _with_phase(plan, 1, knot_surfaces=((1, 1, 1, 9), (1, 1, 1, 1))),
        "nan lengths": _with_phase(plan, 0, knots=(nan_knot, plan.phases[0].knots[1])),
        "21 lengths": _with_phase(plan, 0, knots=(short, plan.phases[0].knots[1])),
        "stroke": _with_phase(plan, 1, knots=(far, plan.phases[1].knots[1])),
        "closure": _with_phase(plan, 1, knots=(moved, plan.phases[1].knots[1])),
        "name": _with_phase(plan, 4, name="P5"),
    }


def test_valid_plan_accepted(plan: StepPlan) -> None:
    validate_plan(plan)
    assert Sequencer(plan, ControllerConfig()).n_knots == 10


def test_bad_plans_rejected_previous_kept(plan: StepPlan) -> None:
    core = ControllerCore(ControllerConfig())
    core.set_plan(plan)
    robot = KinematicTruss(plan.nominal.nodes, plan.nominal.lengths)
    for name, bad in _bad_plans(plan).items():
        with pytest.raises(PlanError) as info:
            validate_plan(bad)
        assert str(info.value), name
        with pytest.raises(PlanError):
            core.set_plan(bad)
        assert core.plan is plan, name  # last good plan kept
        core.feed_state(robot.state(), 0.0)
        out = core.tick(0.0)
        assert out.status.fault_code == Fault.BAD_PLAN, name
        assert out.status.fault_text == core.plan_error != ""
        assert not out.command.stop  # still tracking the previous plan
    core.set_plan(plan)
    core.feed_state(robot.state(), 0.02)
    assert core.tick(0.02).status.fault_code == Fault.NONE


def test_bad_plan_without_good_one_stops(plan: StepPlan) -> None:
    core = ControllerCore(ControllerConfig())
    robot = KinematicTruss(plan.nominal.nodes, plan.nominal.lengths)
    core.feed_state(robot.state(), 0.0)
    out = core.tick(0.0)
    assert out.status.fault_code == Fault.NO_PLAN and out.command.stop
    with pytest.raises(PlanError):
        core.set_plan(_bad_plans(plan)["four phases"])
    out = core.tick(0.0)
    assert out.status.fault_code == Fault.BAD_PLAN and out.command.stop


def test_reference_is_reachable(plan: StepPlan) -> None:
    cfg = ControllerConfig()
    seq = Sequencer(plan, cfg)
    robot = KinematicTruss(plan.nominal.nodes, plan.nominal.lengths)
    prev = None
    for _ in range(200):
        ref = seq.update(robot.state())
        if prev is not None:
            step = np.max(np.abs(ref.l_ref - prev))
            assert step <= cfg.reference_rate_fraction * cfg.member_rate_limit * cfg.dt + 1e-12
        prev = ref.l_ref
        # the robot follows the reference exactly (ideal servos, kinematic body)
        u = np.zeros(25)
        u[:21] = (ref.l_ref - robot.lengths) / cfg.dt
        robot.step(u, cfg.dt)


def test_holds_until_required_contact(plan: StepPlan) -> None:
    """P1's endpoint asks for FR on TOP; the robot stays on the ground: hold and approach."""
    lifted = ((1, 0, 1, 1), (1, 3, 1, 1))
    held = _with_phase(plan, 0, knot_surfaces=lifted)
    cfg = ControllerConfig()
    core = ControllerCore(cfg)
    core.set_plan(held)
    robot = KinematicTruss(plan.nominal.nodes, plan.nominal.lengths)
    t = 0.0
    out = None
    for _ in range(1500):
        core.feed_state(robot.state(), t)
        out = core.tick(t)
        assert out.status.fault_code == Fault.NONE
        robot.step(np.r_[out.command.member_rates, out.command.wheel_speeds], cfg.dt)
        t += cfg.dt
        if out.reference.mode == SequencerMode.HOLDING:
            break
    assert out is not None and out.reference.mode == SequencerMode.HOLDING
    ref = out.reference
    assert ref.knot == 1 and ref.plan_phase == 0 and ref.tau == 1.0
    assert "FR expected on TOP, measured GROUND" in ref.note
    # the status says why it holds, in note: not a fault, fault_text stays empty
    assert out.status.note == ref.note and out.status.note.startswith("holding at knot 1")
    assert out.status.fault_code == Fault.NONE and out.status.fault_text == ""
    assert ref.approach == (Surface.NONE, Surface.TOP, Surface.NONE, Surface.NONE)
    assert ref.sigma[1] == Surface.NONE  # not a support while the contact is missing
    assert "FR approach TOP" in out.result.data.row_names[24 + 1]
    # holds: the knot does not advance while the contact stays missing
    for _ in range(20):
        core.feed_state(robot.state(), t)
        out = core.tick(t)
        t += cfg.dt
        assert out.reference.knot == 1 and out.reference.mode == SequencerMode.HOLDING
    # the contact is measured (debounced over 2 cycles): the sequencer goes on
    robot.surfaces = (Surface.GROUND, Surface.TOP, Surface.GROUND, Surface.GROUND)
    for _ in range(cfg.contact_debounce_cycles + 2):
        core.feed_state(robot.state(), t)
        out = core.tick(t)
        t += cfg.dt
    assert out.reference.knot == 2 and out.reference.mode == SequencerMode.TRACKING


def test_finishes_after_restoration(plan: StepPlan) -> None:
    cfg = ControllerConfig()
    core = ControllerCore(cfg)
    core.set_plan(plan)
    robot = KinematicTruss(plan.nominal.nodes, plan.nominal.lengths)
    t = 0.0
    phases = []
    for _ in range(1500):
        core.feed_state(robot.state(), t)
        out = core.tick(t)
        phases.append(out.status.plan_phase)
        if out.reference.finished:
            break
        robot.step(np.r_[out.command.member_rates, out.command.wheel_speeds], cfg.dt)
        t += cfg.dt
    assert out.reference.finished and out.status.plan_phase == FINISHED_PHASE
    assert not out.command.stop and not np.any(out.command.member_rates)
    assert phases == sorted(phases) and set(phases) == {0, 1, 2, 3, 4, 5}
    assert core.run.tracking_error_max < 1e-3
    final = plan.phases[-1].knots[-1]
    assert np.max(np.abs(robot.lengths - final.lengths)) < cfg.knot_length_tolerance
