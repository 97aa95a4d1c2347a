"""Fixtures of the recording tests; helpers live in recording_*.py beside this file."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from recording_support import ros_test_env  # beside this file: pytest puts its folder on sys.path


@pytest.fixture
def ros_env() -> Iterator[dict[str, str]]:
    """A ROS environment on a domain id that no other test graph on this machine holds."""
    from geotruss_core import ros_environment as rosenv

    with rosenv.reserve_domain_id() as domain_id:
        yield ros_test_env(domain_id)
