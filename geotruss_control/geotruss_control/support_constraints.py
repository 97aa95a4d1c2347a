"""The support inequalities of the controller QP: A_sigma u <= b_sigma + xi, xi >= 0.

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

"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from geotruss_core.truss.contact import Surface, surface_normal
from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    N_INPUTS,
    N_MEMBERS,
    N_WHEELS,
    WHEEL_NAMES,
    WHEEL_NODES,
    FloatArray,
    TrussParams,
)
from geotruss_core.truss.tasks import ContactRows, InputMap, contact_rows

from .config import ControllerConfig

__all__ = [
    "DIR_NAMES",
    "N_COMPAT_SLACK",
    "N_DIRS",
    "N_SLACK",
    "N_SUPPORT_ROWS",
    "SupportConstraints",
    "build_support",
    "negative_slack_block",
]

N_DIRS = 3  # normal, rolling, lateral
DIR_NAMES: tuple[str, ...] = ("normal", "rolling", "lateral")
N_COMPAT_SLACK = N_WHEELS * N_DIRS  # 12
N_SLACK = N_COMPAT_SLACK + N_WHEELS  # 16
N_SUPPORT_ROWS = 2 * N_COMPAT_SLACK + N_WHEELS  # 28
_INACTIVE_B = 1.0  # right-hand side of a padding row 0 <= 1 + xi


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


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


def negative_slack_block(sup: SupportConstraints) -> FloatArray:
    """-E (28, 16) of the support rows (the shared constant for the standard layout)."""
    if sup.slack_of_row is _ROW_SLACK:
        return _NEG_SLACK_E
    return -sup.slack_matrix()
