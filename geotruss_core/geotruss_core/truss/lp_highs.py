"""Small equality-form LPs solved by HiGHS with little per-call overhead.

    min c^T x  s.t.  A x = b,  lower <= x <= upper

The membership test solves one such LP per knot (:func:`.statics.load_multiplier`, 27 rows and
about 60 columns).  ``scipy.optimize.linprog(method="highs")`` spends most of such a call in
validating and converting its input; here the model goes to HiGHS directly, through the HiGHS
binding that SciPy ships (``scipy.optimize._highspy``, pinned with SciPy in requirements.txt),
with the options that ``linprog(method="highs")`` passes (presolve on, dual simplex, no output),
so the LP that HiGHS solves and its answer are the same.  One HiGHS instance per thread is kept
and given each new model (HiGHS clears the previous model, its basis and solution on
``passModel``), which saves creating the instance and passing its options at every call.  Where
that binding is missing, :func:`solve_equality_lp` calls ``linprog``.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import linprog
from scipy.sparse import csc_array

from .geometry import FloatArray

try:  # the HiGHS binding inside SciPy (private module, pinned with scipy==1.17.1)
    from scipy.optimize._highspy import _core as _highs
except ImportError:  # pragma: no cover - another SciPy build
    _highs = None


@dataclass(frozen=True)
class LpSolution:
    """optimal: HiGHS reports an optimum; x: the primal solution (None unless optimal);
    message: HiGHS's model status."""

    optimal: bool
    x: FloatArray | None
    message: str


_LOCAL = threading.local()


def _instance() -> Any:
    """This thread's HiGHS instance, with linprog(method="highs")'s options."""
    hs = getattr(_LOCAL, "highs", None)
    if hs is None:
        hs = _highs._Highs()
        opt = _highs.HighsOptions()
        opt.presolve = "on"
        opt.output_flag = False
        opt.log_to_console = False
        opt.highs_debug_level = _highs.HighsDebugLevel.kHighsDebugLevelNone
        opt.simplex_strategy = _highs.simplex_constants.SimplexStrategy.kSimplexStrategyDual
        hs.passOptions(opt)
        _LOCAL.highs = hs
    return hs


def _finite_or_highs_inf(v: FloatArray) -> FloatArray:
    out = np.array(v, dtype=float)
    out[np.isposinf(out)] = _highs.kHighsInf
    out[np.isneginf(out)] = -_highs.kHighsInf
    return out


def solve_equality_lp(
    cost: FloatArray, a_eq: FloatArray, b_eq: FloatArray, lower: FloatArray, upper: FloatArray
) -> LpSolution:
    """Minimise ``cost`` (n,) over A x = b (``a_eq`` (m, n), ``b_eq`` (m,)) and the bounds
    ``lower``, ``upper`` (n,) (+-inf where unbounded)."""
    cost = np.asarray(cost, dtype=float)
    if _highs is None:  # pragma: no cover - another SciPy build
        bounds = [
            (None if np.isneginf(lo) else lo, None if np.isposinf(hi) else hi)
            for lo, hi in zip(lower, upper, strict=True)
        ]
        res = linprog(cost, A_eq=a_eq, b_eq=b_eq, bounds=bounds, method="highs")
        return LpSolution(res.status == 0, res.x if res.status == 0 else None, str(res.message))
    a = csc_array(np.asarray(a_eq, dtype=float))
    m, n = a.shape
    lp = _highs.HighsLp()
    lp.num_col_ = n
    lp.num_row_ = m
    lp.a_matrix_.num_col_ = n
    lp.a_matrix_.num_row_ = m
    lp.a_matrix_.format_ = _highs.MatrixFormat.kColwise
    lp.a_matrix_.start_ = a.indptr
    lp.a_matrix_.index_ = a.indices
    lp.a_matrix_.value_ = a.data
    lp.col_cost_ = cost
    lp.col_lower_ = _finite_or_highs_inf(lower)
    lp.col_upper_ = _finite_or_highs_inf(upper)
    rhs = np.asarray(b_eq, dtype=float)
    lp.row_lower_ = rhs
    lp.row_upper_ = rhs
    hs = _instance()
    hs.passModel(lp)
    hs.run()
    status = hs.getModelStatus()
    message = hs.modelStatusToString(status)
    if status != _highs.HighsModelStatus.kOptimal:
        return LpSolution(False, None, message)
    return LpSolution(True, np.array(hs.getSolution().col_value, dtype=float), message)
