"""Solving the support configurations that no plan knot provides: the two wall supports and a
TOP support re-solved from a restoration endpoint outside its morphology set.

The wall-support solve follows the planner's source problem (fixed lateral wheel positions from
the initial configuration, l_ref = nominal lengths, the plan's eps_y on the targets).  When that
hard-target problem fails, it is re-solved with the targets as a penalty only (eps_y = inf);
then with the lateral wheel positions free.  Membership of M_{sigma,H} depends on neither the
target nor the stance, so each answer is still a wall support, but a "free" one is not reached
from the planned stance without a lateral re-stance (``SupportSolve.lateral`` says which).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from geotruss_core.truss.contact import ContactPhase, Surface
from geotruss_core.truss.geometry import DEFAULT_PARAMS, WHEEL_NODES, FloatArray, TrussParams
from geotruss_core.truss.outcomes import support_configuration_targets
from geotruss_core.truss.phase_solve import ConfigProblem, ConfigSolution, solve_configuration

from ..planning.core import PlannerOptions

#: Gravity scales a wall-support solve is re-solved at, each from the last success, once it has
#: found a configuration at the planner's beta_req (1.05): the configuration evaluated is the one
#: with the largest load margin found, so beta* reports the phase's load margin, not the bound.
LOAD_MARGIN_LADDER: tuple[float, ...] = (1.25, 1.5, 1.75, 2.0, 2.5, 3.0)

#: One solve attempt: (lateral "fixed"/"free", label, problem, initial (nodes (9, 3), lengths)).
Attempt = tuple[str, str, ConfigProblem, tuple[FloatArray, FloatArray]]


@dataclass(frozen=True)
class SupportSolve:
    """How a support configuration was solved: a wall support (solve_wall_configuration), or
    the TOP support re-solved from a restoration endpoint off its set (solve_top_configuration,
    mode "top re-solve")."""

    success: bool
    message: str
    mode: str  # "hard-target" (eps_y), "soft-target" (penalty), "free-lateral ..", "top re-solve"
    target_error: float  # m, max |y - y*|
    time_s: float
    attempts: tuple[str, ...]
    #: "fixed": the wheels keep the lateral positions of the configuration the solve started
    #: from (the planned stance); "free": found only with the lateral wheel positions free
    lateral: str = "fixed"
    #: the largest gravity scale the solve was asked to carry (LOAD_MARGIN_LADDER)
    beta_req: float = float("nan")


def fixed_lateral_positions(nodes: FloatArray, surfaces: tuple[Surface, ...]) -> FloatArray:
    """Lateral position y [m] per wheel in contact (NaN: the wheel is free), from ``nodes``."""
    y = np.full(len(WHEEL_NODES), np.nan)
    for w, n in enumerate(WHEEL_NODES):
        if surfaces[w] != Surface.NONE:
            y[w] = nodes[n, 1]
    return y


def _wall_problem(
    phase: ContactPhase,
    height: float,
    nodes0: FloatArray,
    l_nom: FloatArray,
    options: PlannerOptions,
    params: TrussParams,
) -> ConfigProblem:
    spec = support_configuration_targets(phase, height, options.wall_x, params)
    return ConfigProblem(
        surfaces=spec.surfaces,
        targets=spec.targets,
        height=height,
        wall_x=options.wall_x,
        q_ref=nodes0.reshape(-1),
        l_ref=np.asarray(l_nom, dtype=float),
        fixed_y=fixed_lateral_positions(nodes0, spec.surfaces),
        eps_y=options.eps_y,
        w_y=options.w_y,
        lam=options.lam,
        mu_q=options.mu_q,
        force_limit=options.force_limit,
        friction=options.friction,
    )


def _wall_attempts(
    prob: ConfigProblem,
    nodes0: FloatArray,
    init_lengths: FloatArray,
    alternatives: Sequence[tuple[str, FloatArray, FloatArray]],
) -> list[Attempt]:
    """The fixed-stance attempts (hard, then soft target), then the free-lateral ones from the
    start configuration and from each alternative."""
    free = np.full(len(WHEEL_NODES), np.nan)
    inits = [("", nodes0, np.asarray(init_lengths, dtype=float))]
    inits += [
        (f" from {lab}", np.asarray(n, dtype=float).reshape(9, 3), np.asarray(ell, dtype=float))
        for lab, n, ell in alternatives
    ]
    start = (inits[0][1], inits[0][2])
    tries: list[Attempt] = [
        ("fixed", "hard-target", prob, start),
        ("fixed", "soft-target", replace(prob, eps_y=float("inf")), start),
    ]
    for lab, n, ell in inits:
        loose = replace(prob, fixed_y=free, q_ref=n.reshape(-1))
        tries += [
            ("free", f"free-lateral hard-target{lab}", loose, (n, ell)),
            (
                "free",
                f"free-lateral soft-target{lab}",
                replace(loose, eps_y=float("inf")),
                (n, ell),
            ),
        ]
    return tries


def _raise_load_margin(
    chosen: ConfigProblem, sol: ConfigSolution, params: TrussParams
) -> tuple[ConfigSolution, float]:
    """Re-solve at each gravity scale of LOAD_MARGIN_LADDER from the last success while IPOPT
    still solves; the last success and the scale it carries."""
    beta_req = chosen.beta_req
    for b in LOAD_MARGIN_LADDER:
        cand = solve_configuration(
            replace(chosen, beta_req=b), (sol.nodes, sol.lengths), params=params
        )
        if not cand.success:
            break
        sol, beta_req = cand, b
    return sol, beta_req


def solve_wall_configuration(
    phase: ContactPhase,
    height: float,
    init_nodes: FloatArray,
    init_lengths: FloatArray,
    l_nom: FloatArray,
    options: PlannerOptions,
    params: TrussParams = DEFAULT_PARAMS,
    *,
    alternatives: Sequence[tuple[str, FloatArray, FloatArray]] = (),
) -> tuple[ConfigSolution, SupportSolve]:
    """Wall-support configuration (FRONT_WALL or REAR_WALL) at ``height``.

    The problem is the planner's source problem for the targets of
    :func:`~geotruss_core.truss.outcomes.support_configuration_targets`: q_ref and fixed_y
    from ``init_nodes``, l_ref = ``l_nom``, eps_y = options.eps_y.  Attempts, first success
    wins (each recorded in ``SupportSolve.attempts``):

    1. the wheels keep the lateral positions of ``init_nodes`` (the stance the plan reached),
       targets within eps_y ("hard-target"), then as a penalty only ("soft-target");
    2. the same with the lateral wheel positions free ("free-lateral ..."), from ``init_nodes``
       and then from each of ``alternatives`` (label, nodes (9, 3), lengths (21,));
    3. from the solution, the same problem at each gravity scale of LOAD_MARGIN_LADDER in turn
       while IPOPT solves it: the returned configuration has the largest load margin found.

    Membership of M_{sigma,H} does not depend on the targets or on the lateral stance: a
    configuration found in step 2 is a wall support of the phase, but not one the planned
    stance reaches without a lateral re-stance (``SupportSolve.lateral`` says which).
    """
    nodes0 = np.asarray(init_nodes, dtype=float).reshape(9, 3)
    prob = _wall_problem(phase, height, nodes0, l_nom, options, params)
    t0 = time.perf_counter()
    attempts: list[str] = []
    sol: ConfigSolution | None = None
    lateral, mode, chosen = "fixed", "hard-target", prob
    for lat, label, pr, init in _wall_attempts(prob, nodes0, init_lengths, alternatives):
        cand = solve_configuration(pr, init, params=params)
        attempts.append(f"{label}: {cand.message}")
        if sol is None or cand.success:
            sol, lateral, mode, chosen = cand, lat, label, pr
        if cand.success:
            break
    assert sol is not None
    beta_req = prob.beta_req
    if sol.success:
        sol, beta_req = _raise_load_margin(chosen, sol, params)
        attempts.append(f"load margin: beta_req {beta_req:g}")
    info = SupportSolve(
        sol.success,
        sol.message,
        mode,
        float(sol.target_error),
        time.perf_counter() - t0,
        tuple(attempts),
        lateral,
        beta_req,
    )
    return sol, info


def solve_top_configuration(
    height: float,
    init_nodes: FloatArray,
    init_lengths: FloatArray,
    l_nom: FloatArray,
    options: PlannerOptions,
    params: TrussParams = DEFAULT_PARAMS,
) -> tuple[ConfigSolution, SupportSolve]:
    """TOP support configuration solved directly at ``height``: all four wheels on the top, the
    lengths as close to ``l_nom`` as the stance allows, from ``init_nodes`` (9, 3) /
    ``init_lengths`` (21,) (the restoration endpoint), the wheels first at their lateral
    positions there, then free.  Used when the restoration endpoint itself is not in M: a plan
    that failed before it ends near but not on a TOP configuration (a closure residual of a few
    micrometres is enough).  Membership does not depend on how the plan got there."""
    surfaces = (Surface.TOP, Surface.TOP, Surface.TOP, Surface.TOP)
    nodes0 = np.asarray(init_nodes, dtype=float).reshape(9, 3)
    prob = ConfigProblem(
        surfaces=surfaces,
        targets=(),
        height=height,
        wall_x=options.wall_x,
        q_ref=nodes0.reshape(-1),
        l_ref=np.asarray(l_nom, dtype=float),
        fixed_y=fixed_lateral_positions(nodes0, surfaces),
        lam=options.lam,
        mu_q=options.mu_q,
        force_limit=options.force_limit,
        friction=options.friction,
    )
    t0 = time.perf_counter()
    attempts: list[str] = []
    init = (nodes0, np.asarray(init_lengths, dtype=float))
    sol = solve_configuration(prob, init, params=params)
    attempts.append(f"top re-solve: {sol.message}")
    lateral = "fixed"
    if not sol.success:
        free = replace(prob, fixed_y=np.full(len(WHEEL_NODES), np.nan))
        cand = solve_configuration(free, init, params=params)
        attempts.append(f"top re-solve, free lateral: {cand.message}")
        if cand.success:
            sol, lateral = cand, "free"
    info = SupportSolve(
        sol.success,
        sol.message,
        "top re-solve",
        0.0,
        time.perf_counter() - t0,
        tuple(attempts),
        lateral,
        prob.beta_req,
    )
    return sol, info
