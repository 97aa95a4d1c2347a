"""Execution checks and plan-against-execution of geotruss_recording.execution."""

from __future__ import annotations

import numpy as np
import pytest

from geotruss_core.truss.geometry import DEFAULT_PARAMS, nominal_nodes
from geotruss_recording import execution


def _diag(
    t: np.ndarray, slip: np.ndarray, hold: float = 0.0, geo: float = 0.0, con: float = 0.0
) -> np.ndarray:
    d = np.zeros((t.size, execution.DIAG_LEN))
    d[:, 0] = t
    d[:, execution.DIAG_SLIP] = slip
    d[-1, 22] = hold
    d[:, 43] = geo
    d[:, 49] = con
    return d


def test_slip_is_summed_per_wheel_per_plan_phase_and_bounded() -> None:
    t = np.linspace(0.0, 10.0, 51)
    slip = np.zeros((t.size, 4))
    slip[:, 3] = 0.00098 * t  # RR slides 0.98 mm/s, the others hold
    st = np.linspace(0.0, 10.0, 501)
    ph = np.where(st < 4.0, 0, np.where(st < 9.0, 1, 5))
    out = execution.execution_checks(diag=_diag(t, slip), status_t=st, plan_phase=ph, t_start=0.0)
    p1 = out["sideways_slip_m"]["P1_front_right_seating"]
    p2 = out["sideways_slip_m"]["P2_front_left_seating"]
    assert p1["RR"] == pytest.approx(0.00392, abs=1e-5) and p1["FL"] == 0.0
    assert p2["RR"] == pytest.approx(0.0049, abs=1e-5)
    assert out["checks"]["sideways_slip"]  # 4.9 mm: under the 5 mm bound
    assert out["restoration_finished"] and out["passed"]
    slip[:, 3] = 0.0012 * t
    out = execution.execution_checks(diag=_diag(t, slip), status_t=st, plan_phase=ph, t_start=0.0)
    assert not out["passed"] and "RR" in out["failures"][0]


def test_holding_limit_penetration_and_an_unfinished_restoration_fail() -> None:
    t = np.linspace(0.0, 10.0, 11)
    st = np.linspace(0.0, 10.0, 101)
    ph = np.where(st < 5.0, 3, 4)  # never finished
    out = execution.execution_checks(
        diag=_diag(t, np.zeros((11, 4)), hold=0.1, geo=0.002, con=0.001),
        status_t=st,
        plan_phase=ph,
        t_start=0.0,
    )
    assert not out["checks"]["restoration"]
    assert not out["checks"]["holding_limit"]
    assert not out["checks"]["penetration"]
    assert not out["passed"]
    missing = execution.execution_checks(diag=None, status_t=st, plan_phase=ph, t_start=0.0)
    assert not missing["passed"]


def test_planned_wheel_loads_carry_the_weight_and_axle_yaw_reads_the_turn() -> None:
    p = DEFAULT_PARAMS
    nodes = nominal_nodes(p)
    loads = execution.planned_wheel_loads(nodes, (1, 1, 1, 1), p, p.member_force_max, p.friction)
    assert float(loads.sum()) == pytest.approx(p.total_mass * p.gravity, rel=1e-6)
    assert np.all(loads > 0.0)
    a = np.radians(10.0)
    rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    yaw = np.degrees(execution.axle_yaw(nodes @ rz.T))
    np.testing.assert_allclose(yaw, [10.0, 10.0], atol=1e-9)
