"""Every import of a package is declared: in its package.xml under its rosdep key, or, where the
ROS index has no key, as a documented pip requirement.

The rosdep keys are those of the ROS index (rosdistro ``rosdep/base.yaml`` and
``rosdep/python.yaml``, and the Jazzy distribution for ROS packages such as ``proxsuite``).
A ``*-pip`` key (``casadi-pip``) is a real key whose installer is pip: rosdep installs it.
Imports with no key are listed in :data:`PIP_ONLY` and must appear in :data:`PIP_REQUIREMENTS`
with the packages that need them named in the line's comment, which is what the Dockerfile
installs after ``rosdep install``.
"""

from __future__ import annotations

import re
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from import_layers import LAYERS, imported_modules, package_sources

#: top-level import -> rosdep key (ROS packages and first-party packages are their own key)
ROSDEP_KEYS: dict[str, str] = {
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "yaml": "python3-yaml",
    "matplotlib": "python3-matplotlib",
    "mpl_toolkits": "python3-matplotlib",
    "can": "python3-can",
    "cantools": "python3-cantools-pip",
    "casadi": "casadi-pip",
    "imageio": "python3-imageio",
    "proxsuite": "proxsuite",
}

#: ROS 2 packages imported by their package name (each is its own rosdep key)
ROS_PACKAGES = frozenset(
    {
        "rclpy",
        "rcl_interfaces",
        "builtin_interfaces",
        "std_msgs",
        "std_srvs",
        "geometry_msgs",
        "diagnostic_msgs",
        "rosgraph_msgs",
        "visualization_msgs",
        "sensor_msgs",
        "tf2_msgs",
        "ament_index_python",
        "launch",
        "launch_ros",
        "rosidl_runtime_py",
    }
)

#: top-level import -> pip distribution, for imports the ROS index has no rosdep key for
PIP_ONLY: dict[str, str] = {
    "mujoco": "mujoco",
    "mcap": "mcap",
    "mcap_ros2": "mcap-ros2-support",
    "rosbags": "rosbags",
    "dask": "dask",
    "distributed": "distributed",
    "foxglove": "foxglove-sdk",
}

#: the documented pip requirements (``name==version  # pkg, pkg: reason``)
PIP_REQUIREMENTS = Path("docker") / "requirements-docker.txt"

#: package.xml tags that make a dependency available at run time
RUN_DEPENDS = ("depend", "exec_depend")


@dataclass(frozen=True)
class Undeclared:
    """One import that its package does not declare (``line`` is 1-based)."""

    path: Path
    line: int
    package: str
    imported: str
    needs: str

    def __str__(self) -> str:
        return f"{self.path}:{self.line}: {self.package} imports {self.imported}: {self.needs}"


def declared_keys(package_xml: Path) -> set[str]:
    """The run-time dependency keys of a package.xml (``<depend>``, ``<exec_depend>``)."""
    root = ET.parse(package_xml).getroot()
    return {el.text.strip() for tag in RUN_DEPENDS for el in root.iter(tag) if el.text}


def pip_requirements(path: Path) -> dict[str, set[str]]:
    """pip distribution (normalised) -> the packages its comment names, from ``path``."""
    out: dict[str, set[str]] = {}
    if not path.is_file():
        return out
    for raw in path.read_text().splitlines():
        req, _, comment = raw.partition("#")
        m = re.match(r"\s*([A-Za-z0-9_.-]+)\s*==", req)
        if not m:
            continue
        who = comment.split(":", 1)[0]
        out[_norm(m.group(1))] = set(re.findall(r"geotruss_[a-z_]+", who))
    return out


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _need(package: str, module: str) -> tuple[str, str] | None:
    """("rosdep", key) or ("pip", distribution) for a third-party or first-party import; None for
    the standard library and the package itself."""
    if module == package or module in sys.stdlib_module_names or module == "__future__":
        return None
    if module in LAYERS or module in ROS_PACKAGES:
        return ("rosdep", module)
    if module in ROSDEP_KEYS:
        return ("rosdep", ROSDEP_KEYS[module])
    if module in PIP_ONLY:
        return ("pip", PIP_ONLY[module])
    return ("unknown", module)


def undeclared(root: Path) -> list[Undeclared]:
    """Every import in the checkout at ``root`` that its package does not declare."""
    pip = pip_requirements(root / PIP_REQUIREMENTS)
    found: list[Undeclared] = []
    for package in LAYERS:
        xml = root / package / "package.xml"
        keys = declared_keys(xml) if xml.is_file() else set()
        for path in package_sources(root, package):
            for line, mod in imported_modules(path.read_text()):
                need = _need(package, mod)
                if need is None:
                    continue
                kind, name = need
                if kind == "rosdep" and name not in keys:
                    msg = f"declare <exec_depend>{name}</exec_depend> in {xml.name}"
                elif kind == "pip" and package not in pip.get(_norm(name), set()):
                    msg = f"no rosdep key: list {name} for {package} in {PIP_REQUIREMENTS}"
                elif kind == "unknown":
                    msg = "not in the import -> rosdep key table (tests/architecture)"
                else:
                    continue
                found.append(Undeclared(path, line, package, mod, msg))
    return found
