"""The physical QP of one control cycle (eq. qp): model, input box, task reference, cost data.

Decision and limits
-------------------
u = [ldot (21) m/s, omega (4) rad/s] (eq. control).  Every controller keeps, in this order,

- the **input box** lo <= u <= hi: |ldot_i| <= member_rate_limit, |omega_j| <= wheel_speed_limit,
  intersected with the stroke over one step l_min + m <= l + dt ldot <= l_max - m (m the stroke
  margin).  A member already measured beyond a stroke end (sensor noise) is not driven further
  out: that side of its bound becomes zero instead of an infeasible positive rate.  The **load
  guard** narrows the same box: a member whose (filtered) |force| is above
  force_guard_start * F_max may move in the direction that raises its load only at a rate that
  ramps down to zero at force_guard_full * F_max (see :func:`input_box` for the physics); the
  other direction keeps its bound, so lo <= 0 <= hi and the box stays non-empty;
- the **support inequalities** A_sigma u <= b_sigma + xi, xi >= 0 (:mod:`.support_constraints`).

Cost (the weights are explained in :mod:`geotruss_control.config`)::

    ||G_sigma u - ydot*||_Q^2 + w_P ||(l - l_ref)/dt + ldot||^2 + ||u - u_prev||_S^2 + rho ||xi||^2


:func:`build_problem` evaluates the truss model at the measured state and returns a
:class:`QPProblem`; the formulations in :mod:`geotruss_control.qp` turn it into solver data.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    N_INPUTS,
    N_MEMBERS,
    FloatArray,
    TrussModelError,
    TrussParams,
)
from geotruss_core.truss.tasks import N_TASK, InputMap, input_map

from .config import ControllerConfig
from .errors import ControlError
from .sequencer import Reference
from .support_constraints import SupportConstraints, build_support
from .task_error import ROTATION_ROWS, task_error

__all__ = [
    "QPProblem",
    "build_problem",
    "input_box",
    "load_guard_scale",
    "task_velocity_reference",
]


@dataclass(frozen=True)
class QPProblem:
    """The physical QP of one cycle (eq. qp), independent of the formulation.

    dt [s]; G: (12, 25) G_sigma; ydot_star: (12,) [m/s | rad/s]; Q: (12,) diagonal weights;
    lengths, l_ref: (21,) [m] measured lengths and the reference at the end of this cycle;
    u_prev: (25,) previous command; lo, hi: (25,) input box (rates and stroke over one step);
    support: the support rows; task_error: (12,) reference minus measured outputs (rows 3-5 a
    rotation vector [rad]); tracking_error: ||l - l_ref||_inf [m].
    """

    dt: float
    G: FloatArray
    ydot_star: FloatArray
    Q: FloatArray
    lengths: FloatArray
    l_ref: FloatArray
    u_prev: FloatArray
    lo: FloatArray
    hi: FloatArray
    support: SupportConstraints
    task_error: FloatArray
    tracking_error: float
    model_ms: float = 0.0


def load_guard_scale(
    forces: FloatArray, force_limit: float, config: ControllerConfig
) -> FloatArray:
    """Fraction (21,) in [0, 1] of the member-rate limit left in each member's loading direction.

    1 while |F_i| <= force_guard_start * F_max, 0 from force_guard_full * F_max on, linear in
    between.  ``force_limit`` F_max [N]; <= 0 takes ``config.member_force_limit``.
    """
    fmax = force_limit if force_limit > 0.0 else config.member_force_limit
    f0, f1 = config.force_guard_start * fmax, config.force_guard_full * fmax
    ramp = (f1 - np.abs(np.asarray(forces, dtype=float))) / (f1 - f0)
    return np.minimum(np.maximum(ramp, 0.0), 1.0)  # np.clip(ramp, 0, 1) without its overhead


def input_box(
    lengths: FloatArray,
    config: ControllerConfig,
    params: TrussParams = DEFAULT_PARAMS,
    forces: FloatArray | None = None,
    force_limit: float = 0.0,
) -> tuple[FloatArray, FloatArray]:
    """(lo, hi) (25,) of u: rate limits intersected with the stroke over one control step and,
    given the member ``forces`` (21,) [N, tension +], the load guard.

    Load guard.  A member's actuator does work P_i = -F_i ldot_i on the structure: extending a
    member in compression (F_i < 0, ldot_i > 0) or shortening one in tension pushes against its
    load.  In the statically indeterminate support (four wheels, redundant members) that is also
    the direction that raises the load: for a linear elastic truss the force a member's own
    length change induces in itself is dF_i = -k_ii dl_i with k_ii >= 0, the diagonal of the
    positive semidefinite stiffness seen by that actuator (k_ii = 0 where the truss follows the
    change as a mechanism: there the guard only withholds motion).  So near F_max that direction is
    bounded by :func:`load_guard_scale` * member_rate_limit (hi_i for compression, -lo_i for
    tension); the unloading direction is untouched.  Applied in the box, it is the same limit
    for pg, rf and ps (which maps the box into its 21 member-rate rows).  ``force_limit`` F_max
    [N] (<= 0: ``config.member_force_limit``).
    """
    dt = config.dt
    vmax, wmax = config.member_rate_limit, config.wheel_speed_limit
    lmin = params.length_min + config.stroke_margin
    lmax = params.length_max - config.stroke_margin
    lo = np.empty(N_INPUTS)
    hi = np.empty(N_INPUTS)
    # np.clip(x, a, b) as np.minimum(np.maximum(x, a), b): the same values, a fraction of the
    # call overhead (lengths are finite: checked with the state)
    lo_m = np.minimum(np.maximum((lmin - lengths) / dt, -vmax), 0.0)
    hi_m = np.minimum(np.maximum((lmax - lengths) / dt, 0.0), vmax)
    if forces is not None:
        f = np.asarray(forces, dtype=float)
        if f.shape != (N_MEMBERS,) or not np.isfinite(f).all():
            raise ControlError(f"member forces must be a finite (21,) array, got {f.shape}")
        fmax = force_limit if force_limit > 0.0 else config.member_force_limit
        if float(np.abs(f).max()) > config.force_guard_start * fmax:  # else: cap = vmax
            cap = vmax * load_guard_scale(f, force_limit, config)
            # compression (F < 0): the loading direction is extension, tension: shortening
            hi_m = np.where(f < 0.0, np.minimum(hi_m, cap), hi_m)
            lo_m = np.where(f > 0.0, np.maximum(lo_m, -cap), lo_m)
    lo[:N_MEMBERS] = lo_m
    hi[:N_MEMBERS] = hi_m
    lo[N_MEMBERS:] = -wmax
    hi[N_MEMBERS:] = wmax
    return lo, hi


def task_velocity_reference(
    err: FloatArray, ydot_ff: FloatArray, config: ControllerConfig
) -> FloatArray:
    """ydot* = ydot_ff + sat(k_y * e_y) (12,).

    e_y: reference task outputs (of the interpolated reference configuration) minus the measured
    ones, rows 3-5 the rotation vector from the measured to the reference body orientation.
    The proportional part is clipped per row at task_correction_max [m/s] (position and span
    rows) and angular_correction_max [rad/s] (body rate rows).  The feed-forward is the velocity
    of the reference along the current knot segment (zero while the sequencer holds).
    """
    lim = np.full(N_TASK, config.task_correction_max)  # POSITION_ROWS
    lim[ROTATION_ROWS] = config.angular_correction_max  # the other three rows
    corr = np.minimum(np.maximum(config.task_gain * err, -lim), lim)  # np.clip, less overhead
    return ydot_ff + corr


def build_problem(
    nodes: FloatArray,
    lengths: FloatArray,
    reference: Reference,
    u_prev: FloatArray,
    config: ControllerConfig,
    params: TrussParams = DEFAULT_PARAMS,
    forces: FloatArray | None = None,
    force_limit: float = 0.0,
    measured_outputs: FloatArray | None = None,
) -> tuple[QPProblem, InputMap]:
    """Evaluate the model at the measured state and assemble the physical QP of one cycle.

    ``forces`` (21,) [N] enable the load guard of the input box (F_max = ``force_limit``, or
    ``config.member_force_limit`` when <= 0); None leaves it out.  ``measured_outputs`` (12,)
    may pass ``task_outputs(nodes, params)`` when the caller has it already (the sequencer
    evaluated them this cycle); None computes them.
    """
    t0 = time.perf_counter()
    try:
        imap = input_map(nodes, reference.sigma, params)
        support = build_support(nodes, imap, reference.sigma, reference.approach, config, params)
        err = task_error(nodes, reference.y_ref, reference.nodes_ref, params, measured_outputs)
    except TrussModelError as exc:
        raise ControlError(f"truss model evaluation failed: {exc}") from exc
    ydot_star = task_velocity_reference(err, reference.ydot_ff, config)
    lengths = np.asarray(lengths, dtype=float)
    lo, hi = input_box(lengths, config, params, forces, force_limit)
    prob = QPProblem(
        dt=config.dt,
        G=imap.G,
        ydot_star=ydot_star,
        Q=np.asarray(config.task_weights),
        lengths=lengths,
        l_ref=reference.l_ref,
        u_prev=np.asarray(u_prev, dtype=float),
        lo=lo,
        hi=hi,
        support=support,
        task_error=err,
        tracking_error=float(np.abs(lengths - reference.l_ref).max()),
        model_ms=(time.perf_counter() - t0) * 1e3,
    )
    return prob, imap
