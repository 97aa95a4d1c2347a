"""The core's enumerations carry the values of the message constants they stand for, so that no
package has to copy a TrussState constant by hand."""

from __future__ import annotations

import pytest

from geotruss_core.truss.contact import PHASE_UNKNOWN, ContactPhase, Surface

msg = pytest.importorskip("geotruss_msgs.msg")


def test_surfaces_are_the_message_surfaces() -> None:
    for surface in Surface:
        assert getattr(msg.TrussState, f"SURFACE_{surface.name}") == surface.value


def test_phases_are_the_message_phases() -> None:
    for phase in ContactPhase:
        assert getattr(msg.TrussState, f"PHASE_{phase.name}") == phase.value
    assert msg.TrussState.PHASE_UNKNOWN == PHASE_UNKNOWN
