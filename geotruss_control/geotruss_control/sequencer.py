"""Contact-phase sequencer: progress s along a plan's knots, the reference l_ref(s, H) and sigma.

The plan's knots are flattened into one list (P1 knots, P2 knots, ..., restoration knots).  The
controller tracks one *segment* at a time, from a start (the measured state for the first
segment, the previous knot afterwards) to a target knot k.

Reference along a segment
-------------------------
A phase variable tau in [0, 1] moves the reference on the straight line from start to knot k:
l_ref = l_s + tau (l_k - l_s), nodes_ref = p_s + tau (p_k - p_s).  tau advances by dt / T_k with
T_k = max(max_i |dl_i| / (f v_max), max |dy| / v_task, |dtheta| / w_ref, dt), so no member of the
reference moves faster than f * member_rate_limit (f = reference_rate_fraction < 1: the
reference is reachable with a rate margin for feedback) and wheel-driven translation and body
rotation stay within reference_task_speed / reference_angular_speed.  tau is advanced *before*
the QP is solved, so l_ref is the reference at the end of the cycle, which is what l + dt ldot
is compared with in eq. (qp).  tau waits (does not advance) while the tracking error
||l - l_ref||_inf exceeds lag_length_max or the task position error exceeds lag_task_max, so the
reference never runs away from a robot that is held back.  Progress s within the plan phase is
s_{k-1} + tau (s_k - s_{k-1}) with the plan's knot_progress (s_{k-1} = 0 at a phase's first knot).

Task reference: y_ref = y(nodes_ref) (positions, spans) and the orientation of nodes_ref's middle
triangle; the feed-forward ydot_ff = (y_k - y_s) / T_k (rotation rows: rotation vector from start
to knot over T_k) while tau advances, zero while it waits.

Contacts (driven by the measured state)
---------------------------------------
The measured surface of wheel w is ``wheel_surface[w]`` (NONE when ``wheel_contact[w]`` is false),
debounced over contact_debounce_cycles cycles.  With surf_s and surf_k the surfaces of the
segment's start and target:

- sigma[w] (a support in the QP's kinematics) = the measured surface when it is not NONE, the
  target knot does not lift the wheel (surf_k[w] != NONE) and it is one of surf_s[w], surf_k[w]
  (so a wheel rolling from the wall onto the top is a support on whichever it touches); a wheel
  lifted in the target knot is never a support;
- required contacts: every wheel with surf_k[w] != NONE.  When tau reaches 1 the sequencer
  *holds* (does not advance to knot k+1) until every required contact is measured, and asks the
  QP for an approach of the missing wheel toward its surface (``approach``); the reason is in
  ``Reference.note``;
- a planned support (surf_s[w] == surf_k[w] != NONE) measured off its surface also holds tau
  and is asked to approach.

Advance to knot k+1 when tau = 1, ||l - l_k||_inf < knot_length_tolerance, the task position
error (CoM x/z, axles, spans) < knot_task_tolerance, the roll/pitch error < knot_angle_tolerance,
the yaw error < knot_yaw_tolerance, the lateral CoM error < knot_lateral_tolerance and every
required contact is established.  Yaw and lateral position have their own (looser) tolerances:
the step is a straight wall, and with three or four wheels on parallel axles and no lateral slip
the robot corrects heading only by reshaping, against the primitive reference.  After the last
knot of the restoration phase the sequencer is FINISHED.

Squaring approach
-----------------
A robot that starts on the ground turned against the plan's start pose by more than
squaring_yaw_threshold first tracks the squaring knots of :mod:`.squaring` (back-up, steer,
reverse arc about the ICR, unsteer: every wheel rolls, none slides), put in front of the plan's
first knot when the first state arrives.  They count as plan phase 0 (P1) at progress 0;
``Reference.knot`` is negative on them (the plan's knots keep their indices).

``gate_lengths`` (the ControllerCore sets it for PG-QP only): the length conditions (lag and
knot tolerance) apply only to a controller that tracks member lengths in full.  RF-QP has no
length reference and PS-QP can only reach l + span(B); for them a knot is reached when the task
and the contacts are, so a baseline fails on what it cannot do (pose, contacts), not on a length
criterion it structurally cannot meet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from geotruss_core.step_plan import StepPlan, TrussStateSample
from geotruss_core.truss.contact import (
    PHASE_SURFACES,
    ContactPhase,
    Surface,
    classify_phase,
)
from geotruss_core.truss.geometry import (
    DEFAULT_PARAMS,
    N_MEMBERS,
    N_NODES,
    N_WHEELS,
    WHEEL_NAMES,
    FloatArray,
    TrussParams,
)
from geotruss_core.truss.tasks import N_TASK, task_outputs

from .config import ControllerConfig
from .errors import StateError
from .plan_checks import N_PHASES, plan_knot_surfaces, validate_plan
from .squaring import squaring_knots
from .task_error import POSITION_ROWS, ROTATION_ROWS, rotation_between, task_error

#: Rows checked against knot_task_tolerance / lag_task_max: every position and span row except
#: the lateral CoM position (the step is a straight wall: lateral offset is checked separately).
ARRIVAL_ROWS = np.array([0, 2, 6, 7, 8, 9, 10, 11], dtype=np.int64)
_COM_Y = 1
_ROLL_PITCH = slice(int(ROTATION_ROWS[0]), int(ROTATION_ROWS[2]))  # rows 3, 4
_YAW = int(ROTATION_ROWS[2])
FINISHED_PHASE = N_PHASES  # ControllerStatus.plan_phase when finished


class SequencerMode(IntEnum):
    """What the sequencer is doing this cycle."""

    TRACKING = 0  # reference moving (or waiting for the robot to catch up)
    HOLDING = 1  # a required contact is missing: progress stopped, approach requested
    FINISHED = 2  # restoration phase completed


# --- the sequencer ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Reference:
    """What the sequencer hands the QP each cycle.

    l_ref: (21,) [m] member lengths at the end of this cycle; nodes_ref: (9, 3) [m] reference
    configuration (interpolated knots); y_ref: (12,) its task outputs; ydot_ff: (12,)
    feed-forward task velocity [m/s, rad/s]; sigma: (4,) support surfaces (NONE = not a
    support); approach: (4,) surface a wheel must reach (NONE = none); plan_phase: 0..4, 5 when
    finished; progress: s in [0, 1] within the plan phase; knot: index of the target knot in the
    flattened list; contact_phase: ContactPhase value of the target knot (255 if none); mode;
    note: human-readable hold/wait reason ("" when tracking normally); tau: segment phase.
    """

    l_ref: FloatArray
    nodes_ref: FloatArray
    y_ref: FloatArray
    ydot_ff: FloatArray
    sigma: tuple[Surface, ...]
    approach: tuple[Surface, ...]
    plan_phase: int
    progress: float
    knot: int
    contact_phase: int
    mode: SequencerMode
    note: str
    tau: float

    @property
    def finished(self) -> bool:
        return self.mode == SequencerMode.FINISHED


@dataclass(frozen=True)
class _Knot:
    phase: int
    s: float
    s_prev: float  # progress of the previous knot of the same phase (0 at a phase's first)
    lengths: FloatArray
    nodes: FloatArray
    y: FloatArray
    surfaces: tuple[Surface, ...]
    contact_phase: int


NONE4: tuple[Surface, ...] = (Surface.NONE,) * N_WHEELS
_CONTACT_SURFACES = {int(s): s for s in (Surface.GROUND, Surface.WALL, Surface.TOP)}


class Sequencer:
    """State machine over the knots of one plan (see the module docstring)."""

    def __init__(
        self,
        plan: StepPlan,
        config: ControllerConfig,
        params: TrussParams = DEFAULT_PARAMS,
        *,
        gate_lengths: bool = True,
    ) -> None:
        validate_plan(plan, params)
        self.plan = plan
        self.gate_lengths = gate_lengths
        self.config = config
        self.params = params
        surfaces = plan_knot_surfaces(plan, config.contact_gap_threshold, params)
        knots: list[_Knot] = []
        i = 0
        for p, ph in enumerate(plan.phases):
            prev = 0.0
            for k, s in zip(ph.knots, np.asarray(ph.knot_progress, dtype=float), strict=True):
                surf = surfaces[i]
                cp = classify_phase(surf)
                knots.append(
                    _Knot(
                        p,
                        float(s),
                        prev,
                        np.asarray(k.lengths, dtype=float),
                        np.asarray(k.nodes, dtype=float),
                        task_outputs(k.nodes, params),
                        surf,
                        int(cp) if cp is not None else int(ph.contact_phase),
                    )
                )
                prev = float(s)
                i += 1
        self.knots: tuple[_Knot, ...] = tuple(knots)
        self._k = 0  # index of the target knot
        self._tau = 0.0
        self._started = False
        self._finished = False
        self._l_s = np.zeros(N_MEMBERS)
        self._p_s = np.zeros((N_NODES, 3))
        self._y_s = np.zeros(N_TASK)
        self._surf_s: tuple[Surface, ...] = NONE4
        self._T = 1.0
        self._rot_sk = np.zeros(3)
        self._contact = list(NONE4)
        self._candidate = list(NONE4)
        self._count = [0] * N_WHEELS
        #: (tau, (l_ref, nodes_ref, y_ref)) of the last reference on the current segment: the
        #: next cycle's lag check is at that tau (tau advances after the check): reused
        self._ref_at: tuple[float, tuple[FloatArray, FloatArray, FloatArray]] | None = None
        self._ff = np.zeros(N_TASK)
        self._n_approach = 0
        self.approach_names: tuple[str, ...] = ()

    # -- public -----------------------------------------------------------------------------------

    @property
    def n_knots(self) -> int:
        return len(self.knots)

    @property
    def finished(self) -> bool:
        return self._finished

    @property
    def measured_contacts(self) -> tuple[Surface, ...]:
        """Debounced measured surface of each wheel."""
        return tuple(self._contact)

    def set_config(self, config: ControllerConfig) -> None:
        self.config = config

    @property
    def started(self) -> bool:
        """Whether the first segment has started (at the first state it was updated with)."""
        return self._started

    def active_wheels(self) -> tuple[int, ...]:
        """Wheels whose contact the current segment acts on: a support at its start or its
        target knot (all four before the first update, none once finished)."""
        if self._finished:
            return ()
        if not self._started:
            return tuple(range(N_WHEELS))
        kn = self.knots[self._k]
        return tuple(
            w
            for w in range(N_WHEELS)
            if self._surf_s[w] != Surface.NONE or kn.surfaces[w] != Surface.NONE
        )

    def update(
        self, state: TrussStateSample, measured_outputs: FloatArray | None = None
    ) -> Reference:
        """Advance one control period with the measured state and return the reference.

        ``measured_outputs`` may pass ``task_outputs(state.nodes, params)`` (12,) when the
        caller has it (the control loop shares it with the QP); None computes it here.
        """
        nodes = np.asarray(state.nodes, dtype=float)
        lengths = np.asarray(state.lengths, dtype=float)
        if nodes.shape != (N_NODES, 3) or lengths.shape != (N_MEMBERS,):
            raise StateError(
                f"state nodes/lengths must be (9, 3)/(21,), got {nodes.shape}/{lengths.shape}"
            )
        raw = self._raw_contacts(state)
        if not self._started:
            self._contact = list(raw)
            self._candidate = list(raw)
            self._add_squaring(nodes, tuple(raw))
            self._start_segment(0, lengths, nodes, tuple(raw))
            self._started = True
        else:
            self._debounce(raw)
        if self._finished:
            return self._reference(
                nodes,
                lengths,
                advancing=False,
                mode=SequencerMode.FINISHED,
                note="plan finished",
                approach=NONE4,
            )
        cfg = self.config
        kn = self.knots[self._k]
        meas = tuple(self._contact)
        lost = [
            w
            for w in range(N_WHEELS)
            if self._surf_s[w] == kn.surfaces[w] != Surface.NONE and meas[w] != kn.surfaces[w]
        ]
        missing = [
            w
            for w in range(N_WHEELS)
            if kn.surfaces[w] != Surface.NONE and meas[w] != kn.surfaces[w]
        ]
        advancing = False
        mode = SequencerMode.TRACKING
        note = ""
        approach = list(NONE4)
        y = task_outputs(nodes, self.params) if measured_outputs is None else measured_outputs
        if self._tau < 1.0:
            l_ref, _, y_ref = self._reference_at(self._tau)
            lag_l = float(np.abs(lengths - l_ref).max())
            # task position lag: the ARRIVAL_ROWS of task_error (no rotation rows among them)
            lag_y = float(np.abs((y_ref - y)[ARRIVAL_ROWS]).max())
            if lost:
                mode = SequencerMode.HOLDING
                note = "holding: support lost: " + self._describe(lost, kn.surfaces, meas)
                for w in lost:
                    approach[w] = kn.surfaces[w]
            elif (self.gate_lengths and lag_l > cfg.lag_length_max) or lag_y > cfg.lag_task_max:
                note = (
                    f"reference waiting for the robot (length lag {lag_l * 1e3:.1f} mm, "
                    f"task lag {lag_y * 1e3:.1f} mm)"
                )
            else:
                self._tau = min(1.0, self._tau + cfg.dt / self._T)
                advancing = True
        else:
            err_l = float(np.abs(lengths - kn.lengths).max())
            e = task_error(nodes, kn.y, kn.nodes, self.params, y)
            err_y = float(np.abs(e[ARRIVAL_ROWS]).max())
            rp = e[_ROLL_PITCH]
            err_r = math.sqrt(float(rp @ rp))  # roll and pitch (np.linalg.norm, the same dot)
            err_yaw = abs(float(e[_YAW]))
            err_lat = abs(float(e[_COM_Y]))
            converged = (
                (err_l < cfg.knot_length_tolerance or not self.gate_lengths)
                and err_y < cfg.knot_task_tolerance
                and err_r < cfg.knot_angle_tolerance
                and err_yaw < cfg.knot_yaw_tolerance
                and err_lat < cfg.knot_lateral_tolerance
            )
            if missing:
                mode = SequencerMode.HOLDING
                note = (
                    f"holding at knot {self._k}: required contact not established: "
                    + self._describe(missing, kn.surfaces, meas)
                )
                for w in missing:
                    approach[w] = kn.surfaces[w]
            elif converged:
                if self._k == self.n_knots - 1:
                    self._finished = True
                    return self._reference(
                        nodes,
                        lengths,
                        advancing=False,
                        mode=SequencerMode.FINISHED,
                        note="plan finished",
                        approach=NONE4,
                    )
                self._start_segment(self._k + 1, kn.lengths, kn.nodes, kn.surfaces)
                self._tau = min(1.0, cfg.dt / self._T)
                advancing = True
            else:
                note = (
                    f"settling at knot {self._k} (length error {err_l * 1e3:.2f} mm, task "
                    f"error {err_y * 1e3:.1f} mm, roll/pitch {err_r:.3f} rad, yaw "
                    f"{err_yaw:.3f} rad, lateral {err_lat * 1e3:.1f} mm)"
                )
        return self._reference(
            nodes, lengths, advancing=advancing, mode=mode, note=note, approach=tuple(approach)
        )

    def reference_at(self, knot: int, tau: float, state: TrussStateSample) -> Reference:
        """Reference on segment ``knot`` at phase ``tau``, from knot-1 (benchmarks, tests).

        Re-targets the sequencer: the segment starts at the previous knot (the plan's nominal for
        knot 0) and the measured contacts are taken from ``state`` without debouncing.
        """
        if not 0 <= knot < self.n_knots - self._n_approach:
            raise IndexError(f"knot {knot} outside [0, {self.n_knots - self._n_approach})")
        knot += self._n_approach
        if knot == 0:
            surf0 = PHASE_SURFACES[ContactPhase.GROUND]
            self._start_segment(0, self.plan.nominal.lengths, self.plan.nominal.nodes, surf0)
        else:
            kp = self.knots[knot - 1]
            self._start_segment(knot, kp.lengths, kp.nodes, kp.surfaces)
        raw = self._raw_contacts(state)
        self._contact = list(raw)
        self._candidate = list(raw)
        self._started = True
        self._finished = False
        self._tau = float(np.clip(tau, 0.0, 1.0))
        kn = self.knots[knot]
        approach = tuple(
            kn.surfaces[w]
            if (kn.surfaces[w] != Surface.NONE and self._tau >= 1.0 and raw[w] != kn.surfaces[w])
            else Surface.NONE
            for w in range(N_WHEELS)
        )
        return self._reference(
            np.asarray(state.nodes, dtype=float),
            np.asarray(state.lengths, dtype=float),
            advancing=self._tau < 1.0,
            mode=SequencerMode.TRACKING,
            note="",
            approach=approach,
        )

    @property
    def n_approach(self) -> int:
        """Number of squaring knots in front of the plan's first knot (0: none)."""
        return self._n_approach

    # -- internals ------------------------------------------------------------------------------

    def _add_squaring(self, nodes: FloatArray, surfaces: tuple[Surface, ...]) -> None:
        """Put the squaring knots (:mod:`.squaring`) in front of the plan's knots when the robot
        starts on the ground turned against the plan's start pose."""
        ground = PHASE_SURFACES[ContactPhase.GROUND]
        if tuple(surfaces) != ground or self.knots[0].phase != 0:
            return
        approach = squaring_knots(
            self.plan.nominal.nodes,
            nodes,
            yaw_threshold=self.config.squaring_yaw_threshold,
            margin=2.0 * self.config.stroke_margin,
            params=self.params,
        )
        if not approach:
            return
        extra = tuple(
            _Knot(
                0,
                0.0,
                0.0,
                k.lengths,
                k.nodes,
                task_outputs(k.nodes, self.params),
                ground,
                int(ContactPhase.GROUND),
            )
            for k in approach
        )
        self.knots = extra + self.knots
        self._n_approach = len(extra)
        self.approach_names = tuple(k.name for k in approach)

    @staticmethod
    def _raw_contacts(state: TrussStateSample) -> list[Surface]:
        surf = np.asarray(state.wheel_surface).reshape(-1)
        cont = np.asarray(state.wheel_contact).reshape(-1)
        if surf.shape != (N_WHEELS,) or cont.shape != (N_WHEELS,):
            raise StateError("wheel_surface and wheel_contact must have 4 entries")
        return [
            _CONTACT_SURFACES.get(int(v), Surface.NONE) if c else Surface.NONE
            for v, c in zip(surf.tolist(), cont.tolist(), strict=True)
        ]

    def _debounce(self, raw: list[Surface]) -> None:
        n = self.config.contact_debounce_cycles
        for w in range(N_WHEELS):
            if raw[w] == self._contact[w]:
                self._candidate[w] = raw[w]
                self._count[w] = 0
                continue
            if raw[w] == self._candidate[w]:
                self._count[w] += 1
            else:
                self._candidate[w] = raw[w]
                self._count[w] = 1
            if self._count[w] >= n:
                self._contact[w] = raw[w]
                self._count[w] = 0

    def _start_segment(
        self, k: int, l_s: FloatArray, p_s: FloatArray, surf_s: tuple[Surface, ...]
    ) -> None:
        cfg = self.config
        kn = self.knots[k]
        self._k = k
        self._tau = 0.0
        self._l_s = np.asarray(l_s, dtype=float).copy()
        self._p_s = np.asarray(p_s, dtype=float).reshape(N_NODES, 3).copy()
        self._y_s = task_outputs(self._p_s, self.params)
        self._surf_s = tuple(surf_s)
        self._ref_at = None
        self._rot_sk = rotation_between(self._p_s, kn.nodes)
        dl = float(np.max(np.abs(kn.lengths - self._l_s)))
        dy = float(np.max(np.abs((kn.y - self._y_s)[POSITION_ROWS])))
        dth = float(np.linalg.norm(self._rot_sk))
        self._T = max(
            dl / (cfg.reference_rate_fraction * cfg.member_rate_limit),
            dy / cfg.reference_task_speed,
            dth / cfg.reference_angular_speed,
            cfg.dt,
        )
        # feed-forward while advancing: the segment's task velocity
        self._ff = (kn.y - self._y_s) / self._T
        self._ff[ROTATION_ROWS] = self._rot_sk / self._T

    def _reference_at(self, tau: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(l_ref (21,), nodes_ref (9, 3), y_ref (12,)) at phase ``tau`` of the current segment
        (the last reference's arrays when at the same tau; callers must not modify them)."""
        if self._ref_at is not None and self._ref_at[0] == tau:
            return self._ref_at[1]
        l_ref, p_ref = self._interp(tau)
        out = (l_ref, p_ref, task_outputs(p_ref, self.params))
        self._ref_at = (tau, out)
        return out

    def _interp(self, tau: float) -> tuple[FloatArray, FloatArray]:
        kn = self.knots[self._k]
        return (
            self._l_s + tau * (kn.lengths - self._l_s),
            self._p_s + tau * (kn.nodes - self._p_s),
        )

    def _sigma(self, meas: tuple[Surface, ...]) -> tuple[Surface, ...]:
        kn = self.knots[self._k]
        out = []
        for w in range(N_WHEELS):
            m = meas[w]
            ok = (
                m != Surface.NONE
                and kn.surfaces[w] != Surface.NONE
                and m in (self._surf_s[w], kn.surfaces[w])
            )
            out.append(m if ok else Surface.NONE)
        return tuple(out)

    @staticmethod
    def _describe(wheels: list[int], want: tuple[Surface, ...], meas: tuple[Surface, ...]) -> str:
        return ", ".join(
            f"{WHEEL_NAMES[w]} expected on {want[w].name}, measured {meas[w].name}" for w in wheels
        )

    def _reference(
        self,
        nodes: FloatArray,
        lengths: FloatArray,
        *,
        advancing: bool,
        mode: SequencerMode,
        note: str,
        approach: tuple[Surface, ...],
    ) -> Reference:
        kn = self.knots[self._k]
        tau = 1.0 if mode == SequencerMode.FINISHED else self._tau
        l_ref, p_ref, y_ref = self._reference_at(tau)
        finished = mode == SequencerMode.FINISHED
        return Reference(
            l_ref=l_ref.copy(),
            nodes_ref=p_ref.copy(),
            y_ref=y_ref.copy(),
            ydot_ff=self._ff.copy() if advancing else np.zeros(N_TASK),
            sigma=self._sigma(tuple(self._contact)),
            approach=approach,
            plan_phase=FINISHED_PHASE if finished else kn.phase,
            progress=1.0 if finished else kn.s_prev + tau * (kn.s - kn.s_prev),
            knot=self._k - self._n_approach,
            contact_phase=kn.contact_phase,
            mode=mode,
            note=note,
            tau=tau,
        )


__all__ = ["FINISHED_PHASE", "Reference", "Sequencer", "SequencerMode"]
