#!/usr/bin/env bash
# One-command, idempotent set-up of the GeoTrussRover development environment.
#
#   scripts/setup.sh            # create/refresh .venv, build the interfaces, install the packages
#   scripts/setup.sh --force    # redo every step even when its stamp says it is up to date
#
# Steps (each skipped when the stamp of its inputs is unchanged, so a second run takes seconds):
#   1. .venv with python3.11 (the ROS 2 Jazzy wheels on PyPI are cp311 only)
#   2. every dependency from requirements.lock (exact versions), then the CMake export fix
#   3. the interface packages tf2_msgs (not on PyPI) and geotruss_msgs built with plain cmake and
#      installed into the venv prefix
#   4. the ament_python packages installed editable (their console scripts stand in for
#      `ros2 run`), and a .pth hook that gives every venv python the DDS defaults
#      (RMW_IMPLEMENTATION=rmw_fastrtps_cpp, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST,
#      AMENT_PREFIX_PATH including the venv) unless they are already set
# No system ROS install is used or needed. Needs: python3.11 (+ venv and dev headers), cmake, a C++
# compiler; on Debian/Ubuntu, run as root, they are installed with apt-get when missing.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
STATE="$VENV/.geotruss"            # stamps and the geotruss_msgs build tree live inside the venv
PYTHON="${GEOTRUSS_PYTHON:-python3.11}"
PY_PACKAGES=(geotruss_core geotruss_rclpy geotruss_planner geotruss_control geotruss_sim geotruss_hw geotruss_recording geotruss_bringup geotruss_experiments)
FORCE=0
for arg in "$@"; do
  case "$arg" in
    --force) FORCE=1 ;;
    -h|--help) sed -n '2,19p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "setup.sh: unknown option '$arg' (valid: --force, --help)" >&2; exit 2 ;;
  esac
done

T0=$(date +%s)
say() { printf '[setup %3ds] %s\n' "$(( $(date +%s) - T0 ))" "$*"; }
die() { printf '[setup] ERROR: %s\n' "$*" >&2; exit 1; }

# A python from another venv may have left these behind; the venv's bootstrapper must run again
# so that LD_LIBRARY_PATH points at *this* venv's ROS libraries.
unset _ROS_WHEELS_BOOTSTRAP_COMPLETE PYTHONPATH PYTHONHOME
export PIP_DISABLE_PIP_VERSION_CHECK=1

hash_of() {  # hash_of FILE... -> one sha256 over names and contents (missing files hash as names)
  local f
  for f in "$@"; do
    printf '%s\0' "${f#"$ROOT"/}"
    if [[ -f "$f" ]]; then sha256sum < "$f"; fi
  done | sha256sum | cut -d' ' -f1
}
stamp_ok() { [[ $FORCE -eq 0 && -f "$STATE/$1.stamp" && "$(cat "$STATE/$1.stamp")" == "$2" ]]; }
stamp_write() { mkdir -p "$STATE"; printf '%s\n' "$2" > "$STATE/$1.stamp"; }

# --- 0. prerequisites ----------------------------------------------------------------------------
need_apt=()
command -v "$PYTHON" >/dev/null 2>&1 || need_apt+=(python3.11 python3.11-venv python3.11-dev)
command -v cmake >/dev/null 2>&1 || need_apt+=(cmake)
{ command -v c++ >/dev/null 2>&1 && command -v cc >/dev/null 2>&1; } || need_apt+=(g++)
if command -v "$PYTHON" >/dev/null 2>&1; then
  pyinc="$("$PYTHON" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')"
  [[ -f "$pyinc/Python.h" ]] || need_apt+=(python3.11-dev)
  "$PYTHON" -c 'import ensurepip, venv' >/dev/null 2>&1 || need_apt+=(python3.11-venv)
fi
if (( ${#need_apt[@]} )); then
  if [[ $(id -u) -eq 0 ]] && command -v apt-get >/dev/null 2>&1; then
    say "installing system prerequisites with apt-get: ${need_apt[*]}"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need_apt[@]}" >/dev/null
  else
    die "missing prerequisites: ${need_apt[*]} (install them, e.g. sudo apt-get install ${need_apt[*]})"
  fi
fi
"$PYTHON" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' \
  || die "$PYTHON is not CPython 3.11 (the ros-jazzy wheels are cp311 only); set GEOTRUSS_PYTHON"

# --- 1. venv -------------------------------------------------------------------------------------
if [[ -x "$VENV/bin/python" ]] && ! "$VENV/bin/python" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null; then
  say "existing .venv is broken or not Python 3.11: recreating it"
  rm -rf "$VENV"
fi
if [[ ! -x "$VENV/bin/python" ]]; then
  say "creating .venv with $("$PYTHON" -c 'import sys; print(sys.executable)')"
  "$PYTHON" -m venv "$VENV"
  rm -rf "$STATE"
else
  say ".venv present"
fi
VPY="$VENV/bin/python"

# --- 2. dependencies from the lock file ----------------------------------------------------------
deps_hash="$(hash_of "$ROOT/requirements.lock" "$ROOT/scripts/fix_cmake_exports.py")"
if stamp_ok deps "$deps_hash"; then
  say "dependencies up to date (requirements.lock unchanged)"
else
  say "installing $(grep -vc '^\s*#' "$ROOT/requirements.lock") pinned packages from requirements.lock (about a minute on a fresh venv)"
  # pip warns about each configured extra index that lacks a package: noise, not an error.
  # --no-compile: byte-compiling ~170 distributions up front costs a third of the install time;
  # Python compiles (and caches) each module on its first import instead.
  "$VPY" -m pip install --progress-bar off -q --no-compile -r "$ROOT/requirements.lock" 2>&1 \
    | { grep -v 'is ignored: it is neither a file nor a directory' || true; }
  say "applying the CMake export path fix to the ROS wheels"
  "$VPY" "$ROOT/scripts/fix_cmake_exports.py" "$VENV"
  stamp_write deps "$deps_hash"
fi

# --- 3. the interface packages (tf2_msgs, then geotruss_msgs) -----------------------------------
# tf2_msgs is built here because the pip wheels do not include it (on a ROS install it is the
# distribution's package); geotruss_msgs is ours. Each is built with plain cmake and installed
# into the venv prefix, and rebuilt only when its files or the dependencies change.
build_interfaces() {  # build_interfaces PKG STAMP PYTHON_IMPORT_CHECK
  local pkg="$1" stamp="$2" check="$3" f
  local files=("$ROOT/$pkg/CMakeLists.txt" "$ROOT/$pkg/package.xml")
  while IFS= read -r -d '' f; do files+=("$f"); done \
    < <(find "$ROOT/$pkg" -mindepth 2 -type f \( -name '*.msg' -o -name '*.srv' -o -name '*.action' \) -print0 | LC_ALL=C sort -z)
  local hash; hash="$(hash_of "${files[@]}")-$deps_hash"
  if stamp_ok "$stamp" "$hash" && "$VPY" -c "$check" 2>/dev/null; then
    say "$pkg up to date"
    return
  fi
  local BUILD="$STATE/build/$pkg"
  say "building $pkg with cmake (about 20 s)"
  if [[ -f "$BUILD/install_manifest.txt" ]]; then   # drop files of a previous build (removed msgs)
    xargs -d '\n' rm -f < "$BUILD/install_manifest.txt" || true
  fi
  rm -rf "$BUILD"; mkdir -p "$BUILD"
  local generator=(); command -v ninja >/dev/null 2>&1 && generator=(-G Ninja)
  local log="$BUILD/build.log"
  if ! ( export PATH="$VENV/bin:$PATH" CMAKE_PREFIX_PATH="$VENV" AMENT_PREFIX_PATH="$VENV"
         cmake -S "$ROOT/$pkg" -B "$BUILD" "${generator[@]}" \
           -DCMAKE_INSTALL_PREFIX="$VENV" -DCMAKE_PREFIX_PATH="$VENV" \
           -DPython3_EXECUTABLE="$VPY" -DPython3_FIND_VIRTUALENV=ONLY \
           -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF
         cmake --build "$BUILD" -j "$(nproc)"
         cmake --install "$BUILD" ) > "$log" 2>&1; then
    tail -n 40 "$log" >&2
    die "$pkg build failed (full log: $log)"
  fi
  "$VPY" -c "$check" || die "$pkg was built but cannot be imported from the venv"
  stamp_write "$stamp" "$hash"
}
build_interfaces tf2_msgs tf2_msgs 'from tf2_msgs.msg import TFMessage, TF2Error; from tf2_msgs.srv import FrameGraph'
build_interfaces geotruss_msgs msgs 'from geotruss_msgs.msg import *; from geotruss_msgs.srv import PlanStep; from geotruss_msgs.action import ExecuteStep'

# --- 4. the Python packages (editable) and the environment hook -----------------------------
pkg_files=()
for p in "${PY_PACKAGES[@]}"; do
  pkg_files+=("$ROOT/$p/setup.py" "$ROOT/$p/setup.cfg" "$ROOT/$p/package.xml")
done
pkgs_hash="$(hash_of "${pkg_files[@]}" "$ROOT/geotruss_core/geotruss_core/ros_environment.py" "$ROOT/scripts/setup.sh")-$deps_hash"
pkgs_installed() {  # each package imports from this checkout and every entry point has its script
  "$VPY" - "$ROOT" "${PY_PACKAGES[@]}" <<'PY' 2>/dev/null
import importlib.util, os, sys
from importlib.metadata import distribution
root, pkgs = sys.argv[1], sys.argv[2:]
bindir = os.path.dirname(sys.executable)
for p in pkgs:
    spec = importlib.util.find_spec(p)
    if spec is None or not (spec.origin or "").startswith(os.path.join(root, p, p) + os.sep):
        sys.exit(1)
    for ep in distribution(p).entry_points:
        if ep.group == "console_scripts" and not os.path.isfile(os.path.join(bindir, ep.name)):
            sys.exit(1)
PY
}
if stamp_ok pkgs "$pkgs_hash" && pkgs_installed; then
  say "python packages up to date (${PY_PACKAGES[*]})"
else
  say "installing ${PY_PACKAGES[*]} (editable)"
  editable=(); for p in "${PY_PACKAGES[@]}"; do editable+=(-e "$ROOT/$p"); done
  # PEP 660 editable wheels, so that pip writes the console scripts into .venv/bin (setup.cfg's
  # lib/<package> script dir is for colcon only). editable_mode=compat puts each package folder on
  # sys.path with a plain .pth: setuptools' default import-hook mode loses against the same-named
  # top-level folders whenever python runs from the repository root.
  "$VPY" -m pip install --progress-bar off -q --no-deps --no-build-isolation --use-pep517 \
    --config-settings editable_mode=compat "${editable[@]}" 2>&1 \
    | { grep -v 'is ignored: it is neither a file nor a directory' || true; }
  "$VPY" -m geotruss_core.ros_environment --write-pth
  stamp_write pkgs "$pkgs_hash"
fi

# The ament index entries that colcon would install (editable wheels carry no data_files):
# share/ament_index/.../<pkg>, share/<pkg>/package.xml, and share/<pkg>/{config,launch} as
# symlinks into the source tree, so that get_package_share_directory() works and sees edits.
for p in "${PY_PACKAGES[@]}"; do
  mkdir -p "$VENV/share/ament_index/resource_index/packages" "$VENV/share/$p"
  : > "$VENV/share/ament_index/resource_index/packages/$p"
  ln -sfn "$ROOT/$p/package.xml" "$VENV/share/$p/package.xml"
  for d in config launch; do
    if [[ -d "$ROOT/$p/$d" ]]; then ln -sfn "$ROOT/$p/$d" "$VENV/share/$p/$d"; fi
  done
done

# --- 5. quick check (also proves that no environment variable has to be set by hand) ------------
env -u RMW_IMPLEMENTATION -u AMENT_PREFIX_PATH -u ROS_AUTOMATIC_DISCOVERY_RANGE -u LD_LIBRARY_PATH \
  "$VPY" -c 'from geotruss_msgs.msg import *; from geotruss_msgs.srv import PlanStep' \
  || die "the venv cannot import geotruss_msgs"
[[ -x "$VENV/bin/geotruss-launch" ]] || die "console script geotruss-launch missing from .venv/bin"
say "done: activate with 'source .venv/bin/activate' or call .venv/bin/<tool> directly"
