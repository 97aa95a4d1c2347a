"""Values the hardware bridge hands to and from its owner: set-points, state, status.

Arrays are in the order of ``geotruss_core.truss.geometry`` (21 members, 4 wheels FL FR RL RR,
9 nodes), in SI units; ``stamp`` is the bridge time the owner passed to the cycle [s].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from geotruss_hw.fault_events import FaultEvent
from geotruss_hw.protocol import ModuleFault, ModuleState

FloatArray = NDArray[np.float64]

__all__ = [
    "BridgeStatus",
    "CycleResult",
    "FloatArray",
    "ModuleReport",
    "ModuleSetpoints",
    "StateSample",
]


@dataclass(frozen=True, eq=False)
class ModuleSetpoints:
    """The set-points of one cycle for all 25 modules, as the bridge sends them on the bus.

    Member rates (RATE mode) or, with ``length_targets``, pin-to-pin length targets (POSITION
    mode); wheel speeds; ``stop`` holds every module.  Not the ``geotruss_msgs/ActuatorCommand``
    message (the node converts it into this) and not ``geotruss_core.step_plan``'s
    ``ActuatorCommandSample`` (the controller's record of what it commanded).
    """

    member_rates: FloatArray  # (21,) m/s
    wheel_speeds: FloatArray  # (4,) rad/s
    stop: bool = False
    length_targets: FloatArray | None = None  # (21,) pin-to-pin m: POSITION mode instead


@dataclass(frozen=True, eq=False)
class StateSample:
    """The truss state of one cycle, built only when every module has fresh feedback."""

    stamp: float  # bridge time of the cycle [s]
    lengths: FloatArray  # (21,) pin-to-pin [m]
    rates: FloatArray  # (21,) [m/s]
    forces: FloatArray  # (21,) [N], + tension
    wheel_speeds: FloatArray  # (4,) [rad/s]
    wheel_torques: FloatArray  # (4,) [N m]
    nodes: FloatArray  # (9, 3) [m]
    fk_success: bool
    fk_residual: float
    fk_message: str
    motion_allowed: bool
    wheel_angles: FloatArray  # (4,) [rad], mod 2 pi as on the bus
    force_ok: NDArray[np.bool_]  # (21,) False where the member module reports a fault


@dataclass(frozen=True)
class ModuleReport:
    """What the bridge knows about one module (a row of the node's diagnostics)."""

    node_id: int
    name: str
    state: ModuleState | None  # None: never heard from
    faults: ModuleFault
    heartbeat_age: float  # s since the last heartbeat (inf: never)
    feedback_age: float  # s since the last valid feedback (inf: never)
    garbled: int
    sequence_errors: int
    position: float  # member extension [m] / wheel angle [rad] (nan: none yet)
    velocity: float


@dataclass(frozen=True)
class BridgeStatus:
    """The bridge's state at ``stamp``: bus, motion permission, faults, modules, counters."""

    stamp: float
    bus_open: bool
    motion_allowed: bool
    estop: bool
    command_fresh: bool
    latched: tuple[FaultEvent, ...]
    warnings: tuple[FaultEvent, ...]
    modules: tuple[ModuleReport, ...]
    counters: dict[str, int]


@dataclass(frozen=True, eq=False)
class CycleResult:
    """The outcome of one :meth:`~geotruss_hw.bridge.HardwareBridge.cycle`."""

    sample: StateSample | None
    events: tuple[FaultEvent, ...]
    frames_sent: int
    holding: bool  # every module was told to hold this cycle
    #: the state estimator's outcome for ``sample`` (geotruss_hw.bridge_estimation
    #: .EstimationOutcome; None when there is no sample)
    estimation: Any = None
