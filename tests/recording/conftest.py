"""Fixtures of the recording tests; helpers live in recording_*.py beside this file."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

_HERE = str(Path(__file__).resolve().parent)
if _HERE not in sys.path:
    sys.path.insert(0, _HERE)

from recording_support import ros_test_env  # noqa: E402


@pytest.fixture
def ros_env() -> Iterator[dict[str, str]]:
    """A ROS environment on a domain id that no other test graph on this machine holds."""
    from geotruss_core import ros_environment as rosenv

    with rosenv.reserve_domain_id() as domain_id:
        yield ros_test_env(domain_id)
