"""Score the bridge's state estimate against the sim's truth along a hardware-in-the-loop run.

Only the judge sees the truth: :class:`TruthScorer` pairs, per bridge cycle, the sim's noise-free
state (:class:`~geotruss_core.step_plan.TrussStateSample`) with the estimator's outcome of that
cycle, and scores them with :func:`geotruss_hw.state_estimation.scoring.score_run` (estimate k
against truth k - lag, lag = the sensor model's latency in periods).  Nothing here reaches the
controller.

The sim gives each wheel's normal force, not its tangential force: the truth's wheel force is
the normal force along the true surface's normal, so ``max_force_error`` (the force vector) also
counts the estimated tangential force as error; the wheel-load figure is
``max_normal_force_error``.  A cycle whose estimate failed (estimator error) has no estimate: it
is counted in ``cycles_without_estimate`` and as a disagreement in ``contact_agreement_all``.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

from geotruss_core.step_plan import TrussStateSample
from geotruss_core.truss.contact import Surface, surface_normal
from geotruss_core.truss.frames import base_frame
from geotruss_core.truss.geometry import N_WHEELS
from geotruss_hw.bridge_estimation import EstimationOutcome
from geotruss_hw.state_estimation import StateEstimate
from geotruss_hw.state_estimation.model_truth import TruthRecord
from geotruss_hw.state_estimation.scoring import score_run

CONTACT_TARGET = 0.99  # issue 18: contact flags agree in at least 99 % of cycles


def truth_record(s: TrussStateSample) -> TruthRecord:
    """The sim's state as the scorer's truth record (odom = the sim's world frame)."""
    surfaces = tuple(
        Surface(int(v)) if c else Surface.NONE
        for v, c in zip(np.asarray(s.wheel_surface).tolist(), s.wheel_contact, strict=True)
    )
    forces = np.zeros((N_WHEELS, 3))
    for w, surf in enumerate(surfaces):
        if surf != Surface.NONE:
            forces[w] = float(s.wheel_normal_forces[w]) * surface_normal(surf)
    rot, origin = base_frame(np.asarray(s.nodes, dtype=float))
    return TruthRecord(
        stamp=float(s.stamp),
        nodes=np.asarray(s.nodes, dtype=float),
        surfaces=surfaces,
        contact=np.array([surf != Surface.NONE for surf in surfaces]),
        wheel_forces=forces,
        phase=int(s.phase),
        position=origin,
        rotation=rot,
        knot=int(s.phase),  # the sim knows no plan knot: "settled" = 10 cycles into a phase
    )


CHUNK = 50  # cycles scored at a time (1 s at 50 Hz): no run-length memory, short stalls
_MEAN_FIELDS = (
    "contact_agreement",
    "wheel_contact_agreement",
    "surface_agreement",
    "phase_agreement",
    "valid_fraction",
    "pose_within_3sigma",
)


class TruthScorer:
    """Pairs estimate k with truth k - lag as they arrive and scores them in chunks of
    :data:`CHUNK` cycles with :func:`score_run` (lag 0 on the pairs); :meth:`summary` combines
    the chunks: fractions weighted by cycles, largest errors the largest of the chunks, rms over
    all.  score_run's "settled" count restarts at each chunk, as at a phase change."""

    def __init__(self, lag: int) -> None:
        self.lag = int(lag)
        self._truth: deque[TruthRecord] = deque(maxlen=self.lag + 1)
        self._records: list[TruthRecord] = []
        self._estimates: list[StateEstimate] = []
        self._chunks: list[dict[str, float]] = []
        self.cycles = 0
        self.missing = 0
        self.update_ms: list[float] = []
        self.errors: list[str] = []

    def add(self, truth: TrussStateSample, outcome: EstimationOutcome) -> None:
        self.cycles += 1
        self.update_ms.append(outcome.update_ms)
        self._truth.append(truth_record(truth))
        if len(self._truth) <= self.lag:
            return  # the first lag estimates have no truth to compare with
        if outcome.estimate is None:
            self.missing += 1
            if outcome.error and len(self.errors) < 20:
                self.errors.append(outcome.error)
            return
        self._records.append(self._truth[0])
        self._estimates.append(outcome.estimate)
        if len(self._records) >= CHUNK:
            self._flush()

    def _flush(self) -> None:
        if self._records:
            self._chunks.append(score_run(self._records, self._estimates, lag=0).as_dict())
            self._records, self._estimates = [], []

    def score(self) -> dict[str, float] | None:
        """The combined score of every pair so far (None before the first)."""
        self._flush()
        if not self._chunks:
            return None
        n = np.array([c["cycles"] for c in self._chunks], dtype=float)
        out: dict[str, float] = {"cycles": int(n.sum())}
        for k in self._chunks[0]:
            if k in ("cycles", "steady_cycles"):
                out[k] = int(sum(c[k] for c in self._chunks))
            elif k in _MEAN_FIELDS:
                out[k] = float(np.dot(n, [c[k] for c in self._chunks]) / n.sum())
            elif k == "rms_normal_force_error":
                sq = np.dot(n, [c[k] ** 2 for c in self._chunks]) / n.sum()
                out[k] = float(np.sqrt(sq))
            else:
                vals = [c[k] for c in self._chunks if np.isfinite(c[k])]
                out[k] = float(max(vals)) if vals else float("nan")
        return out

    def summary(self) -> dict[str, Any]:
        """Scores, update timing and the 99 % contact target, as JSON values."""
        out: dict[str, Any] = {
            "lag_periods": self.lag,
            "cycles_seen": self.cycles,
            "cycles_without_estimate": self.missing,
            "first_errors": self.errors,
            "contact_target": CONTACT_TARGET,
        }
        if self.update_ms:
            ms = np.asarray(self.update_ms)
            out["update_ms"] = {
                "mean": float(ms.mean()),
                "p50": float(np.percentile(ms, 50)),
                "p99": float(np.percentile(ms, 99)),
                "max": float(ms.max()),
            }
        score = self.score()
        out["score"] = score
        if score is None:
            out["contact_target_met"] = False
            return out
        scored = score["cycles"] + self.missing
        out["contact_agreement_all"] = score["contact_agreement"] * score["cycles"] / scored
        out["contact_target_met"] = out["contact_agreement_all"] >= CONTACT_TARGET
        return out
