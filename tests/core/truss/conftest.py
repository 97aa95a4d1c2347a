"""Shared fixtures of the truss-model tests (plain pytest, no rclpy).

The expensive objects (a planned step, the two wall-support solves) are built once per pytest run.
Numerical helpers (finite differences, configurations) live in ``truss_helpers.py`` beside this
file.
"""

from __future__ import annotations

import numpy as np
import pytest
from truss_helpers import SupportConfig

from geotruss_core.truss.contact import PHASE_SURFACES, ContactPhase
from geotruss_core.truss.kinematics import member_lengths
from geotruss_planner.planning.core import PlannerOptions, SolvedPlan, plan_source

PLAN_HEIGHT = 0.10  # m: the paper's source height; the lowest tested step
FRONT_WALL_HEIGHT = 0.20  # m: the front wall support is load-admissible here at mu = 0.8
REAR_WALL_FRICTION = 1.5  # the rear wall support solved from the P3 endpoint needs mu > 0.8


@pytest.fixture(scope="session")
def plan010() -> SolvedPlan:
    """plan_source at 0.10 m (about 3 s)."""
    return plan_source(PLAN_HEIGHT)


@pytest.fixture(scope="session")
def start_config(plan010: SolvedPlan) -> SupportConfig:
    """GROUND: the start (nominal at the wall), all wheels on the ground."""
    p = plan010.start
    return SupportConfig(
        "GROUND start",
        p,
        member_lengths(p),
        PHASE_SURFACES[ContactPhase.GROUND],
        PLAN_HEIGHT,
        ContactPhase.GROUND,
    )


@pytest.fixture(scope="session")
def front_wall_config() -> SupportConfig:
    """FRONT_WALL solved with support_configuration_targets from the start, at 0.20 m."""
    from geotruss_core.truss.outcomes import start_nodes
    from geotruss_planner.feasibility import solve_wall_configuration

    opt = PlannerOptions()
    start = start_nodes(opt.wall_x)
    l_nom = member_lengths(start)
    sol, info = solve_wall_configuration(
        ContactPhase.FRONT_WALL, FRONT_WALL_HEIGHT, start, l_nom, l_nom, opt
    )
    if not info.success:
        pytest.fail(f"front wall support solve failed at {FRONT_WALL_HEIGHT} m: {info.attempts}")
    return SupportConfig(
        "FRONT_WALL",
        sol.nodes,
        sol.lengths,
        PHASE_SURFACES[ContactPhase.FRONT_WALL],
        FRONT_WALL_HEIGHT,
        ContactPhase.FRONT_WALL,
        friction=opt.friction,
    )


@pytest.fixture(scope="session")
def rear_wall_config(plan010: SolvedPlan) -> SupportConfig:
    """REAR_WALL solved from the P3 endpoint of plan010 with friction 1.5."""
    from geotruss_planner.feasibility import solve_wall_configuration

    opt = PlannerOptions(friction=REAR_WALL_FRICTION)
    p3 = plan010.phases[2].endpoint.solution
    l_nom = member_lengths(plan010.start)
    sol, info = solve_wall_configuration(
        ContactPhase.REAR_WALL, PLAN_HEIGHT, p3.nodes, p3.lengths, l_nom, opt
    )
    if not info.success:
        pytest.fail(f"rear wall support solve failed at {PLAN_HEIGHT} m: {info.attempts}")
    return SupportConfig(
        "REAR_WALL",
        sol.nodes,
        sol.lengths,
        PHASE_SURFACES[ContactPhase.REAR_WALL],
        PLAN_HEIGHT,
        ContactPhase.REAR_WALL,
        friction=REAR_WALL_FRICTION,
    )


@pytest.fixture(scope="session")
def planned_configs(plan010: SolvedPlan) -> list[SupportConfig]:
    """Every knot of plan010 whose solve succeeded, with its support surfaces."""
    out = []
    for ph in plan010.phases:
        for i, k in enumerate(ph.knots):
            if k.solution.success:
                sol = k.solution
                out.append(
                    SupportConfig(
                        f"{ph.name}[{i}]",
                        sol.nodes,
                        sol.lengths,
                        k.spec.surfaces,
                        PLAN_HEIGHT,
                        ph.contact_phase,
                    )
                )
    assert len(out) >= 10, "too few solved knots in the 0.10 m plan to test on"
    return out


@pytest.fixture(scope="session")
def three_point_config(planned_configs: list[SupportConfig]) -> SupportConfig:
    """A 3-point support knot (one wheel lifted) of plan010."""
    from geotruss_core.truss.contact import Surface

    for c in planned_configs:
        if sum(s != Surface.NONE for s in c.surfaces) == 3:
            return c
    pytest.fail("no 3-point support knot in the 0.10 m plan")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)
