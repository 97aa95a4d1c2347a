"""Every package declares what it imports (package.xml rosdep keys, or a documented pip
requirement where no key exists), and the checker catches a planted undeclared import."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest
from import_layers import LAYERS
from package_dependencies import (
    PIP_ONLY,
    PIP_REQUIREMENTS,
    ROSDEP_KEYS,
    declared_keys,
    pip_requirements,
    undeclared,
)

REPO = Path(__file__).resolve().parents[2]


def test_every_import_is_declared() -> None:
    found = undeclared(REPO)
    assert not found, "undeclared imports:\n" + "\n".join(map(str, found))


def test_no_package_xml_names_a_pip_only_module_as_a_key() -> None:
    """Keys that the ROS index does not have (mcap, mujoco ...) would make rosdep fail."""
    invented = {
        "mujoco",
        "python3-mcap",
        "python3-mcap-ros2-support",
        "python3-cantools",
        "casadi",
        "python3-rosbags",
        "rosbags",
    }
    for package in LAYERS:
        keys = declared_keys(REPO / package / "package.xml")
        assert not keys & invented, f"{package}/package.xml: {sorted(keys & invented)}"


def test_pip_requirements_match_the_pinned_versions() -> None:
    """The documented pip requirements carry the versions of requirements.txt and a reason."""
    pins = dict(
        re.findall(r"^([A-Za-z0-9_.-]+)==(\S+)", (REPO / "requirements.txt").read_text(), re.M)
    )
    text = (REPO / PIP_REQUIREMENTS).read_text()
    for dist in PIP_ONLY.values():
        m = re.search(rf"^{re.escape(dist)}==(\S+)\s+#\s*(.+)$", text, re.M)
        assert m, f"{dist} missing from {PIP_REQUIREMENTS} (with '# packages: reason')"
        assert m.group(1) == pins[dist], f"{dist}: {m.group(1)} != requirements.txt {pins[dist]}"
        assert ":" in m.group(2), f"{dist}: the comment names the packages, then the reason"
    assert set(ROSDEP_KEYS).isdisjoint(PIP_ONLY)


def _copy_tree(tmp_path: Path) -> Path:
    for package in LAYERS:
        src = REPO / package
        if (src / "package.xml").is_file():
            (tmp_path / package).mkdir()
            shutil.copy(src / "package.xml", tmp_path / package / "package.xml")
        (tmp_path / package / package).mkdir(parents=True, exist_ok=True)
    (tmp_path / "docker").mkdir()
    shutil.copy(REPO / PIP_REQUIREMENTS, tmp_path / PIP_REQUIREMENTS)
    return tmp_path


@pytest.mark.parametrize(
    ("package", "source", "imported", "needs"),
    [
        ("geotruss_planner", "import scipy.linalg\n", "scipy", "python3-scipy"),
        ("geotruss_control", "def f():\n    import cantools\n", "cantools", "python3-cantools-pip"),
        ("geotruss_hw", "from sensor_msgs.msg import JointState\n", "sensor_msgs", "sensor_msgs"),
        ("geotruss_planner", "from geotruss_hw import bridge\n", "geotruss_hw", "geotruss_hw"),
        ("geotruss_hw", "import mcap\n", "mcap", "no rosdep key: list mcap for geotruss_hw"),
        ("geotruss_core", "import torch\n", "torch", "not in the import -> rosdep key table"),
    ],
)
def test_the_checker_catches_a_planted_undeclared_import(
    tmp_path: Path, package: str, source: str, imported: str, needs: str
) -> None:
    root = _copy_tree(tmp_path)
    (root / package / package / "planted.py").write_text(source)
    found = undeclared(root)
    assert [(u.package, u.imported) for u in found] == [(package, imported)]
    assert needs in found[0].needs


def test_the_checker_accepts_declared_imports(tmp_path: Path) -> None:
    root = _copy_tree(tmp_path)
    (root / "geotruss_recording" / "geotruss_recording" / "ok.py").write_text(
        "import numpy, json\nimport mcap.reader\nfrom rclpy.node import Node\nfrom . import x\n"
    )
    assert undeclared(root) == []
    assert "geotruss_recording" in pip_requirements(root / PIP_REQUIREMENTS)["mcap"]
