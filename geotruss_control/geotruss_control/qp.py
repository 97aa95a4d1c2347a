"""The 50 Hz whole-body QP (eq. qp) and its two baselines, solved with proxsuite (dense).

The physical problem of a cycle (input box, load guard, task reference, cost data) is
:class:`~geotruss_control.qp_problem.QPProblem`; its support rows are
:class:`~geotruss_control.support_constraints.SupportConstraints`.  This module writes that
problem in the variables of each formulation (:class:`QPData`, pure and inspectable) and solves
it with one warm-started proxsuite object per controller.

Formulations (:data:`CONTROLLERS`), cost and weights as in :mod:`.qp_problem`:

- ``pg`` PG-QP: x = [u (25), xi (16)]; all terms.
- ``rf`` RF-QP: the same without the primitive-tracking term (w_P = 0); the task term still pulls
  toward the reference task outputs.
- ``ps`` PS-QP: the hard subspace ldot = B phidot: x = [phidot (4), omega (4), xi (16)],
  u = T x with T = blockdiag(B, I4); the member-rate box becomes 21 inequality rows on B phidot.

Timing: ``setup_ms`` covers the model (input map, rolling rows), building the QP data and the
proxsuite ``update``; ``solve_ms`` is the proxsuite ``solve`` call alone.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import proxsuite

from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    N_INPUTS,
    N_MEMBERS,
    N_WHEELS,
    WHEEL_NAMES,
    FloatArray,
    TrussParams,
)

from .config import ControllerConfig
from .errors import ControlError, SolverError
from .qp_problem import QPProblem
from .support_constraints import N_SLACK, N_SUPPORT_ROWS, negative_slack_block

__all__ = [
    "CONTROLLERS",
    "PGQP",
    "PSQP",
    "QPController",
    "QPData",
    "QPResult",
    "RFQP",
    "jacobi_scale",
    "make_controller",
]

CONTROLLERS: tuple[str, ...] = ("pg", "ps", "rf")

_INF = np.inf
_SOLVED = (
    proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED,
    proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE,
)


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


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
        c[:, N_INPUTS:] = negative_slack_block(sup)
        l_box = np.zeros(n)
        l_box[:N_INPUTS] = p.lo
        u_box = np.full(n, _INF)
        u_box[:N_INPUTS] = p.hi
        return QPData(
            H=h,
            g=g,
            A=np.zeros((0, n)),
            b=np.zeros(0),
            C=c,
            l=_NO_LOWER,
            u=sup.b.copy(),
            l_box=l_box,
            u_box=u_box,
            T=_EYE_U,
            slack=slice(N_INPUTS, n),
            scale=jacobi_scale(h),
            names=_PG_NAMES,
            row_names=sup.labels,
        )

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
            u=u,
            xi=xi,
            slack_norm=math.sqrt(float(xi @ xi)),
            status=status.name,
            iterations=int(info.iter),
            setup_ms=(t1 - t0) * 1e3 + p.model_ms,
            solve_ms=(t2 - t1) * 1e3,
            objective=d.objective(x),
            data=d,
            x=x,
            solve_cpu_ms=(c2 - c1) * 1e3,
        )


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
        c[:N_SUPPORT_ROWS, nd:] = negative_slack_block(sup)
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
            H=h,
            g=g,
            A=np.zeros((0, n)),
            b=np.zeros(0),
            C=c,
            l=lo,
            u=hi,
            l_box=l_box,
            u_box=u_box,
            T=t,
            slack=slice(nd, n),
            scale=jacobi_scale(h),
            names=_PS_NAMES,
            row_names=sup.labels + _BOX_ROW_NAMES,
        )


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
