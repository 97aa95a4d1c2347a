"""Task-achievement ratio alpha* (eq. global_map) for the three input modes."""

from __future__ import annotations

import numpy as np
import pytest
from truss_helpers import SupportConfig

from geotruss_core.truss.contact import PHASE_SURFACES, ContactPhase
from geotruss_core.truss.geometry import FL, FR, RL, RR, nominal_nodes
from geotruss_core.truss.kinematics import forward_kinematics, member_lengths, place_on_ground
from geotruss_core.truss.tasks import InputMode, task_achievement

MODES = (InputMode.WHEEL, InputMode.SHAPE, InputMode.AUGMENTED)


def _alphas(nodes: np.ndarray, phase: ContactPhase) -> dict[InputMode, float]:
    return {m: task_achievement(nodes, phase, m) for m in MODES}


def test_alpha_bounds_and_augmented_dominates(request: pytest.FixtureRequest) -> None:
    """alpha* in [0, 1]; the augmented inputs contain both single-mode input sets, so their
    alpha* is at least either one's."""
    configs = [
        request.getfixturevalue(n)
        for n in ("start_config", "front_wall_config", "rear_wall_config")
    ]
    planned: list[SupportConfig] = request.getfixturevalue("planned_configs")
    configs.append(planned[-1])  # TOP (restoration endpoint)
    for c in configs:
        a = _alphas(c.nodes, c.phase)
        for m, v in a.items():
            assert -1e-9 <= v <= 1.0 + 1e-9, (c.name, m, v)
        assert a[InputMode.AUGMENTED] >= max(a[InputMode.WHEEL], a[InputMode.SHAPE]) - 1e-9


def test_wheel_drive_alone_does_the_ground_task() -> None:
    a = _alphas(nominal_nodes(), ContactPhase.GROUND)
    assert a[InputMode.WHEEL] == pytest.approx(1.0)
    assert a[InputMode.AUGMENTED] == pytest.approx(1.0)
    # members alone move the centre of mass forward, but slower than the task asks
    assert 0.0 < a[InputMode.SHAPE] < 1.0


@pytest.mark.parametrize("which", ["front_wall_config", "rear_wall_config"])
def test_at_the_wall_only_the_augmented_input_does_the_task(
    which: str, request: pytest.FixtureRequest
) -> None:
    """Shape only: held wheels pin their contact points, so the axle on the wall cannot rise
    (alpha* = 0).  Wheel only: a rigid truss with attitude held (within tasks.HOLD_BAND) can only
    translate, and the ground (or top) contacts forbid vertical translation, so only the
    attitude band is left (alpha* = HOLD_BAND-sized, < 0.1).  Together: alpha* > 0.5.
    (The paper's Table theory values are in docs/paper/paper_results.json.)"""
    c: SupportConfig = request.getfixturevalue(which)
    a = _alphas(c.nodes, c.phase)
    assert a[InputMode.SHAPE] == pytest.approx(0.0, abs=1e-9)
    assert a[InputMode.WHEEL] < 0.1
    assert a[InputMode.AUGMENTED] > 0.5


def _yawed_front_axle(dl: float) -> tuple[np.ndarray, float]:
    """Closed configuration on the ground with the front axle slightly yawed against the rear
    one: member 9 (FL-ML) changed by dl, forward kinematics, then placed on the ground."""
    p = nominal_nodes()
    ell = member_lengths(p)
    ell[9] += dl
    fk = forward_kinematics(ell, p)
    assert fk.success
    q = place_on_ground(fk.nodes, (FL, FR, RL, RR), float(p[FL, 2]))
    af, ar = q[FL] - q[FR], q[RL] - q[RR]
    ang = float(
        np.arccos(np.clip(af[:2] @ ar[:2] / np.linalg.norm(af[:2]) / np.linalg.norm(ar[:2]), -1, 1))
    )
    return q, ang


def test_wheel_alpha_exact_when_axles_parallel() -> None:
    q, ang = _yawed_front_axle(0.0)
    assert ang < 1e-9
    assert task_achievement(q, ContactPhase.GROUND, InputMode.WHEEL) == pytest.approx(1.0)


def test_wheel_alpha_continuous_under_tiny_axle_misalignment() -> None:
    q, ang = _yawed_front_axle(5e-4)
    assert 1e-6 < ang < 1e-2, ang
    assert q[FL, 2] == pytest.approx(q[RL, 2], abs=1e-3)
    assert task_achievement(q, ContactPhase.GROUND, InputMode.WHEEL) > 0.99


def test_ground_surfaces_default_to_the_phase() -> None:
    p = nominal_nodes()
    for m in MODES:
        explicit = task_achievement(
            p, ContactPhase.GROUND, m, surfaces=PHASE_SURFACES[ContactPhase.GROUND]
        )
        assert task_achievement(p, ContactPhase.GROUND, m) == pytest.approx(explicit)
