"""The 50 Hz whole-body QP (eq. qp) and its two baselines, solved with proxsuite (dense).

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
- the **support inequalities** A_sigma u <= b_sigma + xi, xi >= 0 (:class:`SupportConstraints`).

Cost (the weights are explained in :mod:`geotruss_control.config`)::

    ||G_sigma u - ydot*||_Q^2 + w_P ||(l - l_ref)/dt + ldot||^2 + ||u - u_prev||_S^2 + rho ||xi||^2

Formulations (:data:`CONTROLLERS`):

- ``pg`` PG-QP: x = [u (25), xi (16)]; all terms.
- ``rf`` RF-QP: the same without the primitive-tracking term (w_P = 0); the task term still pulls
  toward the reference task outputs.
- ``ps`` PS-QP: the hard subspace ldot = B phidot: x = [phidot (4), omega (4), xi (16)],
  u = T x with T = blockdiag(B, I4); the member-rate box becomes 21 inequality rows on B phidot.

Support inequalities (inspectable: :class:`SupportConstraints` carries labels per row)
--------------------------------------------------------------------------------------
The truss model gives the least-squares body motion qdot = K u through the member rows
R qdot = ldot and the rolling rows A qdot = B_w omega of the supports sigma, and the
compatibility conditions C u = 0 (:func:`geotruss_core.truss.tasks.input_map`).  Rather than
bounding C u itself, whose basis (a left null space from an SVD) may rotate from one cycle to
the next, the rows bound the *same residual expressed in contact coordinates*:
r(u) = A K u - B_w omega, the normal, rolling and lateral velocity mismatch of each support wheel
[m/s].  r(u) = -U_c C u with U_c of full column rank (the member rows of R have full row rank), so
r(u) = 0 if and only if C u = 0; unlike C u it is basis-free, smooth in q and has physical units.
Rows, with one slack each (two rows share the slack of a two-sided bound):

====================  ==============================  ====================================
rows                  constraint                      when
====================  ==============================  ====================================
0..23                 +-r_{w,d}(u) <= tol + xi_{3w+d}   wheel w in sigma, d = normal/roll/lat
24..27                n_w^T v_w(u) <= 0 + xi_{12+w}     wheel w in sigma: no separation
24..27                n_s^T v_w(u) <= -v_app + xi_...   wheel w must reach surface s (missing)
(any)                 0 <= 1 + xi                       padding (inactive), keeps sizes fixed
====================  ==============================  ====================================

v_w(u) = K[w] u is the wheel centre velocity.  The slack count (16) and the row count (28) never
change, so one proxsuite QP object per controller is initialised once and updated in place.

Measurement filter (:class:`MeasurementFilter`)
-----------------------------------------------
The primitive term is a one-step (deadbeat) correction: its member-rate demand is
(l_ref - l)/dt, so length noise of sd sigma becomes a rate demand of sd sigma/dt (0.2 mm at
50 Hz: 10 mm/s, above the 6.5 mm/s rate limit).  Fed the raw measurement, every member then
saturates and flips sign from cycle to cycle, and the bang-bang rates shake the statically
indeterminate four-wheel support (measured in the perturbed 0.075 m run: member-force swings of
+-10 N around a 43 N quasi-static load, the peak 54.2 N).  The controller therefore works on an
estimate l_hat predicted with the command it sent and corrected with the measurement::

    l_pred = l_hat + dt ldot_prev,   l_hat <- l_pred + alpha (l_meas - l_pred),
    alpha = 1 - exp(-dt / tau)

(a steady-state Kalman filter for a rate-commanded actuator): the commanded motion passes
without lag, measurement noise is reduced to sqrt(alpha / (2 - alpha)) of its sd, and a
mismatch between command and motion (servo lag, stall, compliance) is absorbed within tau.
Member forces, which have no such model, are low-passed with the same alpha.  The same filter
serves all three formulations; tau = 0 hands the raw measurement through.

Timing: ``setup_ms`` covers the model (input map, rolling rows), building the QP data and the
proxsuite ``update``; ``solve_ms`` is the proxsuite ``solve`` call alone.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from dataclasses import dataclass

import numpy as np
import proxsuite

from geotruss_core.step_plan import TrussStateSample
from geotruss_core.truss.contact import Surface, surface_normal
from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    N_INPUTS,
    N_MEMBERS,
    N_WHEELS,
    WHEEL_NAMES,
    WHEEL_NODES,
    FloatArray,
    TrussModelError,
    TrussParams,
)
from geotruss_core.truss.tasks import N_TASK, ContactRows, InputMap, contact_rows, input_map

from .config import ControllerConfig
from .errors import ControlError, SolverError
from .sequencer import ROTATION_ROWS, Reference, task_error

CONTROLLERS: tuple[str, ...] = ("pg", "ps", "rf")

N_DIRS = 3  # normal, rolling, lateral
DIR_NAMES: tuple[str, ...] = ("normal", "rolling", "lateral")
N_COMPAT_SLACK = N_WHEELS * N_DIRS  # 12
N_SLACK = N_COMPAT_SLACK + N_WHEELS  # 16
N_SUPPORT_ROWS = 2 * N_COMPAT_SLACK + N_WHEELS  # 28
_INACTIVE_B = 1.0  # right-hand side of a padding row 0 <= 1 + xi
_INF = np.inf
_SOLVED = (
    proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED,
    proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE,
)


@dataclass(frozen=True)
class SupportConstraints:
    """Support inequalities A u <= b + xi[slack_of_row], xi >= 0.

    A: (28, 25) [m/s per input unit]; b: (28,) [m/s]; slack_of_row: (28,) int index into xi (16);
    labels: (28,) human-readable row meaning; active: (28,) bool (False = padding row);
    sigma: the support surfaces used (4, Surface, NONE = not a support);
    approach: the surface each wheel must reach (4, NONE = none required).
    """

    A: FloatArray
    b: FloatArray
    slack_of_row: np.ndarray
    labels: tuple[str, ...]
    active: np.ndarray
    sigma: tuple[Surface, ...]
    approach: tuple[Surface, ...]

    @property
    def n_slack(self) -> int:
        return N_SLACK

    def slack_matrix(self) -> FloatArray:
        """E (28, 16) with E[i, slack_of_row[i]] = 1, so the rows read A u - E xi <= b."""
        e = np.zeros((N_SUPPORT_ROWS, N_SLACK))
        e[np.arange(N_SUPPORT_ROWS), self.slack_of_row] = 1.0
        return e

    def violation(self, u: FloatArray) -> FloatArray:
        """max(0, A u - b) per row (28,) [m/s]: what the slack had to absorb."""
        return np.maximum(self.A @ np.asarray(u, dtype=float) - self.b, 0.0)

    def required_slack(self, u: FloatArray) -> FloatArray:
        """Smallest xi (16,) that makes ``u`` satisfy every row."""
        v = self.violation(u)
        xi = np.zeros(N_SLACK)
        np.maximum.at(xi, self.slack_of_row, v)
        return xi


_ROW_SLACK = np.concatenate(
    [np.repeat(np.arange(N_COMPAT_SLACK), 2), N_COMPAT_SLACK + np.arange(N_WHEELS)]
).astype(np.int64)
_ROW_SLACK.setflags(write=False)
_DIRS = np.arange(N_DIRS)


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


#: -E (28, 16) of the standard row layout (_ROW_SLACK), the slack block of the QP's C
_NEG_SLACK_E = np.zeros((N_SUPPORT_ROWS, N_SLACK))
_NEG_SLACK_E[np.arange(N_SUPPORT_ROWS), _ROW_SLACK] = -1.0
_readonly(_NEG_SLACK_E)


@functools.lru_cache(maxsize=64)
def _support_layout(
    wheels: tuple[int, ...],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows of the support wheels ``wheels``: (+residual rows (3 nc,) in (wheel, direction)
    order, their -residual rows (3 nc,), no-separation rows (nc,)); read-only."""
    w = np.array(wheels, dtype=np.int64)
    pos = (2 * (N_DIRS * w[:, None] + _DIRS)).reshape(-1)
    return _readonly(pos), _readonly(pos + 1), _readonly(2 * N_COMPAT_SLACK + w)


@functools.lru_cache(maxsize=256)
def _support_labels(
    sigma: tuple[Surface, ...], approach: tuple[Surface, ...], approach_speed: float
) -> tuple[str, ...]:
    """Row labels of :func:`build_support` (they depend only on the supports and approaches)."""
    labels = ["inactive"] * N_SUPPORT_ROWS
    for w, s in enumerate(sigma):
        if s == Surface.NONE:
            continue
        for d in range(N_DIRS):
            i = 2 * (N_DIRS * w + d)
            name = f"{WHEEL_NAMES[w]} {DIR_NAMES[d]} residual on {Surface(s).name}"
            labels[i], labels[i + 1] = f"+{name}", f"-{name}"
        labels[2 * N_COMPAT_SLACK + w] = f"{WHEEL_NAMES[w]} no separation from {Surface(s).name}"
    for w, s in enumerate(approach):
        if s == Surface.NONE or sigma[w] != Surface.NONE:
            continue
        labels[2 * N_COMPAT_SLACK + w] = (
            f"{WHEEL_NAMES[w]} approach {Surface(s).name} at {approach_speed:g} m/s"
        )
    return tuple(labels)


def _rows_for(
    nodes: FloatArray, imap: InputMap, sigma: tuple[Surface, ...], params: TrussParams
) -> ContactRows:
    """The contact rows of ``sigma``: those ``imap`` was built with when they match, else new."""
    rows = imap.contacts
    wheels = tuple(w for w, s in enumerate(sigma) if s != Surface.NONE)
    if rows is None or rows.wheels != wheels or rows.surfaces != tuple(sigma[w] for w in wheels):
        rows = contact_rows(nodes, sigma, params)
    return rows


def build_support(
    nodes: FloatArray,
    imap: InputMap,
    sigma: tuple[Surface, ...],
    approach: tuple[Surface, ...],
    config: ControllerConfig,
    params: TrussParams = DEFAULT_PARAMS,
) -> SupportConstraints:
    """The support rows of one cycle (see the module docstring for their layout).

    ``imap`` must be ``input_map(nodes, sigma)`` (its contact rows are reused).  ``approach[w]``
    != NONE asks wheel w (not in sigma) to move toward that surface at ``config.approach_speed``.
    """
    sigma, approach = tuple(sigma), tuple(approach)
    a = np.zeros((N_SUPPORT_ROWS, N_INPUTS))
    b = np.full(N_SUPPORT_ROWS, _INACTIVE_B)
    active = np.zeros(N_SUPPORT_ROWS, dtype=bool)
    if any(s != Surface.NONE for s in sigma):
        rows = _rows_for(nodes, imap, sigma, params)  # (3 nc, 27), (3 nc, 4)
        res = rows.A @ imap.K  # contact-point velocity of the least-squares motion
        res[:, N_MEMBERS:] -= rows.B  # minus the rolling velocity r*omega
        pos, neg, sep = _support_layout(rows.wheels)  # + / - rows of (wheel, dir), separation
        a[pos] = res
        a[neg] = -res
        b[pos] = b[neg] = config.support_tolerance
        active[pos] = active[neg] = True
        # no separation: n_w^T v_w(u) <= 0, the normal rows of res (n_w^T K[w]; no rolling
        # term on the normal row)
        a[sep] = res[0::N_DIRS]
        b[sep] = 0.0
        active[sep] = True
    for w, s in enumerate(approach):
        if s == Surface.NONE or sigma[w] != Surface.NONE:
            continue
        i = 2 * N_COMPAT_SLACK + w
        a[i] = surface_normal(s) @ imap.K.reshape(-1, 3, N_INPUTS)[WHEEL_NODES[w]]
        b[i] = -config.approach_speed
        active[i] = True
    labels = _support_labels(sigma, approach, float(config.approach_speed))
    return SupportConstraints(a, b, _ROW_SLACK, labels, active, sigma, approach)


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


class MeasurementFilter:
    """Command-predicted filter of the member lengths and low-pass of the member forces
    (module docstring, "Measurement filter").

    :meth:`update` is called once per control cycle with the latest state and the member rates
    commanded in the previous cycle; it returns the state with ``lengths`` and ``forces``
    replaced by their estimates (nodes, contacts and the rest unchanged).  The first sample,
    a sample whose stamp goes back or jumps by more than ``max_gap_s``, and every cycle after
    :meth:`reset` start from the raw measurement.  A cycle without a new sample (same stamp)
    only predicts.
    """

    def __init__(self, config: ControllerConfig, max_gap_s: float | None = None) -> None:
        self.config = config
        self.max_gap_s = max_gap_s
        self.reset()

    def reset(self) -> None:
        self._lengths: FloatArray | None = None
        self._forces: FloatArray | None = None
        self._stamp: float | None = None

    def set_config(self, config: ControllerConfig) -> None:
        self.config = config

    @property
    def alpha(self) -> float:
        """Measurement gain per cycle (1 = raw measurement)."""
        tau = self.config.state_filter_time_constant
        return 1.0 if tau <= 0.0 else -math.expm1(-self.config.dt / tau)

    def update(self, state: TrussStateSample, member_rates: FloatArray) -> TrussStateSample:
        a = self.alpha
        if a >= 1.0:
            self.reset()
            return state
        lm = np.asarray(state.lengths, dtype=float)
        fm = np.asarray(state.forces, dtype=float)
        if fm.shape != (N_MEMBERS,) or not np.all(np.isfinite(fm)):
            fm = np.zeros(N_MEMBERS) if self._forces is None else self._forces
        stamp = float(state.stamp)
        gap = self.max_gap_s if self.max_gap_s is not None else 5.0 * self.config.dt
        l_hat, f_hat, last = self._lengths, self._forces, self._stamp
        if l_hat is None or f_hat is None or last is None or not 0.0 <= stamp - last <= gap:
            l_hat, f_hat = lm.copy(), fm.copy()
        else:
            pred = l_hat + self.config.dt * np.asarray(member_rates, dtype=float)
            if stamp == last:  # no new measurement this cycle: predict only
                l_hat = pred
            else:
                l_hat = pred + a * (lm - pred)
                f_hat = f_hat + a * (fm - f_hat)
        self._lengths, self._forces, self._stamp = l_hat, f_hat, stamp
        return _with_estimates(state, l_hat.copy(), f_hat.copy())


_STATE_FIELDS = tuple(f.name for f in dataclasses.fields(TrussStateSample) if f.init)


def _with_estimates(
    state: TrussStateSample, lengths: FloatArray, forces: FloatArray
) -> TrussStateSample:
    """``dataclasses.replace(state, lengths=lengths, forces=forces)`` without its per-call scan
    of the fields (a subclass of TrussStateSample goes through dataclasses.replace)."""
    if type(state) is not TrussStateSample:
        return dataclasses.replace(state, lengths=lengths, forces=forces)
    kw = {name: getattr(state, name) for name in _STATE_FIELDS}
    kw["lengths"], kw["forces"] = lengths, forces
    return TrussStateSample(**kw)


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


@dataclass(frozen=True)
class QPData:
    """A QP in proxsuite's form: min 1/2 x^T H x + g^T x, A x = b, l <= C x <= u,
    l_box <= x <= u_box.

    H (n, n), g (n,), A (0, n), b (0,), C (n_in, n), l, u (n_in,), l_box, u_box (n,) in physical
    units of x.  T: (25, n_dec) with u = T x[:n_dec]; slack: the slice of x holding xi (16);
    scale: (n,) diagonal variable scaling handed to the solver (x = scale * z);
    names: (n,) variable names; row_names: (n_in,) names of the rows of C.
    """

    H: FloatArray
    g: FloatArray
    A: FloatArray
    b: FloatArray
    C: FloatArray
    l: FloatArray
    u: FloatArray
    l_box: FloatArray
    u_box: FloatArray
    T: FloatArray
    slack: slice
    scale: FloatArray
    names: tuple[str, ...]
    row_names: tuple[str, ...]

    @property
    def n(self) -> int:
        return int(self.H.shape[0])

    @property
    def n_in(self) -> int:
        return int(self.C.shape[0])

    def objective(self, x: FloatArray) -> float:
        return float(0.5 * x @ self.H @ x + self.g @ x)

    def max_violation(self, x: FloatArray) -> float:
        """Largest violation of any constraint or box bound at x (0 if feasible)."""
        cx = self.C @ x
        v = [
            0.0,
            float(np.max(self.l - cx, initial=0.0)),
            float(np.max(cx - self.u, initial=0.0)),
            float(np.max(self.l_box - x, initial=0.0)),
            float(np.max(x - self.u_box, initial=0.0)),
        ]
        if self.A.shape[0]:
            v.append(float(np.max(np.abs(self.A @ x - self.b))))
        return max(v)


@dataclass(frozen=True)
class QPResult:
    """Solution of one cycle.

    u: (25,) command [m/s, rad/s], inside the input box; xi: (16,) slack [m/s] (>= 0);
    slack_norm: ||xi||_2; status: proxsuite status name; iterations; setup_ms, solve_ms [ms];
    objective: cost at the solution (without the constant); data: the QP that was solved;
    x: the solver's solution of ``data`` (before u was clipped to the input box);
    solve_cpu_ms: CPU time of this thread inside the solve (immune to preemption) [ms].
    """

    u: FloatArray
    xi: FloatArray
    slack_norm: float
    status: str
    iterations: int
    setup_ms: float
    solve_ms: float
    objective: float
    data: QPData
    x: FloatArray
    solve_cpu_ms: float = float("nan")

    @property
    def member_rates(self) -> FloatArray:
        return self.u[:N_MEMBERS]

    @property
    def wheel_speeds(self) -> FloatArray:
        return self.u[N_MEMBERS:]


_INPUT_NAMES = tuple(f"ldot[{i}]" for i in range(N_MEMBERS)) + tuple(
    f"omega[{w}]" for w in WHEEL_NAMES
)
_SLACK_NAMES = tuple(f"xi[{i}]" for i in range(N_SLACK))
_PG_NAMES = _INPUT_NAMES + _SLACK_NAMES
_PS_NAMES = tuple(f"phidot[{k}]" for k in range(4)) + _INPUT_NAMES[N_MEMBERS:] + _SLACK_NAMES
_BOX_ROW_NAMES = tuple(f"member rate {i} in box" for i in range(N_MEMBERS))
#: read-only constants of the PG/RF formulation: T = I (25, 25) and l = -inf on the support rows
_EYE_U = _readonly(np.eye(N_INPUTS))
_NO_LOWER = _readonly(np.full(N_SUPPORT_ROWS, -_INF))


def _slack_block(sup: SupportConstraints) -> FloatArray:
    """-E (28, 16) of the support rows (the shared constant for the standard layout)."""
    if sup.slack_of_row is _ROW_SLACK:
        return _NEG_SLACK_E
    return -sup.slack_matrix()


def jacobi_scale(h: FloatArray) -> FloatArray:
    """Variable scaling x = scale * z with unit Hessian diagonal in z: 1/sqrt(H_ii).

    The physical problem spans ~4 decades (member rates of mm/s, wheel speeds of rad/s, slack
    weighted by rho); without it proxsuite's absolute tolerances are meaningless for the member
    rates and its infeasibility test fires on feasible problems.
    """
    d = h.diagonal()
    floor = 1e-12 * max(float(d.max()), 1e-300)
    return 1.0 / np.sqrt(np.maximum(d, floor))


class QPController:
    """One formulation of eq. (qp) with its own warm-started proxsuite dense QP object.

    ``formulate`` builds the :class:`QPData` (pure, testable); ``solve`` formulates, updates the
    proxsuite object in place (``init`` on the first call only) and solves.
    """

    name = "base"
    n_dec = N_INPUTS
    n_extra_rows = 0

    def __init__(
        self,
        config: ControllerConfig,
        primitives: FloatArray | None = None,
        params: TrussParams = DEFAULT_PARAMS,
    ) -> None:
        self.config = config
        self.params = params
        self._B = np.zeros((N_MEMBERS, 4))
        self._set_weights()
        if primitives is not None:
            self.set_primitives(primitives)
        n = self.n_dec + N_SLACK
        n_in = N_SUPPORT_ROWS + self.n_extra_rows
        self._qp = proxsuite.proxqp.dense.QP(n, 0, n_in, True)
        self._initialized = False
        self._configure_solver()

    # -- configuration ------------------------------------------------------------------------

    def _configure_solver(self) -> None:
        s = self._qp.settings
        s.eps_abs = self.config.solver_eps_abs
        s.eps_rel = 0.0
        s.max_iter = self.config.solver_max_iter
        s.max_iter_in = self.config.solver_max_iter_in
        s.verbose = False
        s.compute_timings = False
        s.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT

    def set_config(self, config: ControllerConfig) -> None:
        """New weights/limits; the QP object (and its warm start) is kept."""
        if config.rate_hz != self.config.rate_hz:
            raise ControlError("rate_hz cannot change at run time")
        self.config = config
        self._set_weights()
        self._configure_solver()

    def _set_weights(self) -> None:
        """The per-configuration vectors of the cost: smoothing weights S (25,) and S + reg."""
        cfg = self.config
        s = np.empty(N_INPUTS)
        s[:N_MEMBERS] = cfg.smoothing_weight_members
        s[N_MEMBERS:] = cfg.smoothing_weight_wheels * self.params.wheel_radius**2
        self._smooth = _readonly(s)
        self._smooth_diag = _readonly(s + cfg.regularization)

    def set_primitives(self, primitives: FloatArray) -> None:
        """Primitives B (21, 4) [m] of the current plan."""
        b = np.asarray(primitives, dtype=float)
        if b.shape != (N_MEMBERS, 4) or not np.all(np.isfinite(b)):
            raise ControlError(f"primitives must be a finite (21, 4) array, got {b.shape}")
        self._B = b.copy()

    @property
    def primitives(self) -> FloatArray:
        return self._B

    def reset(self) -> None:
        """Forget the warm start (the next solve re-initialises the same object cold)."""
        self._initialized = False

    # -- formulation --------------------------------------------------------------------------

    def _input_cost(self, p: QPProblem) -> tuple[FloatArray, FloatArray]:
        """(H_u (25, 25), g_u (25,)) of the u-part of the cost (factor 2 included)."""
        gq = p.G.T * p.Q  # (25, 12)
        h = gq @ p.G
        g = -gq @ p.ydot_star
        diag = h.reshape(-1)[:: N_INPUTS + 1]  # a view of h's diagonal
        wp = self._primitive_weight()
        if wp > 0.0:
            diag[:N_MEMBERS] += wp  # + wp I on the member block
            g[:N_MEMBERS] += wp * (p.lengths - p.l_ref) / p.dt
        diag += self._smooth_diag  # S + regularization
        g -= self._smooth * p.u_prev
        h *= 2.0
        g *= 2.0
        return h, g

    def _primitive_weight(self) -> float:
        return self.config.primitive_weight

    def formulate(self, p: QPProblem) -> QPData:
        """The QP of this formulation for problem ``p`` (PG/RF: x = [u, xi])."""
        hu, gu = self._input_cost(p)
        n = N_INPUTS + N_SLACK
        h = np.zeros((n, n))
        h[:N_INPUTS, :N_INPUTS] = hu
        h.reshape(-1)[:: n + 1][N_INPUTS:] = 2.0 * self.config.slack_weight  # 2 rho I, slack
        g = np.zeros(n)
        g[:N_INPUTS] = gu
        sup = p.support
        c = np.empty((N_SUPPORT_ROWS, n))
        c[:, :N_INPUTS] = sup.A
        c[:, N_INPUTS:] = _slack_block(sup)
        l_box = np.zeros(n)
        l_box[:N_INPUTS] = p.lo
        u_box = np.full(n, _INF)
        u_box[:N_INPUTS] = p.hi
        return QPData(
            H=h, g=g, A=np.zeros((0, n)), b=np.zeros(0), C=c, l=_NO_LOWER, u=sup.b.copy(),
            l_box=l_box, u_box=u_box, T=_EYE_U, slack=slice(N_INPUTS, n), scale=jacobi_scale(h),
            names=_PG_NAMES, row_names=sup.labels,
        )  # fmt: skip

    # -- solve ----------------------------------------------------------------------------------

    def solve(self, p: QPProblem) -> QPResult:
        """Formulate, update the warm-started proxsuite object in place, solve, map back to u.

        Raises :class:`SolverError` when proxsuite raises or does not reach a solution.
        """
        t0 = time.perf_counter()
        d = self.formulate(p)
        # H, g, C must be finite; bounds may be infinite, not NaN
        if not (
            np.isfinite(d.H).all()
            and np.isfinite(d.g).all()
            and np.isfinite(d.C).all()
            and not np.isnan(d.u).any()
            and not np.isnan(d.l_box).any()
            and not np.isnan(d.u_box).any()
        ):
            for name in ("H", "g", "C", "u", "l_box", "u_box"):  # name the first bad one
                a = getattr(d, name)
                if not np.isfinite(a).all() if name in ("H", "g", "C") else np.isnan(a).any():
                    raise SolverError(
                        f"{self.name}-QP: QP data {name} is not finite "
                        "(model or reference produced NaN/inf); not solved"
                    )
        sc = d.scale
        hs = d.H * sc[:, None] * sc
        gs = d.g * sc
        cs = d.C * sc
        lbox, ubox = d.l_box / sc, d.u_box / sc
        try:
            if not self._initialized:
                self._qp.init(hs, gs, None, None, cs, d.l, d.u, lbox, ubox)
                self._initialized = True
            else:
                self._qp.update(hs, gs, None, None, cs, d.l, d.u, lbox, ubox)
            t1 = time.perf_counter()
            c1 = time.thread_time()
            self._qp.solve()
            t2 = time.perf_counter()
            c2 = time.thread_time()
        except Exception as err:  # noqa: BLE001 - proxsuite raises plain RuntimeError/ValueError
            self._initialized = False
            raise SolverError(f"{self.name}-QP: proxsuite failed: {err}") from err
        info = self._qp.results.info
        status = info.status
        if status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED:
            # one cold retry on the same object before giving up
            self._qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS
            try:
                self._qp.solve()
            except Exception as err:  # noqa: BLE001
                self._initialized = False
                raise SolverError(f"{self.name}-QP: proxsuite failed (cold retry): {err}") from err
            finally:
                self._qp.settings.initial_guess = (
                    proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
                )
            t2 = time.perf_counter()
            c2 = time.thread_time()
            info = self._qp.results.info
            status = info.status
        x = np.asarray(self._qp.results.x, dtype=float) * sc
        ok = status in _SOLVED
        if not ok or not np.isfinite(x).all():
            self._initialized = False
            raise SolverError(
                f"{self.name}-QP: proxsuite returned {status.name} after {info.iter} iterations "
                f"(primal residual {info.pri_res:.2e}, dual residual {info.dua_res:.2e})"
            )
        u = x[:N_INPUTS].copy() if d.T is _EYE_U else d.T @ x[: d.T.shape[1]]
        # exact limits: removes the solver's eps-level violations (np.clip, less overhead)
        u = np.minimum(np.maximum(u, p.lo), p.hi)
        xi = np.maximum(x[d.slack], 0.0)
        return QPResult(
            u=u, xi=xi, slack_norm=math.sqrt(float(xi @ xi)), status=status.name,
            iterations=int(info.iter), setup_ms=(t1 - t0) * 1e3 + p.model_ms,
            solve_ms=(t2 - t1) * 1e3, objective=d.objective(x), data=d, x=x,
            solve_cpu_ms=(c2 - c1) * 1e3,
        )  # fmt: skip


class PGQP(QPController):
    """PG-QP: primitive-guided full-space QP (eq. qp), all 25 inputs free."""

    name = "pg"


class RFQP(QPController):
    """RF-QP baseline: full space, no primitive-tracking term (task term toward the reference
    task outputs, smoothing and support terms as PG-QP)."""

    name = "rf"

    def _primitive_weight(self) -> float:
        return 0.0


class PSQP(QPController):
    """PS-QP baseline: hard primitive subspace ldot = B phidot, x = [phidot (4), omega (4), xi].

    Same cost terms, weights, limits and support rows as PG-QP, written in x through
    u = T x, T = blockdiag(U_B, I4).  The member-rate box becomes 21 rows lo <= U_B phidot <= hi.

    U_B is an orthonormal basis of span(B) (left singular vectors of B with singular value above
    1e-9 of the largest; columns beyond the rank are zero).  It is the same subspace as
    ldot = B phidot, so the same controller; only the coordinates phidot differ.  B itself is
    badly conditioned (singular values 0.11 to 0.0007 m on the 0.10 m planner plan): in B
    coordinates proxsuite's warm start occasionally ran away (10^5 inner iterations, NaN dual
    residual); in U_B coordinates the scaled Hessian's condition number drops from ~1e4 to ~10.
    """

    name = "ps"
    n_dec = 4 + N_WHEELS
    n_extra_rows = N_MEMBERS

    def set_primitives(self, primitives: FloatArray) -> None:
        super().set_primitives(primitives)
        u, sv, _ = np.linalg.svd(self._B, full_matrices=False)
        rank = int(np.sum(sv > 1e-9 * sv[0])) if sv.size and sv[0] > 0.0 else 0
        basis = np.zeros((N_MEMBERS, 4))
        basis[:, :rank] = u[:, :rank]
        self._basis = basis
        self._tmat: FloatArray | None = None

    def _t(self) -> FloatArray:
        """T = blockdiag(U_B, I4) (25, 8), read-only; built once per set of primitives."""
        t = getattr(self, "_tmat", None)
        if t is None:
            t = np.zeros((N_INPUTS, self.n_dec))
            t[:N_MEMBERS, :4] = getattr(self, "_basis", self._B)
            t[N_MEMBERS:, 4:] = np.eye(N_WHEELS)
            self._tmat = t = _readonly(t)
            # a zero column (rank(B) < 4) leaves its phidot out of the cost: unit curvature
            unused = np.where(np.any(t[:N_MEMBERS, :4] != 0.0, axis=0), 0.0, 1.0)
            self._unused = _readonly(unused)
        return t

    def formulate(self, p: QPProblem) -> QPData:
        hu, gu = self._input_cost(p)
        t = self._t()
        nd = self.n_dec
        n = nd + N_SLACK
        h = np.zeros((n, n))
        h[:nd, :nd] = t.T @ hu @ t
        diag = h.reshape(-1)[:: n + 1]  # a view of h's diagonal
        diag[nd:] = 2.0 * self.config.slack_weight  # 2 rho I on the slack
        g = np.zeros(n)
        g[:nd] = t.T @ gu
        sup = p.support
        c = np.zeros((N_SUPPORT_ROWS + N_MEMBERS, n))
        c[:N_SUPPORT_ROWS, :nd] = sup.A @ t
        c[:N_SUPPORT_ROWS, nd:] = _slack_block(sup)
        c[N_SUPPORT_ROWS:, :4] = t[:N_MEMBERS, :4]
        diag[:4] += self._unused
        lo = np.empty(N_SUPPORT_ROWS + N_MEMBERS)
        lo[:N_SUPPORT_ROWS] = -_INF
        lo[N_SUPPORT_ROWS:] = p.lo[:N_MEMBERS]
        hi = np.empty(N_SUPPORT_ROWS + N_MEMBERS)
        hi[:N_SUPPORT_ROWS] = sup.b
        hi[N_SUPPORT_ROWS:] = p.hi[:N_MEMBERS]
        l_box = np.zeros(n)  # phidot free, omega in its box, xi >= 0
        l_box[:4] = -_INF
        l_box[4:nd] = p.lo[N_MEMBERS:]
        u_box = np.full(n, _INF)
        u_box[4:nd] = p.hi[N_MEMBERS:]
        return QPData(
            H=h, g=g, A=np.zeros((0, n)), b=np.zeros(0), C=c, l=lo, u=hi,
            l_box=l_box, u_box=u_box, T=t, slack=slice(nd, n), scale=jacobi_scale(h),
            names=_PS_NAMES, row_names=sup.labels + _BOX_ROW_NAMES,
        )  # fmt: skip


def make_controller(
    name: str,
    config: ControllerConfig,
    primitives: FloatArray | None = None,
    params: TrussParams = DEFAULT_PARAMS,
) -> QPController:
    """``pg`` | ``ps`` | ``rf`` -> a controller with its own proxsuite QP object."""
    classes: dict[str, type[QPController]] = {"pg": PGQP, "ps": PSQP, "rf": RFQP}
    try:
        cls = classes[name]
    except KeyError as err:
        raise ControlError(f"unknown controller {name!r} (valid: pg, ps, rf)") from err
    return cls(config, primitives, params)


__all__ = [
    "CONTROLLERS",
    "MeasurementFilter",
    "N_SLACK",
    "N_SUPPORT_ROWS",
    "N_TASK",
    "PGQP",
    "PSQP",
    "QPController",
    "QPData",
    "QPProblem",
    "QPResult",
    "RFQP",
    "SupportConstraints",
    "build_problem",
    "build_support",
    "input_box",
    "load_guard_scale",
    "make_controller",
    "task_velocity_reference",
]
