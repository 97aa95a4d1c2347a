"""Per-cycle controller metrics and per-run accumulators.

E_perp/E (Sec. 4.2): the fraction of member-command energy outside the primitive subspace,
||(I - P_B) ldot||^2 / ||ldot||^2 with P_B the orthogonal projector onto span(B).  Per run the
energy-weighted ratio sum_t ||(I - P_B) ldot_t||^2 / sum_t ||ldot_t||^2 (each cycle has the
same dt, so the dt weights cancel).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from geotruss_core.truss.geometry import N_INPUTS, N_MEMBERS, FloatArray

from .config import ControllerConfig

_TINY_ENERGY = 1e-18  # (m/s)^2: below this a command counts as zero (ratio reported as 0)


def primitive_projector(primitives: FloatArray, rtol: float = 1e-9) -> FloatArray:
    """Orthogonal projector P_B (21, 21) onto span(B), B (21, 4) [m] (rank-revealing)."""
    b = np.asarray(primitives, dtype=float)
    if b.shape[0] != N_MEMBERS:
        raise ValueError(f"primitives must have 21 rows, got {b.shape}")
    u, s, _ = np.linalg.svd(b, full_matrices=False)
    if s.size == 0 or s[0] <= 0.0:
        return np.zeros((N_MEMBERS, N_MEMBERS))
    r = int(np.sum(s > rtol * s[0]))
    return u[:, :r] @ u[:, :r].T


def perp_energy(ldot: FloatArray, projector: FloatArray) -> tuple[float, float]:
    """(E_perp, E) = (||(I - P_B) ldot||^2, ||ldot||^2) [(m/s)^2]."""
    v = np.asarray(ldot, dtype=float)
    perp = v - projector @ v
    return float(perp @ perp), float(v @ v)


def e_perp_ratio(ldot: FloatArray, projector: FloatArray) -> float:
    """E_perp / E of one member-rate command (0 for a zero command)."""
    return perp_ratio(*perp_energy(ldot, projector))


def perp_ratio(e_perp: float, energy: float) -> float:
    """E_perp / E from :func:`perp_energy`'s (E_perp, E) (0 for a zero command)."""
    return e_perp / energy if energy > _TINY_ENERGY else 0.0


@functools.lru_cache(maxsize=8)
def _limits(rate: float, speed: float, tolerance: float) -> tuple[FloatArray, FloatArray]:
    """(limits (25,), their saturation tolerances (25,)) of the actuators (read-only)."""
    lim = np.empty(N_INPUTS)
    lim[:N_MEMBERS] = rate
    lim[N_MEMBERS:] = speed
    tol = tolerance * lim
    lim.setflags(write=False)
    tol.setflags(write=False)
    return lim, tol


def saturation_flags(
    u: FloatArray,
    config: ControllerConfig,
    lo: FloatArray | None = None,
    hi: FloatArray | None = None,
) -> np.ndarray:
    """(25,) bool: input at its limit, within saturation_tolerance of the limit.

    Without ``lo``/``hi`` the actuator limits (|ldot| <= member_rate_limit, |omega| <=
    wheel_speed_limit) are used; with them (the cycle's input box, which includes the stroke
    over one step), an input pinned at a stroke-derived bound also counts.
    """
    x = np.asarray(u, dtype=float)
    lim, tol = _limits(
        config.member_rate_limit, config.wheel_speed_limit, config.saturation_tolerance
    )
    flags = np.abs(x) >= lim - tol
    if lo is not None and hi is not None:
        at_lo = (x <= lo + tol) & (lo < 0.0)
        at_hi = (x >= hi - tol) & (hi > 0.0)
        flags |= at_lo | at_hi
    return flags


@dataclass(frozen=True)
class CycleMetrics:
    """Metrics of one control cycle.

    e_perp_ratio [-]; e_perp, energy [(m/s)^2]; qp_setup_ms, qp_solve_ms [ms]; iterations;
    slack_norm ||xi||_2 [m/s]; saturated (25,) bool; tracking_error ||l - l_ref||_inf [m];
    task_error max position/span task error [m]; angle_error body orientation error [rad].
    """

    e_perp_ratio: float
    e_perp: float
    energy: float
    qp_setup_ms: float
    qp_solve_ms: float
    iterations: int
    slack_norm: float
    saturated: np.ndarray
    tracking_error: float
    task_error: float
    angle_error: float


def _pct(a: list[float], q: float) -> float:
    return float(np.percentile(a, q)) if a else float("nan")


@dataclass
class RunMetrics:
    """Accumulates :class:`CycleMetrics` over a run (mutable; one per controller run)."""

    cycles: int = 0
    e_perp_sum: float = 0.0
    energy_sum: float = 0.0
    setup_ms: list[float] = field(default_factory=list)
    solve_ms: list[float] = field(default_factory=list)
    slack_max: float = 0.0
    slack_cycles: int = 0
    saturated_cycles: int = 0
    saturated_counts: np.ndarray = field(default_factory=lambda: np.zeros(N_INPUTS, dtype=int))
    longest_member_saturation: int = 0
    _run: int = 0
    tracking_error_max: float = 0.0

    def add(self, m: CycleMetrics) -> None:
        self.cycles += 1
        self.e_perp_sum += m.e_perp
        self.energy_sum += m.energy
        self.setup_ms.append(m.qp_setup_ms)
        self.solve_ms.append(m.qp_solve_ms)
        self.slack_max = max(self.slack_max, m.slack_norm)
        self.slack_cycles += int(m.slack_norm > 1e-9)
        sat = np.asarray(m.saturated, dtype=bool)
        self.saturated_counts += sat
        self.saturated_cycles += int(sat.any())
        self._run = self._run + 1 if sat[:N_MEMBERS].any() else 0
        self.longest_member_saturation = max(self.longest_member_saturation, self._run)
        self.tracking_error_max = max(self.tracking_error_max, m.tracking_error)

    @property
    def e_perp_ratio(self) -> float:
        """Energy-weighted E_perp/E over the run."""
        return self.e_perp_sum / self.energy_sum if self.energy_sum > _TINY_ENERGY else 0.0

    def summary(self) -> dict[str, float]:
        return {
            "cycles": float(self.cycles),
            "e_perp_ratio": self.e_perp_ratio,
            "setup_ms_median": _pct(self.setup_ms, 50),
            "setup_ms_p99": _pct(self.setup_ms, 99),
            "solve_ms_median": _pct(self.solve_ms, 50),
            "solve_ms_p99": _pct(self.solve_ms, 99),
            "solve_ms_max": max(self.solve_ms) if self.solve_ms else float("nan"),
            "slack_max": self.slack_max,
            "slack_cycles": float(self.slack_cycles),
            "saturated_cycles": float(self.saturated_cycles),
            "longest_member_saturation_cycles": float(self.longest_member_saturation),
            "tracking_error_max": self.tracking_error_max,
        }
