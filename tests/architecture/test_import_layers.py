"""The packages' imports run one way: messages, core, rclpy helpers, the five node packages,
bring-up, experiments."""

from __future__ import annotations

from pathlib import Path

import pytest
from import_layers import LAYERS, package_sources, violations

REPO = Path(__file__).resolve().parents[2]


def test_every_package_is_checked() -> None:
    for package in LAYERS:
        if package == "geotruss_msgs":
            continue  # interfaces only: no Python sources
        assert package_sources(REPO, package), f"no Python sources found for {package}"


def test_no_import_crosses_a_layer_the_wrong_way() -> None:
    found = violations(REPO)
    assert not found, "imports against the layers:\n" + "\n".join(map(str, found))


def _plant(root: Path, package: str, name: str, source: str) -> None:
    d = root / package / package
    d.mkdir(parents=True, exist_ok=True)
    (d / name).write_text(source)


@pytest.mark.parametrize(
    ("package", "source", "imported", "rule"),
    [
        (
            "geotruss_control",
            "from geotruss_bringup import launcher\n",
            "geotruss_bringup",
            "upward",
        ),
        (
            "geotruss_control",
            "def f():\n    import geotruss_planner.planning\n",
            "geotruss_planner",
            "same layer",
        ),
        ("geotruss_hw", "from geotruss_sim.sim import TrussSim\n", "geotruss_sim", "same layer"),
        ("geotruss_core", "import rclpy\n", "rclpy", "the core imports no ROS or MuJoCo"),
        ("geotruss_core", "from geotruss_rclpy import spin_wait\n", "geotruss_rclpy", "upward"),
        ("geotruss_recording", "import mujoco\n", "mujoco", "the robot graph needs no MuJoCo"),
    ],
)
def test_the_checker_catches_a_planted_import(
    tmp_path: Path, package: str, source: str, imported: str, rule: str
) -> None:
    _plant(tmp_path, package, "planted.py", source)
    found = violations(tmp_path)
    assert [(v.package, v.imported, v.rule) for v in found] == [(package, imported, rule)]


def test_the_checker_allows_downward_and_relative_imports(tmp_path: Path) -> None:
    _plant(
        tmp_path,
        "geotruss_experiments",
        "ok.py",
        "from geotruss_sim import mjcf\nfrom geotruss_core.truss import MEMBERS\nfrom . import x\n",
    )
    _plant(tmp_path, "geotruss_core", "ok.py", "import numpy\nfrom .truss import geometry\n")
    assert violations(tmp_path) == []
