"""Whatever it is commanded, the sim never lets a member leave its stroke or move faster than its
rated speed; the lead-screw member holds loads beyond its thrust (self-locking) and stalls when
moving would take more than F_max; bad commands and instabilities are handled.

"Move" is the actuator's motion (the integrated target of the screw).  The bar's measured length
also carries the elastic deflection of the member under load (|F| / member_kp, 0.18 mm at 54 N):
it is bounded here, and over any window longer than a few periods the bar's length change obeys
the rate limit up to twice that bound.
"""

from __future__ import annotations

import numpy as np
import pytest

from geotruss_core.step_plan import ActuatorCommandSample
from geotruss_sim import mjcf
from geotruss_sim.errors import SimError, SimInstabilityError
from geotruss_sim.scenarios import get_scenario
from geotruss_sim.sim import TrussSim

DT = 0.02  # s, control period
END_STOP_TOL = 5e-4  # m beyond the stroke the bar may be pressed (MuJoCo soft limit)


Command = tuple[np.ndarray, np.ndarray, bool]


def _run(sim: TrussSim, commands: list[Command]) -> dict[str, np.ndarray]:
    L, T, F = [], [], []
    for rates, wheels, stop in commands:
        sim.step(ActuatorCommandSample(sim.time, rates, wheels, stop), DT)
        s = sim.state()
        L.append(s.lengths)
        T.append(sim.diagnostics().targets)
        F.append(s.forces)
    return {"L": np.array(L), "T": np.array(T), "F": np.array(F)}


def _check(sim: TrussSim, out: dict[str, np.ndarray]) -> None:
    p = sim.params
    L, T, F = out["L"], out["T"], out["F"]
    # actuator motion: exactly inside the stroke and at most the rated speed
    assert T.min() >= p.length_min and T.max() <= p.length_max
    assert np.abs(np.diff(T, axis=0)).max() <= p.member_rate_max * DT + 1e-12
    # the bar: inside the stroke (end stops), and off its target only by elastic deflection
    assert L.min() >= p.length_min - END_STOP_TOL, L.min() - p.length_min
    assert L.max() <= p.length_max + END_STOP_TOL, L.max() - p.length_max
    kp = sim.options.member_kp
    dev = np.abs(L - T)
    assert np.all(dev <= np.abs(F) / kp + 3e-4), (dev - np.abs(F) / kp).max()
    # over 0.2 s windows the bar's length change obeys the rate limit (+ deflection swing)
    w = 10
    swing = 2.0 * (np.abs(F).max() / kp + 3e-4)
    assert np.abs(L[w:] - L[:-w]).max() <= p.member_rate_max * w * DT + swing


def test_random_and_extreme_commands_never_break_stroke_or_rate() -> None:
    sim = TrussSim(get_scenario("source"))
    sim.reset()
    rng = np.random.default_rng(0)
    mags = np.array([0.0, 1e-4, 0.0065, 0.01, 1.0, 1e9, np.inf, -np.inf, np.nan])
    cmds = []
    for k in range(2500):
        rates = rng.choice([-1.0, 1.0], 21) * rng.choice(mags, 21)
        wheels = rng.choice([-1.0, 1.0], 4) * rng.choice([0.0, 1.0, 4.0, 1e6, np.nan], 4)
        cmds.append((rates, wheels, bool(k % 97 == 0)))
    out = _run(sim, cmds)
    _check(sim, out)
    assert sim.diagnostics().bad_commands > 0  # the NaNs were replaced by 0, not applied


def test_driving_every_member_into_both_end_stops() -> None:
    sim = TrussSim(get_scenario("source"))
    sim.reset()
    p = sim.params
    full = p.stroke / p.member_rate_max
    n = int(1.2 * full / DT)
    for sign in (1.0, -1.0):
        cmds = [(np.full(21, sign * 10.0), np.zeros(4), False)] * n
        # the truss cannot reach every extreme (closure), but no member may leave its stroke
        out = _run(sim, cmds)
        _check(sim, out)


def test_actuator_speed_is_the_rated_speed_when_unloaded() -> None:
    # lifted off the ground: on it, widening the track slides the wheels along their axles
    # against friction (stick-slip), which is a load
    sim, _ = _floating_sim()
    p = sim.params
    r = np.zeros(21)
    r[0] = r[6] = 1.0  # both bottom members (track width), far above the rated speed
    out = _run(sim, [(r, np.zeros(4), False)] * 100)
    rate = np.diff(out["L"][20:, 0]) / DT
    assert rate.mean() == pytest.approx(p.member_rate_max, rel=0.03)
    assert rate.max() <= p.member_rate_max * 1.05


def _floating_sim(force_limit: float = 54.0) -> tuple[TrussSim, int]:
    """The robot 0.2 m above the ground without gravity, so applied forces are all the load."""
    sc = get_scenario("source").with_(member_force_limit=force_limit)
    sim = TrussSim(sc)
    sim.model.opt.gravity[:] = 0.0
    sim._gravity[:] = 0.0
    p = sim.start_nodes.copy()
    p[:, 2] += 0.2
    sim.place(p)
    return sim, 0  # member 0: FL-FR


def _pull(sim: TrussSim, member: int, tension: float) -> None:
    import mujoco

    from geotruss_core.truss.geometry import MEMBERS

    i, j = (int(v) for v in MEMBERS[member])
    p = sim.node_positions()
    u = (p[i] - p[j]) / np.linalg.norm(p[i] - p[j])
    for node, sign in ((i, 1.0), (j, -1.0)):
        b = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, mjcf.node_body(node))
        sim.data.xfrc_applied[b, :3] = sign * tension * u


def test_self_locking_member_holds_a_load_beyond_its_thrust() -> None:
    sim, e = _floating_sim()
    _pull(sim, e, 150.0)  # 150 N tension against a 54 N screw
    l0 = sim.state().lengths[e]
    hold = np.zeros(21)
    out = _run(sim, [(hold, np.zeros(4), False)] * 100)
    assert out["F"][-1, e] == pytest.approx(150.0, rel=0.05)  # tension +, read from the actuator
    assert abs(out["L"][-1, e] - l0) < 150.0 / sim.options.member_kp + 1e-4  # no backdriving
    # commanded to retract against the 150 N pull: it stalls and keeps holding
    r = np.zeros(21)
    r[e] = -sim.params.member_rate_max
    out = _run(sim, [(r, np.zeros(4), False)] * 100)
    assert abs(out["L"][-1, e] - out["L"][0, e]) < 2e-4
    assert sim.diagnostics().stall_time_s[e] > 1.9
    # extending (the load helps) is allowed
    out = _run(sim, [(-r, np.zeros(4), False)] * 50)
    assert out["L"][-1, e] - out["L"][0, e] > 0.8 * sim.params.member_rate_max * 49 * DT


def test_member_moves_against_a_load_below_its_thrust() -> None:
    sim, e = _floating_sim()
    _pull(sim, e, 40.0)
    r = np.zeros(21)
    r[e] = -sim.params.member_rate_max
    out = _run(sim, [(r, np.zeros(4), False)] * 100)
    assert out["L"][0, e] - out["L"][-1, e] > 0.9 * sim.params.member_rate_max * 99 * DT
    assert sim.diagnostics().stall_time_s[e] == 0.0
    assert np.abs(out["F"][10:, e]).max() < sim.params.member_force_max


def test_raised_force_limit_moves_against_the_same_load() -> None:
    sim, e = _floating_sim(force_limit=250.0)
    _pull(sim, e, 150.0)
    r = np.zeros(21)
    r[e] = -sim.params.member_rate_max
    out = _run(sim, [(r, np.zeros(4), False)] * 100)
    assert out["L"][0, e] - out["L"][-1, e] > 0.9 * sim.params.member_rate_max * 99 * DT


def test_stop_holds_members_and_brakes_wheels() -> None:
    sim = TrussSim(get_scenario("source"))
    sim.reset()
    go = (np.full(21, 0.005), np.full(4, 3.0), False)
    _run(sim, [go] * 50)
    out = _run(sim, [(np.full(21, 0.005), np.full(4, 3.0), True)] * 50)
    assert np.abs(np.diff(out["T"], axis=0)).max() == 0.0
    assert np.abs(sim.state().wheel_speeds).max() < 0.05


def test_wrong_command_shape_and_bad_duration_are_errors() -> None:
    sim = TrussSim(get_scenario("source"))
    with pytest.raises(SimError, match="21 member rates"):
        sim.step(ActuatorCommandSample(0.0, np.zeros(20), np.zeros(4)), DT)
    with pytest.raises(SimError, match="duration"):
        sim.step(ActuatorCommandSample.zero(), -1.0)


def test_a_bad_acceleration_raises_instead_of_silently_resetting() -> None:
    sim = TrussSim(get_scenario("source"))
    sim.reset()
    sim.data.qvel[0] = 1e30  # provoke MuJoCo's bad-acceleration auto-reset
    with pytest.raises(SimInstabilityError):
        sim.step(ActuatorCommandSample.zero(), DT)
