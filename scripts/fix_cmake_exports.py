#!/usr/bin/env python3
"""Re-point the hard-coded include paths in the ROS wheels' exported CMake targets.

The ``ros-jazzy-*`` wheels on PyPI are built in a manylinux container and their
``share/**/*Export.cmake`` files name ``/opt/python/cp311-cp311/...`` include directories
that do not exist anywhere else. CMake then refuses the imported targets (``includes
non-existent path "/opt/python/cp311-cp311/include/python3.11"``). This script rewrites
those paths to the running interpreter's include directory and numpy's include directory.

Run it with the venv's own python; it is idempotent and prints how many files it changed.
Usage: python scripts/fix_cmake_exports.py [PREFIX]   (PREFIX defaults to sys.prefix)
"""

from __future__ import annotations

import re
import sys
import sysconfig
from pathlib import Path

# /opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include  -> numpy include
# /opt/python/cp311-cp311/include/python3.11                                 -> Python include
_NUMPY_RE = re.compile(
    r"/opt/python/cp3\d+-cp3\d+/lib/python3\.\d+/site-packages/numpy/\S*?include"
)
_PY_RE = re.compile(r"/opt/python/cp3\d+-cp3\d+/include/python3\.\d+")


def fix(prefix: Path) -> int:
    import numpy

    py_inc = sysconfig.get_paths()["include"]
    np_inc = numpy.get_include()
    if not (Path(py_inc) / "Python.h").is_file():
        sys.exit(
            f"fix_cmake_exports: {py_inc}/Python.h not found; install the Python development "
            "headers (Debian: apt-get install python3.11-dev)"
        )
    changed = 0
    share = prefix / "share"
    for path in sorted(share.glob("**/*Export*.cmake")):
        text = path.read_text()
        if "/opt/python/" not in text:
            continue
        new = _NUMPY_RE.sub(np_inc, text)
        new = _PY_RE.sub(py_inc, new)
        if new != text:
            path.write_text(new)
            changed += 1
    left = [p for p in share.glob("**/*.cmake") if "/opt/python/cp" in p.read_text()]
    if left:
        sys.exit(f"fix_cmake_exports: /opt/python paths remain in {left[0]} (+{len(left) - 1})")
    return changed


def main() -> None:
    prefix = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(sys.prefix)
    n = fix(prefix)
    print(f"fix_cmake_exports: {n} file(s) re-pointed under {prefix / 'share'}")


if __name__ == "__main__":
    main()
