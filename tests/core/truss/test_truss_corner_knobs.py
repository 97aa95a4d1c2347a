"""The step-corner settings of the planner and the knobs of scripts/diag_step_corner.py: member
clearance rows closer than the tube's diameter and each cell kept on its side of the shared
triangle (both on by default), the member clearance margins (axle members and the others
apart), the bound on an axle's turn between knots, and the number of knots over which a lifted
wheel crosses the edge (off by default)."""

from __future__ import annotations

import numpy as np
import pytest

import geotruss_core.truss.constraints as constraints
import geotruss_core.truss.outcomes as outcomes
from geotruss_core.truss.contact import Surface
from geotruss_core.truss.geometry import FL, FR, MEMBERS, WHEEL_AXLE_MEMBER, nominal_nodes
from geotruss_core.truss.kinematics import member_lengths
from geotruss_core.truss.phase_solve import ConfigProblem, PointTarget, solve_configuration

G = Surface.GROUND


def test_the_margins_widen_the_axles_and_the_other_members_apart(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    assert constraints.MEMBER_CLEARANCE_MARGIN == constraints.AXLE_CLEARANCE_MARGIN == 0.0
    monkeypatch.setattr(constraints, "MEMBER_CLEARANCE_MARGIN", 0.01)
    monkeypatch.setattr(constraints, "AXLE_CLEARANCE_MARGIN", 0.003)
    for e in range(len(MEMBERS)):
        want = constraints.MEMBER_CLEARANCE + (0.003 if e in WHEEL_AXLE_MEMBER else 0.01)
        assert constraints.member_clearance(e) == pytest.approx(want)


def test_the_margin_moves_the_member_rows_by_its_size(monkeypatch: pytest.MonkeyPatch) -> None:
    start = outcomes.start_nodes(0.0)
    args = (start, (G, G, G, G), 0.10, 0.0, 0.0925, np.maximum)
    before = dict(constraints.clearance_inequalities(*args))
    monkeypatch.setattr(constraints, "MEMBER_CLEARANCE_MARGIN", 0.01)
    after = dict(constraints.clearance_inequalities(*args))
    # both terms of a step row (wall face, top face) lose the margin, so their max does too
    for e in range(len(MEMBERS)):
        label = f"member {e} at 0.50 clear of step"
        shift = 0.0 if e in WHEEL_AXLE_MEMBER else 0.01
        assert float(before[label]) - float(after[label]) == pytest.approx(shift, abs=1e-12)


def _front_turn(yaw_step: float) -> float:
    """Solve one rolling knot that asks FL 5 cm forward and FR 5 cm back (soft targets) from the
    approach stance; return the front axle's turn [rad]."""
    start = outcomes.start_nodes(0.30)
    targets = (
        PointTarget(FL, 0, float(start[FL, 0] + 0.05), soft=True),
        PointTarget(FR, 0, float(start[FR, 0] - 0.05), soft=True),
    )
    prob = ConfigProblem(
        surfaces=(G, G, G, G),
        targets=targets,
        height=0.10,
        wall_x=0.30,
        q_ref=start.reshape(-1),
        l_ref=member_lengths(start),
        fixed_y=start[[0, 1, 6, 7], 1],
        q_anchor=start.reshape(-1),
        trust_radius=0.24,
        rolling=True,
        axle_yaw_step=yaw_step,
    )
    sol = solve_configuration(prob, (start, member_lengths(start)), local=True)
    assert sol.success, sol.message
    a0, a1 = start[FL, :2] - start[FR, :2], sol.nodes[FL, :2] - sol.nodes[FR, :2]
    return float(abs(np.arctan2(a0[0] * a1[1] - a0[1] * a1[0], a0 @ a1)))


def test_an_axle_turns_no_more_than_its_bound_between_knots() -> None:
    free = _front_turn(float("inf"))
    assert free > np.radians(6.0), "the targets do not turn the axle: the test exercises nothing"
    bound = np.radians(3.0)
    assert _front_turn(bound) <= bound + 1e-6


@pytest.mark.parametrize("knots", [2, 5])
def test_a_lifted_wheel_crosses_the_edge_in_equal_steps(
    monkeypatch: pytest.MonkeyPatch, knots: int
) -> None:
    monkeypatch.setattr(outcomes, "LIFT_OVER_KNOTS", knots)
    start = outcomes.start_nodes(0.0)
    specs = outcomes.phase_knots(0, start, 0.15, 0.0)
    lifted = [s for s in specs if s.surfaces[1] == Surface.NONE]
    xs = [t.value for s in lifted for t in s.targets if t.axis == 0]
    zs = [t.value for s in lifted for t in s.targets if t.axis == 2]
    # lift-off, half-way up, up at the wall, then the crossing at constant height
    crossing = np.array(xs[2:])
    assert len(crossing) == knots + 1
    assert np.allclose(np.diff(crossing), np.diff(crossing)[0])
    assert np.allclose(zs[2:], zs[2])
    assert len(specs) == len(outcomes.UNLOAD_FRACTIONS) + knots + 4


def test_cell_side_rows_are_on_by_default_and_measure_the_distance_to_the_shared_plane(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    nominal = nominal_nodes()
    assert constraints.CELL_HEIGHT_MIN == pytest.approx(0.10)
    rows = dict(constraints.shape_inequalities(nominal, 0.0925))
    for node, _ in constraints.CELL_OUTER_NODES:
        assert float(rows[f"node {node} on its side of the shared triangle"]) == pytest.approx(
            0.40 - 0.10, abs=1e-9
        )
    monkeypatch.setattr(constraints, "CELL_HEIGHT_MIN", 0.0)
    assert not any(
        "shared triangle" in label for label, _ in constraints.shape_inequalities(nominal, 0.0925)
    )


def _corner_cut_rows(fraction: float) -> float:
    """The smallest step row of member RL-MB at its longest (0.6801 m), laid at 45 degrees in
    x-z with its axis through the step corner at ``fraction`` of its length from RL [m]."""
    height, wall, length = 0.195, 0.0, 0.6801
    corner = np.array([wall, 0.0, height])
    u = np.array([1.0, 0.0, 1.0]) / np.sqrt(2.0)
    pos = nominal_nodes()
    pos[6] = corner - fraction * length * u
    pos[5] = corner + (1.0 - fraction) * length * u
    rows = constraints.clearance_inequalities(pos, (G, G, G, G), height, wall, 0.0925, np.maximum)
    return min(float(v) for label, v in rows if label.startswith("member 16 at"))


def test_a_member_axis_through_the_corner_between_two_old_rows_fails_a_row(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # rows closer than the tube's diameter on the longest member
    spacing = np.diff((0.0, *constraints.MEMBER_SAMPLES, 1.0)).max() * 0.6801
    assert spacing < 2 * constraints.MEMBER_CLEARANCE
    # the corner half-way between the old rows at 3/8 and 4/8
    assert _corner_cut_rows(0.4375) < -0.005
    monkeypatch.setattr(constraints, "MEMBER_SAMPLES", tuple(k / 8 for k in range(1, 8)))
    assert _corner_cut_rows(0.4375) > 0.0, "the seven rows miss this cut: nothing is exercised"


def test_a_rear_cell_folded_through_the_shared_triangle_fails_its_rows(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(constraints, "CELL_HEIGHT_MIN", 0.10)
    q = nominal_nodes()
    a, b, c = (q[k] for k in constraints.SHARED_TRIANGLE)
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n)
    folded = q.copy()
    for k in (6, 7, 8):  # mirror the rear triangle through the shared plane
        folded[k] = q[k] - 2.0 * (n @ (q[k] - a)) * n
    rows = dict(constraints.cell_side_rows(folded))
    for k in (6, 7, 8):
        assert float(rows[f"node {k} on its side of the shared triangle"]) == pytest.approx(-0.50)
    for k in (0, 1, 2):
        assert float(rows[f"node {k} on its side of the shared triangle"]) == pytest.approx(0.30)


def test_cell_side_rows_agree_in_casadi_and_numpy() -> None:
    import casadi as ca

    rng = np.random.default_rng(3)
    q = nominal_nodes() + 0.03 * rng.standard_normal((9, 3))
    sym = ca.SX.sym("q", 9, 3)
    expr = ca.vertcat(*[e for _, e in constraints.cell_side_rows(sym)])
    f = ca.Function("rows", [sym], [expr])
    want = [float(v) for _, v in constraints.cell_side_rows(q)]
    assert np.allclose(np.asarray(f(q)).ravel(), want, atol=1e-12)


def test_changed_row_settings_and_rear_offset_build_another_nlp_and_stance(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The compiled NLPs and the approach stance are cached; a changed clearance setting or rear
    offset must not reuse what was built under the old one."""
    from geotruss_core.truss import phase_solve
    from geotruss_core.truss.geometry import DEFAULT_PARAMS, RL

    start = outcomes.start_nodes(0.0)
    prob = ConfigProblem(
        surfaces=(G, G, G, G),
        targets=(),
        height=0.10,
        wall_x=0.30,
        q_ref=start.reshape(-1),
        l_ref=member_lengths(start),
        fixed_y=start[[0, 1, 6, 7], 1],
    )
    rows = phase_solve._compiled(prob, DEFAULT_PARAMS)
    monkeypatch.setattr(constraints, "MEMBER_SAMPLES", tuple(k / 8 for k in range(1, 8)))
    monkeypatch.setattr(outcomes, "REAR_OFFSET", -0.21)
    seven = phase_solve._compiled(prob, DEFAULT_PARAMS)
    assert seven is not rows
    assert rows.lbg.size - seven.lbg.size == 2 * len(MEMBERS) * (23 - 7)
    assert outcomes.start_nodes(0.0)[RL, 1] == pytest.approx(start[RL, 1] + 0.06, abs=0.02)
    monkeypatch.undo()
    assert phase_solve._compiled(prob, DEFAULT_PARAMS) is rows
    np.testing.assert_array_equal(outcomes.start_nodes(0.0), start)
