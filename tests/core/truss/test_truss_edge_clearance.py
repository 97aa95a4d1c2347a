"""Member-to-step-edge clearance: the tube of a member keeps its radius from the step edge along
its whole length, where the sample points alone let a segment cut the corner."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import geotruss_core.truss.constraints as constraints
from geotruss_core.truss.constraints import (
    EDGE_CLEARANCE_CAP,
    MEMBER_CLEARANCE,
    clearance_inequalities,
    edge_clearance,
)
from geotruss_core.truss.contact import Surface
from geotruss_core.truss.geometry import FL, FR, MB, MEMBERS, RL, nominal_nodes

H, WALL = 0.195, 0.30
RHO = MEMBER_CLEARANCE
MEMBER_INDEX = {(int(i), int(j)): e for e, (i, j) in enumerate(MEMBERS)}
SEVEN_SAMPLES = tuple(k / 8 for k in range(1, 8))  # the rows between which an axis cuts


def _member_through(offset: np.ndarray, f_corner: float) -> np.ndarray:
    """Nodes with member RL-MB along (0.4, 0, 0.4) m, the point at fraction ``f_corner`` at the
    step corner plus ``offset`` (x, z) [m]."""
    p = nominal_nodes().copy()
    u = np.array([0.4, 0.0, 0.4])
    c = np.array([WALL + offset[0], 0.0, H + offset[1]])
    p[RL] = c - f_corner * u
    p[MB] = c + (1.0 - f_corner) * u
    return p


def _distance(clear: float) -> float:
    """Signed corner-to-axis distance [m] from the clearance expression (distance - rho)."""
    return float(clear) + RHO


def _samples_clear(p: np.ndarray) -> bool:
    """The 7-sample check of the same member (box norm, exact max)."""
    for f in SEVEN_SAMPLES:
        x = (1 - f) * p[RL, 0] + f * p[MB, 0]
        z = (1 - f) * p[RL, 2] + f * p[MB, 2]
        if max(WALL - x - RHO, z - H - RHO) < 0.0:
            return False
    return True


def test_axis_through_the_corner_between_samples_is_caught() -> None:
    """The axis passes through the edge halfway between the samples at 0.5 and 0.625: every
    sample is clear (the box norm at 25 mm > 20 mm), the edge clearance is -rho."""
    p = _member_through(np.zeros(2), 0.5625)
    assert _samples_clear(p)
    assert edge_clearance(p, RL, MB, H, WALL, np.maximum) == pytest.approx(-RHO, abs=1e-6)


@pytest.mark.parametrize("gap", [-0.01, -0.001, 0.005, 0.019, 0.021, 0.05])
def test_signed_distance_of_an_axis_near_the_edge(gap: float) -> None:
    """The axis passes ``gap`` from the edge along the normal (-1, 1) / sqrt 2 (negative: on
    the block's side, cutting the corner): the expression gives the signed distance back, so
    a member cutting the corner is told to move up and back, not further into the block."""
    n = np.array([-1.0, 1.0]) / np.sqrt(2.0)
    p = _member_through(gap * n, 0.5625)
    clear = edge_clearance(p, RL, MB, H, WALL, np.maximum)
    assert _distance(clear) == pytest.approx(gap, abs=1e-6)
    assert (clear >= 0.0) == (gap >= RHO)


def test_continuous_where_a_member_stops_crossing_the_corner() -> None:
    """RL rises through the top's height in front of the wall: RL-MB stops being a member that
    could cut the corner; the clearance does not jump."""
    p = _member_through(np.array([-0.03, 0.03]), 0.5625)
    vals = []
    for z in H + np.array([-1e-7, 1e-7]):
        q = p.copy()
        q[RL, 2] = z
        vals.append(edge_clearance(q, RL, MB, H, WALL, np.maximum))
    assert vals[0] == pytest.approx(vals[1], abs=1e-6)


def test_beyond_the_segment_the_nearest_end_counts() -> None:
    """The corner lies beyond MB on the axis' extension: the distance is to MB, not the line."""
    p = _member_through(np.zeros(2), 1.05)  # the member ends 0.05 of its length before the corner
    end = np.hypot(p[MB, 0] - WALL, p[MB, 2] - H)
    assert _distance(edge_clearance(p, RL, MB, H, WALL, np.maximum)) == pytest.approx(end, abs=1e-6)


def test_member_along_y_has_finite_derivatives() -> None:
    """FL-FR is a point in x-z: the clearance is the point's distance, with finite gradients."""
    q = ca.SX.sym("q", 27)
    pos = ca.reshape(q, 3, 9).T
    expr = edge_clearance(pos, FL, FR, H, WALL, ca.fmax)
    f = ca.Function("f", [q], [expr, ca.jacobian(expr, q), ca.hessian(expr, q)[0]])
    p = nominal_nodes().copy()
    p[FL, 0] = p[FR, 0] = WALL - 0.03
    p[FL, 2] = p[FR, 2] = H + 0.03
    val, jac, hess = (np.asarray(v, dtype=float) for v in f(p.reshape(-1)))
    d = np.hypot(0.03, 0.03)
    assert _distance(float(val.item())) == pytest.approx(d, abs=1e-6)
    assert np.all(np.isfinite(jac)) and np.all(np.isfinite(hess))


def test_casadi_and_numpy_agree() -> None:
    """The NLP's expression (ca.fmax clamp) and the membership test's (np.maximum) are equal."""
    rng = np.random.default_rng(1)
    q = ca.SX.sym("q", 27)
    pos = ca.reshape(q, 3, 9).T
    f = ca.Function("f", [q], [edge_clearance(pos, RL, MB, H, WALL, ca.fmax)])
    for _ in range(50):
        p = nominal_nodes() + rng.normal(0.0, 0.2, (9, 3))
        ref = edge_clearance(p, RL, MB, H, WALL, np.maximum)
        assert float(f(p.reshape(-1))) == pytest.approx(ref, abs=1e-12)


def test_far_from_the_edge_the_row_is_constant() -> None:
    """The nominal truss on the ground 0.3 m before the wall: every member's edge clearance is
    the cap, with no gradient (IPOPT's path is the one without the row)."""
    q = ca.SX.sym("q", 27)
    pos = ca.reshape(q, 3, 9).T
    p = nominal_nodes().copy()
    p[:, 0] += WALL - 0.3 - p[FL, 0]
    for i, j in ((RL, MB), (FL, FR), (FL, MB)):
        expr = edge_clearance(pos, i, j, H, WALL, ca.fmax)
        f = ca.Function("f", [q], [expr, ca.jacobian(expr, q)])
        val, jac = (np.asarray(v, dtype=float) for v in f(p.reshape(-1)))
        assert float(val.item()) == EDGE_CLEARANCE_CAP
        assert np.all(jac == 0.0)


def test_the_edge_rows_are_added_only_when_switched_on(monkeypatch: pytest.MonkeyPatch) -> None:
    """Off by default (the planner's NLP and membership test as without it); switched on,
    one row per member, and the membership test rejects a member through the corner."""
    p = _member_through(np.zeros(2), 0.5625)
    surfaces = (Surface.NONE,) * 4
    rows = clearance_inequalities(p, surfaces, H, WALL, 0.0925, np.maximum)
    assert not any("edge" in label for label, _ in rows)
    monkeypatch.setattr(constraints, "MEMBER_EDGE_CLEARANCE", True)
    rows = clearance_inequalities(p, surfaces, H, WALL, 0.0925, np.maximum)
    edge = {label: v for label, v in rows if "edge" in label}
    assert len(edge) == len(MEMBERS)
    assert edge[f"member {MEMBER_INDEX[(RL, MB)]} clear of step edge"] < 0.0
