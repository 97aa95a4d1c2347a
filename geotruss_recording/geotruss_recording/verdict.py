"""Pass / fail rule of a step traversal on plain numpy arrays (ROS-free; the sim runner uses it).

A run **passes** when all four checks hold:

1. ``top_dwell``: all four wheels report ``SURFACE_TOP`` (3) without interruption for at least
   ``top_dwell_s`` (3 s), measured on the sample times;
2. ``stroke``: every member length stays in ``[length_min - tol, length_max + tol]`` at every
   sample (``tol = stroke_tolerance_m``, 1 mm by default: MuJoCo's soft limits overshoot by
   1-5 mm against an end stop, a real lead screw by none; set 0 for a hard check);
3. ``force``: peak ``|member force|`` <= ``force_limit + force_tolerance_n``;
4. ``upright`` (no fall / tip-over): at every sample, body roll within ``max_roll_deg`` (45 deg),
   body pitch within ``max_pitch_deg`` (60 deg), and no node centre below ``z = -z_tolerance_m``
   (1 cm).  Body axes come from the node positions (:func:`body_roll_pitch`).  The thresholds
   are beyond anything a successful climb needs: a 0.46 m step under the 0.8 m wheelbase pitches
   the body by about 35 deg, and seating one front wheel on a 0.46 m step rolls it by about 24 deg.

Non-finite samples fail the run.  Sim and CAN-path runs (``geotruss-sim-run``,
``geotruss-hil-run``) also require the execution checks of :mod:`.execution` (sideways slip,
penetration, holding limit, restoration finished).  ``time_to_traverse_s`` is the start of the
first all-on-top interval that lasts ``top_dwell_s``, relative to the first sample.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    FL,
    FR,
    FT,
    MEMBER_NAMES,
    N_MEMBERS,
    N_NODES,
    N_WHEELS,
    RL,
    RR,
    RT,
    TrussParams,
)

from .errors import RecordingError

SURFACE_TOP = 3  # TrussState.SURFACE_TOP
_FRONT = (FL, FR, FT)
_REAR = (RL, RR, RT)
_LEFT = (FL, RL)
_RIGHT = (FR, RR)


class VerdictInputError(RecordingError):
    """Arrays given to :func:`evaluate_run` have the wrong shape."""


@dataclass(frozen=True)
class VerdictLimits:
    """Thresholds of the pass rule (see the module docstring)."""

    length_min: float = DEFAULT_PARAMS.length_min  # m
    length_max: float = DEFAULT_PARAMS.length_max  # m
    force_limit: float = DEFAULT_PARAMS.member_force_max  # N
    top_dwell_s: float = 3.0  # s
    stroke_tolerance_m: float = 1e-3  # m
    force_tolerance_n: float = 1e-3  # N
    max_roll_deg: float = 45.0  # deg
    max_pitch_deg: float = 60.0  # deg
    z_tolerance_m: float = 0.01  # m

    def __post_init__(self) -> None:
        if not self.length_max > self.length_min > 0.0:
            raise VerdictInputError(
                f"need 0 < length_min < length_max, got {self.length_min}, {self.length_max}"
            )
        for name in ("force_limit", "top_dwell_s", "max_roll_deg", "max_pitch_deg"):
            if not getattr(self, name) > 0.0:
                raise VerdictInputError(f"VerdictLimits.{name} must be > 0")

    @classmethod
    def from_params(
        cls, params: TrussParams = DEFAULT_PARAMS, force_limit: float | None = None, **kw: Any
    ) -> VerdictLimits:
        """Stroke and force limits of a :class:`TrussParams`; ``force_limit`` overrides (plan)."""
        limit = params.member_force_max if force_limit is None or force_limit <= 0 else force_limit
        return cls(
            length_min=params.length_min,
            length_max=params.length_max,
            force_limit=float(limit),
            **kw,
        )


@dataclass(frozen=True)
class RunVerdict:
    passed: bool
    reason: str
    checks: Mapping[str, bool]  # top_dwell, stroke, force, upright, finite
    time_to_traverse_s: float | None  # start of the qualifying all-on-top interval [s]
    first_all_top_s: float | None  # first sample with all four wheels on top [s]
    top_dwell_s: float  # longest uninterrupted all-on-top interval [s]
    peak_member_force_n: float  # max |force| over members and time [N]
    peak_force_member: int  # member index of that peak (-1 if no data)
    peak_force_time_s: float
    min_stroke_reserve_m: float  # min over members and time of the distance to a stroke end
    max_abs_roll_deg: float
    max_abs_pitch_deg: float
    min_node_z_m: float
    duration_s: float
    samples: int
    limits: VerdictLimits = field(default_factory=VerdictLimits)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["checks"] = dict(self.checks)
        return d


def body_roll_pitch(nodes: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Body roll and pitch [rad] per sample from node positions ``(N, 9, 3)``.

    Body x: rear-triangle centroid to front-triangle centroid; body y: right wheel nodes to left
    wheel nodes, made orthogonal to x; z = x cross y.  Pitch = asin(x_z) (nose up positive),
    roll = atan2(y_z, z_z) (left side up positive; beyond 90 deg means upside down).
    """
    p = np.asarray(nodes, dtype=np.float64)
    if p.ndim != 3 or p.shape[1:] != (N_NODES, 3):
        raise VerdictInputError(f"nodes must have shape (N, {N_NODES}, 3), got {p.shape}")
    x = p[:, _FRONT].mean(axis=1) - p[:, _REAR].mean(axis=1)
    x /= np.maximum(np.linalg.norm(x, axis=1, keepdims=True), 1e-12)
    lat = p[:, _LEFT].mean(axis=1) - p[:, _RIGHT].mean(axis=1)
    y = lat - np.sum(lat * x, axis=1, keepdims=True) * x
    y /= np.maximum(np.linalg.norm(y, axis=1, keepdims=True), 1e-12)
    z = np.cross(x, y)
    pitch = np.arcsin(np.clip(x[:, 2], -1.0, 1.0))
    roll = np.arctan2(y[:, 2], z[:, 2])
    return roll, pitch


def true_runs(mask: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """``[(first, last)]`` index pairs (inclusive) of the runs of True in a 1-D mask."""
    m = np.asarray(mask, dtype=bool).astype(np.int8)
    if m.size == 0:
        return []
    d = np.diff(np.concatenate(([0], m, [0])))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1) - 1
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def _check_shape(name: str, a: NDArray[Any], shape: tuple[int, ...]) -> None:
    if a.shape != shape:
        raise VerdictInputError(f"{name} must have shape {shape}, got {a.shape}")


def evaluate_run(
    t: ArrayLike,
    nodes: ArrayLike,
    lengths: ArrayLike,
    forces: ArrayLike,
    wheel_surface: ArrayLike,
    limits: VerdictLimits | None = None,
) -> RunVerdict:
    """Apply the pass rule to a run sampled at times ``t`` (N,) [s].

    ``nodes`` (N, 9, 3) [m], ``lengths`` (N, 21) [m], ``forces`` (N, 21) [N],
    ``wheel_surface`` (N, 4) ``TrussState.SURFACE_*`` codes.
    """
    lim = limits or VerdictLimits()
    ts = np.asarray(t, dtype=np.float64).reshape(-1)
    n = ts.size
    p = np.asarray(nodes, dtype=np.float64).reshape(n, N_NODES, 3) if n else np.zeros((0, 9, 3))
    ln = np.asarray(lengths, dtype=np.float64)
    fc = np.asarray(forces, dtype=np.float64)
    sf = np.asarray(wheel_surface)
    if n == 0:
        return RunVerdict(
            passed=False,
            reason="no truss state samples",
            checks={},
            time_to_traverse_s=None,
            first_all_top_s=None,
            top_dwell_s=0.0,
            peak_member_force_n=float("nan"),
            peak_force_member=-1,
            peak_force_time_s=float("nan"),
            min_stroke_reserve_m=float("nan"),
            max_abs_roll_deg=float("nan"),
            max_abs_pitch_deg=float("nan"),
            min_node_z_m=float("nan"),
            duration_s=0.0,
            samples=0,
            limits=lim,
        )
    _check_shape("lengths", ln, (n, N_MEMBERS))
    _check_shape("forces", fc, (n, N_MEMBERS))
    _check_shape("wheel_surface", sf, (n, N_WHEELS))
    t0 = float(ts[0])
    rel = ts - t0
    failures: list[str] = []

    finite = bool(
        np.all(np.isfinite(ts))
        and np.all(np.isfinite(p))
        and np.all(np.isfinite(ln))
        and np.all(np.isfinite(fc))
    )
    if not finite:
        bad = ~(
            np.isfinite(p).all(axis=(1, 2))
            & np.isfinite(ln).all(axis=1)
            & np.isfinite(fc).all(axis=1)
            & np.isfinite(ts)
        )
        k = int(np.flatnonzero(bad)[0])
        failures.append(f"non-finite state at t={rel[k]:.2f} s")

    # 1. all four on top, uninterrupted, long enough
    all_top = np.all(sf == SURFACE_TOP, axis=1)
    runs = true_runs(all_top)
    dwell = [(float(ts[b] - ts[a]), a) for a, b in runs]
    longest = max((d for d, _ in dwell), default=0.0)
    qualifying = [a for d, a in dwell if d >= lim.top_dwell_s]
    t_trav = float(rel[qualifying[0]]) if qualifying else None
    first_top = float(rel[runs[0][0]]) if runs else None
    ok_dwell = bool(qualifying)
    if not ok_dwell:
        failures.append(
            f"all four wheels on top for at most {longest:.2f} s (need {lim.top_dwell_s:.2f} s)"
            if runs
            else "never had all four wheels on the step top"
        )

    # 2. stroke
    with np.errstate(invalid="ignore"):
        reserve = np.minimum(ln - lim.length_min, lim.length_max - ln)
    min_reserve = float(np.nanmin(reserve))
    out = reserve < -lim.stroke_tolerance_m
    ok_stroke = not bool(out.any())
    if not ok_stroke:
        k, j = (int(v[0]) for v in np.nonzero(out))
        side = "below length_min" if ln[k, j] < lim.length_min else "above length_max"
        failures.append(
            f"member {j} ({MEMBER_NAMES[j]}) {side} at t={rel[k]:.2f} s: "
            f"{ln[k, j]:.4f} m not in [{lim.length_min:.4f}, {lim.length_max:.4f}] m"
        )

    # 3. force
    af = np.abs(fc)
    flat = int(np.nanargmax(af)) if np.isfinite(af).any() else 0
    kf, jf = divmod(flat, N_MEMBERS)
    peak = float(af[kf, jf])
    ok_force = bool(peak <= lim.force_limit + lim.force_tolerance_n)
    if not ok_force:
        failures.append(
            f"peak |force| {peak:.1f} N on member {jf} ({MEMBER_NAMES[jf]}) at t={rel[kf]:.2f} s "
            f"exceeds the {lim.force_limit:.1f} N limit"
        )

    # 4. upright
    roll, pitch = body_roll_pitch(p)
    roll_d, pitch_d = np.degrees(np.abs(roll)), np.degrees(np.abs(pitch))
    min_z = float(np.nanmin(p[:, :, 2]))
    tipped = (roll_d > lim.max_roll_deg) | (pitch_d > lim.max_pitch_deg)
    sunk = p[:, :, 2].min(axis=1) < -lim.z_tolerance_m
    ok_upright = not bool(tipped.any() or sunk.any())
    if tipped.any():
        k = int(np.flatnonzero(tipped)[0])
        failures.append(
            f"tip-over at t={rel[k]:.2f} s: roll {np.degrees(roll[k]):.1f} deg, "
            f"pitch {np.degrees(pitch[k]):.1f} deg (limits {lim.max_roll_deg:.0f} / "
            f"{lim.max_pitch_deg:.0f} deg)"
        )
    if sunk.any():
        k = int(np.flatnonzero(sunk)[0])
        failures.append(f"node below ground at t={rel[k]:.2f} s (min z {p[k, :, 2].min():.3f} m)")

    checks = {
        "top_dwell": ok_dwell,
        "stroke": ok_stroke,
        "force": ok_force,
        "upright": ok_upright,
        "finite": finite,
    }
    passed = all(checks.values())
    if passed:
        reason = (
            f"all four wheels on top for {longest:.2f} s from t={t_trav:.2f} s; members within "
            f"stroke (min reserve {min_reserve * 1e3:.1f} mm); peak |force| {peak:.1f} N <= "
            f"{lim.force_limit:.1f} N; upright"
        )
    else:
        reason = "; ".join(failures)
    return RunVerdict(
        passed=passed,
        reason=reason,
        checks=checks,
        time_to_traverse_s=t_trav,
        first_all_top_s=first_top,
        top_dwell_s=longest,
        peak_member_force_n=peak,
        peak_force_member=jf,
        peak_force_time_s=float(rel[kf]),
        min_stroke_reserve_m=min_reserve,
        max_abs_roll_deg=float(np.nanmax(roll_d)),
        max_abs_pitch_deg=float(np.nanmax(pitch_d)),
        min_node_z_m=min_z,
        duration_s=float(rel[-1]),
        samples=n,
        limits=lim,
    )
