"""The ROS 2 / DDS environment every GeoTrussRover process runs with.

One rule, from the project's network policy: DDS discovery stays on this machine
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) unless the user widens it *explicitly*, e.g. with
``geotruss-launch robot --discovery-range SUBNET``. On top of that the defaults that the PyPI
ROS wheels need: ``RMW_IMPLEMENTATION=rmw_fastrtps_cpp`` (without it ``import rclpy`` fails) and
``AMENT_PREFIX_PATH`` including this interpreter's prefix (the venv, where geotruss_msgs is
installed) so that ``ament_index_python`` lookups work.

Use it before ``import rclpy`` in any console script that may run outside the launcher::

    from geotruss_core import ros_environment as rosenv
    rosenv.apply()                      # LOCALHOST, fastrtps, venv on AMENT_PREFIX_PATH
    import rclpy

or build a child environment without touching ``os.environ``::

    env = rosenv.ros_env(discovery_range="SUBNET", domain_id=7)

This module imports nothing outside the standard library, never imports rclpy, and can be run
as a plain file (``python rosenv.py --write-pth``): ``scripts/setup.sh`` does that to install a
``.pth`` hook that gives every python of the venv the same defaults via ``os.environ.setdefault``
(an explicit environment variable still wins there).
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import fcntl
import os
import random
import sys
import sysconfig
from collections.abc import Iterator, Mapping
from pathlib import Path

from geotruss_core.errors import GeoTrussError

DEFAULT_RMW = "rmw_fastrtps_cpp"
DEFAULT_DISCOVERY_RANGE = "LOCALHOST"
#: Values accepted by ``--discovery-range`` (ROS 2 Jazzy also knows OFF and SYSTEM_DEFAULT;
#: OFF is allowed because it is narrower than LOCALHOST).
DISCOVERY_RANGES = ("LOCALHOST", "SUBNET", "OFF")
#: ROS_DOMAIN_ID values that map to valid DDS ports on Linux (0..101 and 215..232 are the
#: ranges that avoid the ephemeral ports; every value up to 232 works with Fast DDS).
MAX_DOMAIN_ID = 232

PTH_NAME = "geotruss_rosenv.pth"

#: Defaults every GeoTrussRover process gets from the venv's start-up hook, besides the DDS
#: ones: single-threaded BLAS and OpenMP (on the 2-core robot computer and CI machines an
#: OpenBLAS worker spinning after a LAPACK call costs the 50 Hz loops milliseconds), and
#: headless MuJoCo rendering. An explicitly set variable wins.
PROCESS_DEFAULTS = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MUJOCO_GL": "egl"}


class RosEnvError(GeoTrussError, ValueError):
    """A discovery range or domain id that the rule does not allow."""


def check_discovery_range(value: str) -> str:
    v = value.strip().upper()
    if v not in DISCOVERY_RANGES:
        raise RosEnvError(f"discovery range {value!r} is not one of {', '.join(DISCOVERY_RANGES)}")
    return v


def check_domain_id(value: int | str) -> int:
    try:
        n = int(value)
    except (TypeError, ValueError):
        raise RosEnvError(
            f"ROS domain id {value!r} is not an integer in [0, {MAX_DOMAIN_ID}]"
        ) from None
    if not 0 <= n <= MAX_DOMAIN_ID:
        raise RosEnvError(f"ROS domain id {n} is outside [0, {MAX_DOMAIN_ID}]")
    return n


def _prepend_path(value: str | None, entry: str) -> str:
    parts = [p for p in (value or "").split(os.pathsep) if p]
    parts = [entry] + [p for p in parts if os.path.abspath(p) != os.path.abspath(entry)]
    return os.pathsep.join(parts)


def ros_env(
    base: Mapping[str, str] | None = None,
    *,
    discovery_range: str | None = None,
    domain_id: int | str | None = None,
    prefix: str | None = None,
) -> dict[str, str]:
    """Return a copy of ``base`` (default ``os.environ``) with the project's ROS/DDS settings.

    - ``ROS_AUTOMATIC_DISCOVERY_RANGE`` is set to ``discovery_range`` when given, else to
      LOCALHOST -- *also* when ``base`` holds another value: widening must be explicit.
      The deprecated ``ROS_LOCALHOST_ONLY`` is removed so that it cannot contradict it.
    - ``RMW_IMPLEMENTATION`` defaults to rmw_fastrtps_cpp (kept when already set).
    - ``prefix`` (default ``sys.prefix``, the venv) is put first on ``AMENT_PREFIX_PATH``.
    - ``ROS_DOMAIN_ID`` is set when ``domain_id`` is given (checked to lie in [0, 232]).
    """
    env = dict(os.environ if base is None else base)
    rng = (
        DEFAULT_DISCOVERY_RANGE
        if discovery_range is None
        else check_discovery_range(discovery_range)
    )
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = rng
    env.pop("ROS_LOCALHOST_ONLY", None)
    if not env.get("RMW_IMPLEMENTATION"):
        env["RMW_IMPLEMENTATION"] = DEFAULT_RMW
    env["AMENT_PREFIX_PATH"] = _prepend_path(env.get("AMENT_PREFIX_PATH"), prefix or sys.prefix)
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(check_domain_id(domain_id))
    return env


def apply(
    *, discovery_range: str | None = None, domain_id: int | str | None = None
) -> dict[str, str]:
    """Apply :func:`ros_env` to ``os.environ`` (call it before ``import rclpy``); returns it."""
    env = ros_env(discovery_range=discovery_range, domain_id=domain_id)
    for key in ("ROS_LOCALHOST_ONLY",):
        os.environ.pop(key, None)
    os.environ.update(env)
    return env


def apply_for_node() -> dict[str, str]:
    """For a node's ``main``: like :func:`apply`, but a discovery range already in the
    environment (set by ``geotruss-launch --discovery-range SUBNET`` or exported by the user)
    is kept, so that an explicit widening reaches every node; unset, it is LOCALHOST."""
    current = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") or None
    return apply(discovery_range=current)


def describe(env: Mapping[str, str] | None = None) -> str:
    """One line naming the settings that matter, for logs."""
    e = os.environ if env is None else env
    return (
        f"ROS_AUTOMATIC_DISCOVERY_RANGE={e.get('ROS_AUTOMATIC_DISCOVERY_RANGE', '(unset)')} "
        f"ROS_DOMAIN_ID={e.get('ROS_DOMAIN_ID', '(unset: 0)')} "
        f"RMW_IMPLEMENTATION={e.get('RMW_IMPLEMENTATION', '(unset)')}"
    )


# --- domain ids for concurrently running test graphs ---

_LOCK_DIR = Path(os.environ.get("GEOTRUSS_DOMAIN_LOCK_DIR", "/tmp"))


#: Environment variable naming the range reserve_domain_id draws from, "LO-HI" (default 1-101),
#: so that several users or CI jobs on one machine can partition the ids between them.
DOMAIN_IDS_VAR = "GEOTRUSS_DOMAIN_IDS"
DEFAULT_DOMAIN_IDS = (1, 101)


def domain_id_range(env: Mapping[str, str] | None = None) -> tuple[int, int]:
    """The (low, high) domain-id range from GEOTRUSS_DOMAIN_IDS ("LO-HI"), else 1-101."""
    text = (os.environ if env is None else env).get(DOMAIN_IDS_VAR, "").strip()
    if not text:
        return DEFAULT_DOMAIN_IDS
    lo_s, sep, hi_s = text.partition("-")
    try:
        if not sep:
            raise ValueError(text)
        lo, hi = check_domain_id(lo_s.strip()), check_domain_id(hi_s.strip())
    except (ValueError, RosEnvError) as err:
        raise RosEnvError(
            f"{DOMAIN_IDS_VAR} must be LO-HI with 0 <= LO <= HI <= {MAX_DOMAIN_ID}, got {text!r}"
        ) from err
    if lo > hi:
        raise RosEnvError(f"{DOMAIN_IDS_VAR} must be LO-HI with LO <= HI, got {text!r}")
    return lo, hi


@contextlib.contextmanager
def reserve_domain_id(low: int | None = None, high: int | None = None) -> Iterator[int]:
    """Hold an unused ROS domain id in [low, high] for the duration of the ``with`` block.

    Without ``low``/``high`` the range is GEOTRUSS_DOMAIN_IDS ("LO-HI"), else 1-101.

    Every process on the machine that reserves through this function (pytest sessions in other
    checkouts too) gets a different id while it holds it: an exclusive ``flock`` on
    ``/tmp/geotruss-ros-domain-<id>.lock``. Use it to keep concurrently running test graphs from
    hearing each other::

        with rosenv.reserve_domain_id() as domain_id:
            env = rosenv.ros_env(domain_id=domain_id)
    """
    dlo, dhi = domain_id_range()
    low = dlo if low is None else low
    high = dhi if high is None else high
    ids = list(range(low, high + 1))
    if not ids:
        raise RosEnvError(f"empty ROS domain id range [{low}, {high}]")
    start = random.randrange(len(ids))
    for n in ids[start:] + ids[:start]:
        path = _LOCK_DIR / f"geotruss-ros-domain-{n}.lock"
        fd = os.open(path, os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno in (errno.EAGAIN, errno.EACCES):
                continue
            raise
        try:
            yield n
        finally:
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)
        return
    raise RuntimeError(f"every ROS domain id in [{low}, {high}] is reserved by another process")


# --- the venv hook ---


def pth_line() -> str:
    """The single line of the ``.pth`` hook: setdefault of the process defaults, at start-up."""
    defaults = {
        "RMW_IMPLEMENTATION": DEFAULT_RMW,
        "ROS_AUTOMATIC_DISCOVERY_RANGE": DEFAULT_DISCOVERY_RANGE,
        **PROCESS_DEFAULTS,
    }
    return (
        "import os, sys; "
        + "".join(f"os.environ.setdefault({k!r}, {v!r}); " for k, v in defaults.items())
        + "os.environ['AMENT_PREFIX_PATH'] = os.pathsep.join(dict.fromkeys([sys.prefix] + "
        "[p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]))\n"
    )


def write_pth(site_packages: str | None = None) -> Path:
    target = Path(site_packages or sysconfig.get_paths()["purelib"]) / PTH_NAME
    target.write_text(pth_line())
    return target


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="GeoTrussRover ROS/DDS environment helper")
    ap.add_argument(
        "--write-pth",
        action="store_true",
        help=f"install the {PTH_NAME} start-up hook into this python's site-packages",
    )
    ap.add_argument("--print", action="store_true", help="print the resulting settings")
    args = ap.parse_args(argv)
    if args.write_pth:
        if sys.prefix == sys.base_prefix:
            print(
                "rosenv: refusing to write a .pth hook outside a virtual environment",
                file=sys.stderr,
            )
            return 1
        print(f"rosenv: wrote {write_pth()}")
    if args.print or not args.write_pth:
        print(describe(ros_env()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
