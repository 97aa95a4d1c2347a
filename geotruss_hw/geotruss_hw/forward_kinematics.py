"""The forward kinematics the bridge uses to turn measured member lengths into node positions.

The bridge needs only a callable ``fk(lengths (21,) [m], guess_nodes (9, 3) [m]) -> result`` with
``nodes``, ``residual``, ``success`` and ``message`` (:class:`FKLike`); a test may pass its own.
By default it is the truss model's Newton forward kinematics, warm-started from the previous
cycle's nodes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

from geotruss_core.truss.kinematics import FKResult, forward_kinematics
from geotruss_hw.bridge_values import FloatArray

__all__ = ["FKFunction", "FKLike", "load_forward_kinematics", "measured_forward_kinematics"]


class FKLike(Protocol):
    """What the bridge reads from a forward-kinematics result (e.g. FKResult)."""

    @property
    def nodes(self) -> Any: ...

    @property
    def residual(self) -> float: ...

    @property
    def success(self) -> bool: ...

    @property
    def message(self) -> str: ...


FKFunction = Callable[[FloatArray, FloatArray], FKLike]


def measured_forward_kinematics(lengths: FloatArray, guess_nodes: FloatArray) -> FKResult:
    """Forward kinematics of measured lengths (21,) [m] from ``guess_nodes`` (9, 3) [m].

    Measured lengths may lie a little outside the nominal stroke (encoder at an end-stop, soft
    limits in simulation), so the stroke check is off: the bridge reports what it measured.
    """
    return forward_kinematics(lengths, guess_nodes, check_stroke=False)


def load_forward_kinematics() -> FKFunction:
    """The bridge's default forward kinematics (:func:`measured_forward_kinematics`)."""
    return measured_forward_kinematics
