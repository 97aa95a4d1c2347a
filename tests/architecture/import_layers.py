"""The package layers and a checker of the imports that cross them.

A package may import only packages on a lower layer (and itself). Packages on one layer do not
import each other: the controller does not call the planner, sim and hw stand side by side.
The core imports no ROS client library and no messages. The packages of the robot graph import
no MuJoCo, so the robot computer's install does not need it.

Every import statement counts, also one inside a function: a lazy import is still a dependency.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

#: layer of each first-party package, bottom (0) to top
LAYERS: dict[str, int] = {
    "geotruss_msgs": 0,
    "geotruss_core": 1,
    "geotruss_rclpy": 2,
    "geotruss_planner": 3,
    "geotruss_control": 3,
    "geotruss_sim": 3,
    "geotruss_hw": 3,
    "geotruss_recording": 3,
    "geotruss_bringup": 4,
    "geotruss_experiments": 5,
}

#: top-level modules the core must not import: it runs without ROS
CORE_FORBIDDEN = ("rclpy", "rcl_interfaces", "rosidl_runtime_py", "geotruss_msgs", "mujoco")

#: packages the robot computer runs; none of them may import MuJoCo
ROBOT_PACKAGES = (
    "geotruss_core",
    "geotruss_rclpy",
    "geotruss_planner",
    "geotruss_control",
    "geotruss_hw",
    "geotruss_recording",
    "geotruss_bringup",
)


@dataclass(frozen=True)
class Violation:
    """One import that breaks a layer rule (``line`` is 1-based)."""

    path: Path
    line: int
    package: str
    imported: str
    rule: str

    def __str__(self) -> str:
        return f"{self.path}:{self.line}: {self.package} imports {self.imported} ({self.rule})"


def imported_modules(source: str) -> list[tuple[int, str]]:
    """(line, absolute top-level module) of every import in ``source``; relative ones are skipped
    (they stay inside the package)."""
    out: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out.extend((node.lineno, a.name.split(".")[0]) for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.append((node.lineno, node.module.split(".")[0]))
    return out


def package_sources(root: Path, package: str) -> list[Path]:
    """The Python files of ``package``: ``root/<package>/<package>/**.py`` and its launch files."""
    base = root / package
    files = sorted((base / package).rglob("*.py")) if (base / package).is_dir() else []
    files += sorted((base / "launch").glob("*.py")) if (base / "launch").is_dir() else []
    return files


def check_file(path: Path, package: str) -> list[Violation]:
    """The layer violations of one file of ``package``."""
    own = LAYERS[package]
    found: list[Violation] = []
    for line, mod in imported_modules(path.read_text()):
        if mod in LAYERS and mod != package and LAYERS[mod] >= own:
            rule = "same layer" if LAYERS[mod] == own else "upward"
            found.append(Violation(path, line, package, mod, rule))
        if package == "geotruss_core" and mod in CORE_FORBIDDEN:
            found.append(Violation(path, line, package, mod, "the core imports no ROS or MuJoCo"))
        if package in ROBOT_PACKAGES and mod == "mujoco":
            found.append(Violation(path, line, package, mod, "the robot graph needs no MuJoCo"))
    return found


def violations(root: Path) -> list[Violation]:
    """Every layer violation in the checkout at ``root``."""
    return [
        v
        for package in LAYERS
        for path in package_sources(root, package)
        for v in check_file(path, package)
    ]
