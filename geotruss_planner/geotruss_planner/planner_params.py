"""Parameters of the planner node (ROS-free schema; also read by ``geotruss-plan``)."""

from __future__ import annotations

from geotruss_core.param_schema import Param, Schema
from geotruss_core.truss.contact import GEOMETRIC_HEIGHT_LIMIT
from geotruss_core.truss.phase_solve import BARRIER_STRATEGIES

from .planning.core import RECOMPUTE_POLICIES, PlannerOptions

SCHEMA = Schema(
    "planner",
    {
        "source_height": Param(
            float,
            0.10,
            min=0.01,
            max=GEOMETRIC_HEIGHT_LIMIT,
            unit="m",
            description="source height H0 solved on start",
        ),
        "max_height": Param(
            float,
            0.46,
            min=0.01,
            max=GEOMETRIC_HEIGHT_LIMIT,
            unit="m",
            description="highest target accepted (beyond: rejected at once)",
        ),
        "step_distance": Param(
            float,
            0.0,
            min=-100.0,
            max=100.0,
            unit="m",
            description="x of the step wall in the world frame",
        ),
        "eps_y": Param(
            float,
            1e-3,
            min=1e-6,
            max=0.05,
            unit="m",
            description="target tolerance of the projection",
        ),
        "w_y": Param(float, 1.0e4, min=1e-6, max=1e9, description="source target weight"),
        "lam": Param(float, 1.0, min=1e-9, max=1e6, description="length regularisation"),
        "mu_q": Param(float, 1e-2, min=1e-9, max=1e6, description="gauge regularisation"),
        "proj_wq": Param(float, 1.0, min=1e-9, max=1e6, description="projection weight on q"),
        "proj_lam": Param(float, 1.0, min=1e-9, max=1e6, description="projection weight on l"),
        "recompute_policy": Param(
            str,
            "auto",
            choices=RECOMPUTE_POLICIES,
            description="what to do with a phase that fails projection",
        ),
        "member_force_limit": Param(
            float,
            54.0,
            min=1.0,
            max=1000.0,
            unit="N",
            description="member axial force limit in beta*",
        ),
        "friction": Param(float, 0.8, min=0.05, max=3.0, description="friction coefficient"),
        "support_distance": Param(
            float,
            0.035,
            min=0.0,
            max=0.2,
            unit="m",
            description="centre of mass inside a three-wheel support",
        ),
        "continuation_barrier": Param(
            str,
            "monotone",
            choices=BARRIER_STRATEGIES,
            description="IPOPT barrier strategy of source and Full solves",
        ),
        "compare_full": Param(bool, False, description="also run Full for every request"),
        "precompile": Param(
            bool,
            True,
            description="at start-up, build and run every NLP a "
            "projection uses (warm-up projections), not on the first request",
        ),
    },
)


def options_from(values: dict[str, object]) -> PlannerOptions:
    """PlannerOptions from checked parameter values."""
    return PlannerOptions(
        eps_y=float(values["eps_y"]),  # type: ignore[arg-type]
        w_y=float(values["w_y"]),  # type: ignore[arg-type]
        lam=float(values["lam"]),  # type: ignore[arg-type]
        mu_q=float(values["mu_q"]),  # type: ignore[arg-type]
        proj_wq=float(values["proj_wq"]),  # type: ignore[arg-type]
        proj_lam=float(values["proj_lam"]),  # type: ignore[arg-type]
        recompute_policy=str(values["recompute_policy"]),
        force_limit=float(values["member_force_limit"]),  # type: ignore[arg-type]
        friction=float(values["friction"]),  # type: ignore[arg-type]
        support_distance=float(values["support_distance"]),  # type: ignore[arg-type]
        continuation_barrier=str(values["continuation_barrier"]),
        wall_x=float(values["step_distance"]),  # type: ignore[arg-type]
    )
