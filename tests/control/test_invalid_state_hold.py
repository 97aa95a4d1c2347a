"""The controller acts on a hardware state only while its estimate is valid: the pose, or the
contact of a wheel the current segment acts on, flagged invalid for more than
invalid_state_periods cycles stops every actuator (hold) without advancing the plan; valid
flags again resume it.  A short invalid spell (up to the limit) does not stop it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from geotruss_control.config import ControllerConfig
from geotruss_control.controller_core import ControllerCore, Fault, invalid_reason
from geotruss_control.kinematic_robot import KinematicTruss
from geotruss_core.step_plan import SOURCE_NONE, StepPlan


def _run(core: ControllerCore, robot: KinematicTruss, t: float, n: int, **flags: object):
    """n cycles with the state's flags overridden by ``flags``; the last output and the time."""
    dt = core.config.dt
    out = None
    for _ in range(n):
        core.feed_state(dataclasses.replace(robot.state(), **flags), t)
        out = core.tick(t)
        robot.step(np.r_[out.command.member_rates, out.command.wheel_speeds], dt)
        t += dt
    return out, t


@pytest.mark.parametrize(
    "flags",
    [
        {"pose_valid": False},
        {"wheel_valid": np.array([True, False, True, True])},
        {"source_pose": SOURCE_NONE},
    ],
    ids=["pose", "active_wheel", "pose_not_provided"],
)
def test_invalid_state_for_more_than_n_periods_holds(plan: StepPlan, flags: dict) -> None:
    cfg = ControllerConfig(invalid_state_periods=4)
    core = ControllerCore(cfg)
    core.set_plan(plan)
    robot = KinematicTruss(plan.nominal.nodes, plan.nominal.lengths)
    out, t = _run(core, robot, 0.0, 20)
    assert not out.command.stop and np.any(out.command.member_rates != 0.0)
    # up to N invalid cycles: still acting
    out, t = _run(core, robot, t, 4, **flags)
    assert not out.command.stop and out.status.fault_code == Fault.NONE
    # the (N+1)-th: every actuator stopped, the reason named, the plan not advanced
    seq = core._plan.sequencer  # noqa: SLF001 - the segment phase while held
    tau = seq._tau  # noqa: SLF001
    out, t = _run(core, robot, t, 1, **flags)
    assert out.command.stop and out.status.fault_code == Fault.BAD_STATE
    assert "holding" in out.status.fault_text
    assert not np.any(out.command.member_rates) and not np.any(out.command.wheel_speeds)
    out, t = _run(core, robot, t, 30, **flags)
    assert out.command.stop and seq._tau == tau  # noqa: SLF001 - the plan did not advance
    # valid again: tracking resumes at once
    core2 = ControllerCore(cfg)
    core2.set_plan(plan)
    out, t = _run(core2, robot, t, 6, **flags)
    assert out.command.stop
    out, t = _run(core2, robot, t, 1)
    assert not out.command.stop and out.status.fault_code == Fault.NONE


def test_only_the_wheels_the_segment_acts_on_count() -> None:
    """invalid_reason looks at the pose and at the given wheels only."""
    from geotruss_core.step_plan import TrussStateSample
    from geotruss_core.truss.geometry import nominal_nodes

    q = nominal_nodes()
    state = TrussStateSample(0.0, q, np.zeros(21), wheel_valid=np.array([1, 0, 1, 1], bool))
    assert invalid_reason(state, (0, 2, 3)) == ""
    assert "wheel(s) [1]" in invalid_reason(state, (0, 1, 2, 3))
    assert invalid_reason(dataclasses.replace(state, pose_valid=False), ()) == "pose invalid"


def test_active_wheels_of_a_segment_that_lifts_one(plan: StepPlan) -> None:
    """A wheel lifted at the segment's start and at its target is not acted on."""
    from geotruss_control.sequencer import Sequencer
    from geotruss_core.truss.contact import Surface

    seq = Sequencer(plan, ControllerConfig())
    assert seq.active_wheels() == (0, 1, 2, 3)  # before the first update
    robot = KinematicTruss(plan.nominal.nodes, plan.nominal.lengths)
    seq.update(robot.state())
    lifted = tuple(Surface.GROUND if w != 1 else Surface.NONE for w in range(4))
    seq._surf_s = lifted  # noqa: SLF001 - a segment from a knot that lifts FR ...
    kn = seq.knots[0]
    seq.knots = (dataclasses.replace(kn, surfaces=lifted), *seq.knots[1:])  # ... to one too
    assert seq.active_wheels() == (0, 2, 3)


def test_the_plan_does_not_start_on_an_invalid_state(plan: StepPlan) -> None:
    """The first segment starts at the first state the sequencer sees: an invalid one (e.g. a
    bridge's FK shape before its estimator has a pose) stops at once and does not start it."""
    core = ControllerCore(ControllerConfig(invalid_state_periods=5))
    core.set_plan(plan)
    robot = KinematicTruss(plan.nominal.nodes, plan.nominal.lengths)
    out, t = _run(core, robot, 0.0, 1, pose_valid=False)
    assert out.command.stop and out.status.fault_code == Fault.BAD_STATE
    assert not core._plan.sequencer.started  # noqa: SLF001
    out, _ = _run(core, robot, t, 1)
    assert not out.command.stop and core._plan.sequencer.started  # noqa: SLF001
