"""The per-cycle shortcuts of the control loop against the direct computations they stand for.

- the measured task outputs computed once per cycle and handed to the sequencer and the QP give
  the same reference and QP as each computing them itself;
- the sequencer's reuse of the last reference's task outputs for the next lag check;
- the support rows' no-separation rows taken from the residual's normal rows (against the einsum
  n_w^T K[w]);
- the input box, the task-velocity saturation and the slack block with np.clip / slack_matrix.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from geotruss_control.config import ControllerConfig
from geotruss_control.kinematic_robot import KinematicTruss
from geotruss_control.qp import make_controller
from geotruss_control.qp_problem import (
    build_problem,
    input_box,
    load_guard_scale,
    task_velocity_reference,
)
from geotruss_control.sequencer import Sequencer
from geotruss_control.support_constraints import N_SLACK, N_SUPPORT_ROWS, build_support
from geotruss_control.task_error import POSITION_ROWS, ROTATION_ROWS, task_error
from geotruss_core.step_plan import StepPlan
from geotruss_core.truss.contact import Surface
from geotruss_core.truss.geometry import DEFAULT_PARAMS as P
from geotruss_core.truss.geometry import N_MEMBERS
from geotruss_core.truss.tasks import input_map, task_outputs

G, W, N = Surface.GROUND, Surface.WALL, Surface.NONE
SIGMAS = [(G, G, G, G), (G, N, G, G), (N, N, G, G), (W, W, G, G), (N, N, N, N)]


def _states(plan: StepPlan, rng: np.random.Generator, n: int) -> list:
    """Robot states near random knots (deformed, moved off the knot)."""
    knots = [k for ph in plan.phases for k in ph.knots]
    out = []
    for _ in range(n):
        k = knots[rng.integers(len(knots))]
        robot = KinematicTruss(k.nodes + rng.normal(scale=0.002, size=(9, 3)), k.lengths, (G,) * 4)
        out.append(robot.state())
    return out


def test_shared_measured_outputs_change_nothing(plan: StepPlan, config: ControllerConfig) -> None:
    rng = np.random.default_rng(3)
    for st in _states(plan, rng, 10):
        a = Sequencer(plan, config)
        b = Sequencer(plan, config)
        for _ in range(5):  # a few cycles: the reference advances, the lag check runs
            ra = a.update(st)
            rb = b.update(st, task_outputs(st.nodes))
            assert ra.note == rb.note and ra.tau == rb.tau and ra.knot == rb.knot
            for f in ("l_ref", "nodes_ref", "y_ref", "ydot_ff"):
                assert np.array_equal(getattr(ra, f), getattr(rb, f))
            u_prev = rng.normal(scale=1e-3, size=25)
            pa, _ = build_problem(st.nodes, st.lengths, ra, u_prev, config)
            pb, _ = build_problem(
                st.nodes, st.lengths, rb, u_prev, config, P, None, 0.0, task_outputs(st.nodes)
            )
            assert np.array_equal(pa.task_error, pb.task_error)
            assert np.array_equal(pa.ydot_star, pb.ydot_star)
        y = task_outputs(st.nodes)
        assert np.array_equal(
            task_error(st.nodes, ra.y_ref, ra.nodes_ref),
            task_error(st.nodes, ra.y_ref, ra.nodes_ref, P, y),
        )


def test_reused_reference_outputs_are_the_outputs_of_the_reference(
    plan: StepPlan, config: ControllerConfig
) -> None:
    """The sequencer reuses the last cycle's reference (l_ref, nodes_ref, y_ref) for the lag
    check: each reference is the segment's interpolation at its tau with y_ref =
    task_outputs(nodes_ref), and the returned arrays are the caller's own."""
    seq = Sequencer(plan, config)
    other = Sequencer(plan, config)
    st = _states(plan, np.random.default_rng(4), 1)[0]
    for _ in range(20):
        ref = seq.update(st)
        l_ref, p_ref = seq._interp(ref.tau)
        assert np.array_equal(ref.l_ref, l_ref) and np.array_equal(ref.nodes_ref, p_ref)
        assert np.array_equal(ref.y_ref, task_outputs(ref.nodes_ref))
        assert np.array_equal(ref.ydot_ff, other.update(st).ydot_ff)
        for a in (ref.l_ref, ref.nodes_ref, ref.y_ref, ref.ydot_ff):
            a[...] = np.nan  # must not reach the next cycle


@pytest.mark.parametrize("sigma", SIGMAS, ids=lambda s: "".join(x.name[0] for x in s))
def test_support_rows_match_the_einsum_formulation(
    plan: StepPlan, config: ControllerConfig, sigma: tuple[Surface, ...]
) -> None:
    rng = np.random.default_rng(5)
    approach = tuple(W if s == N and w < 2 else N for w, s in enumerate(sigma))
    for st in _states(plan, rng, 5):
        imap = input_map(st.nodes, sigma)
        sup = build_support(st.nodes, imap, sigma, approach, config)
        assert sup.A.shape == (N_SUPPORT_ROWS, 25) and sup.slack_of_row.shape == (28,)
        kmat = imap.K.reshape(-1, 3, 25)
        rows = imap.contacts
        assert rows is not None
        for k, w in enumerate(rows.wheels):
            sep = 2 * 12 + w
            np.testing.assert_array_equal(sup.A[sep], rows.frames[k, 0] @ kmat[rows.nodes[k]])
        # the slack block of the QP is -E of the support rows
        ctrl = make_controller("pg", config, plan.primitives)
        prob, _ = build_problem(
            st.nodes, st.lengths, _ref_with(plan, config, st, sigma), np.zeros(25), config
        )
        d = ctrl.formulate(prob)
        np.testing.assert_array_equal(d.C[:, 25:], -prob.support.slack_matrix())
        assert d.C.shape == (N_SUPPORT_ROWS, 25 + N_SLACK)


def _ref_with(plan: StepPlan, config: ControllerConfig, st, sigma):
    ref = Sequencer(plan, config).update(st)
    return dataclasses.replace(ref, sigma=sigma, approach=(N,) * 4)


def test_input_box_and_saturation_match_np_clip(config: ControllerConfig) -> None:
    rng = np.random.default_rng(6)
    cfg = config
    dt, vmax = cfg.dt, cfg.member_rate_limit
    lmin, lmax = P.length_min + cfg.stroke_margin, P.length_max - cfg.stroke_margin
    for _ in range(50):
        ln = rng.uniform(P.length_min - 0.001, P.length_max + 0.001, N_MEMBERS)
        f = rng.uniform(-60.0, 60.0, N_MEMBERS)
        lo, hi = input_box(ln, cfg, P, f, 54.0)
        ref_lo = np.clip((lmin - ln) / dt, -vmax, 0.0)
        ref_hi = np.clip((lmax - ln) / dt, 0.0, vmax)
        cap = vmax * load_guard_scale(f, 54.0, cfg)
        ref_hi[f < 0.0] = np.minimum(ref_hi[f < 0.0], cap[f < 0.0])
        ref_lo[f > 0.0] = np.maximum(ref_lo[f > 0.0], -cap[f > 0.0])
        assert np.array_equal(lo[:N_MEMBERS], ref_lo) and np.array_equal(hi[:N_MEMBERS], ref_hi)
        assert np.all(lo[N_MEMBERS:] == -cfg.wheel_speed_limit)
        f0, f1 = cfg.force_guard_start * 54.0, cfg.force_guard_full * 54.0
        np.testing.assert_array_equal(
            load_guard_scale(f, 54.0, cfg), np.clip((f1 - np.abs(f)) / (f1 - f0), 0.0, 1.0)
        )
        err = rng.normal(scale=0.05, size=12)
        ff = rng.normal(scale=0.01, size=12)
        corr = cfg.task_gain * err
        corr[POSITION_ROWS] = np.clip(
            corr[POSITION_ROWS], -cfg.task_correction_max, cfg.task_correction_max
        )
        corr[ROTATION_ROWS] = np.clip(
            corr[ROTATION_ROWS], -cfg.angular_correction_max, cfg.angular_correction_max
        )
        assert np.array_equal(task_velocity_reference(err, ff, cfg), ff + corr)
