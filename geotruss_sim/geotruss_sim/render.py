"""Animations of a run from the fixed side camera, rendered headless after the run.

States (node positions, wheel speeds) are replayed into the MuJoCo model's ``qpos`` and drawn
by ``mujoco.Renderer`` with EGL (``MUJOCO_GL=egl`` must be set before mujoco is first imported:
the venv's start-up hook does it).  Rendering never slows the live run
(:func:`geotruss_experiments.run_evaluation.render` runs after it).  About 0.2 s per 640x480
frame on this machine's software renderer, so keep animations small: 480x320 at 10 fps by default.

The format follows the file name: ``.mp4`` (H.264 through imageio-ffmpeg, the ffmpeg binary it
bundles) or ``.gif`` (Pillow).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from geotruss_core.truss.geometry import N_NODES, N_WHEELS, FloatArray

from .errors import SimError
from .scenarios import Scenario

FORMATS = (".mp4", ".gif")


@dataclass(frozen=True)
class RenderResult:
    path: Path
    frames: int
    fps: float
    width: int
    height: int
    seconds: float  # wall time spent rendering


def resample(t: FloatArray, fps: float, max_frames: int | None = None) -> NDArray[np.int64]:
    """Indices of samples nearest to ``t[0] + k / fps`` (``t`` increasing) [-]."""
    ts = np.asarray(t, dtype=float)
    if ts.size == 0:
        return np.zeros(0, dtype=np.int64)
    grid = np.arange(ts[0], ts[-1] + 1e-9, 1.0 / fps)
    if max_frames is not None and grid.size > max_frames:
        grid = np.linspace(ts[0], ts[-1], max_frames)
    idx = np.clip(np.searchsorted(ts, grid), 0, ts.size - 1)
    prev = np.clip(idx - 1, 0, ts.size - 1)
    return np.where(np.abs(ts[prev] - grid) <= np.abs(ts[idx] - grid), prev, idx)


def wheel_angles(t: FloatArray, wheel_speeds: FloatArray) -> FloatArray:
    """Wheel angles (N, 4) [rad] integrated from wheel speeds (N, 4) [rad/s] (trapezoid)."""
    ts = np.asarray(t, dtype=float)
    w = np.asarray(wheel_speeds, dtype=float).reshape(ts.size, N_WHEELS)
    out = np.zeros_like(w)
    if ts.size > 1:
        out[1:] = np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(ts)[:, None], axis=0)
    return out


def render_frames(
    scenario: Scenario,
    nodes: FloatArray,
    angles: FloatArray | None = None,
    width: int = 480,
    height: int = 320,
    camera: str = "side",
) -> Iterator[NDArray[np.uint8]]:
    """RGB frames (height, width, 3) of the robot at each pose ``nodes`` (N, 9, 3) [m]."""
    import mujoco

    from . import mjcf
    from .sim import TrussSim

    p = np.asarray(nodes, dtype=float)
    if p.ndim != 3 or p.shape[1:] != (N_NODES, 3):
        raise SimError(f"nodes must have shape (N, 9, 3), got {p.shape}")
    sim = TrussSim(scenario, options=mjcf.SimOptions(render_width=width, render_height=height))
    m, d = sim.model, sim.data
    wadr = [
        m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, mjcf.wheel_joint(w))]
        for w in range(N_WHEELS)
    ]
    try:
        renderer = mujoco.Renderer(m, height=height, width=width)
    except Exception as err:  # noqa: BLE001 - GL back-ends raise assorted errors
        raise SimError(
            f"cannot create a MuJoCo renderer (MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r}; "
            f"headless rendering needs MUJOCO_GL=egl set before mujoco is imported): {err}"
        ) from err
    try:
        for k in range(p.shape[0]):
            d.qpos[:] = sim.model.qpos0
            sim.set_pose_qpos(d.qpos, p[k])
            if angles is not None:
                d.qpos[wadr] = angles[k]
            mujoco.mj_forward(m, d)
            renderer.update_scene(d, camera=camera)
            yield renderer.render().copy()
    finally:
        renderer.close()


def write_animation(path: str | Path, frames: Iterator[NDArray[np.uint8]], fps: float) -> int:
    """Write frames to ``path`` (.mp4 or .gif); returns the number of frames written."""
    import imageio.v2 as imageio

    out = Path(path)
    ext = out.suffix.lower()
    if ext not in FORMATS:
        raise SimError(f"animation file {out}: unknown format {ext!r} (valid: {FORMATS})")
    out.parent.mkdir(parents=True, exist_ok=True)
    n = 0
    try:
        if ext == ".mp4":
            writer = imageio.get_writer(
                out,
                format="FFMPEG",
                mode="I",
                fps=fps,
                codec="libx264",
                quality=6,
                macro_block_size=16,
                ffmpeg_log_level="error",
            )
        else:
            writer = imageio.get_writer(out, format="GIF", mode="I", duration=1000.0 / fps, loop=0)
    except (ImportError, ValueError, RuntimeError) as err:
        hint = " (needs the imageio-ffmpeg package)" if ext == ".mp4" else ""
        raise SimError(f"cannot write {out}{hint}: {err}") from err
    try:
        for f in frames:
            writer.append_data(f)
            n += 1
    finally:
        writer.close()
    if n == 0:
        raise SimError(f"no frames to write to {out}")
    return n


def render_states(
    scenario: Scenario,
    t: FloatArray,
    nodes: FloatArray,
    path: str | Path,
    *,
    wheel_speeds: FloatArray | None = None,
    fps: float = 10.0,
    speedup: float = 1.0,
    width: int = 480,
    height: int = 320,
    max_frames: int = 1500,
) -> RenderResult:
    """Animate a sampled run: times ``t`` (N,) [s], nodes (N, 9, 3) [m], optional wheel speeds
    (N, 4) [rad/s] (the spokes turn).  ``speedup`` plays the run that many times faster."""
    import time

    ts = np.asarray(t, dtype=float)
    p = np.asarray(nodes, dtype=float)
    if ts.size == 0:
        raise SimError("no states to render")
    if not (fps > 0 and speedup > 0):
        raise SimError("fps and speedup must be > 0")
    idx = resample(ts / speedup, fps, max_frames)
    angles = None if wheel_speeds is None else wheel_angles(ts, wheel_speeds)[idx]
    t0 = time.perf_counter()
    n = write_animation(path, render_frames(scenario, p[idx], angles, width, height), fps)
    return RenderResult(Path(path), n, fps, width, height, time.perf_counter() - t0)
