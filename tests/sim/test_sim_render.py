"""Headless (EGL) side-camera animations from replayed states: GIF always, MP4 when the
imageio-ffmpeg package is installed."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = r"""
import sys
import numpy as np
from geotruss_core.step_plan import ActuatorCommandSample
from geotruss_sim.render import render_states
from geotruss_sim.scenarios import get_scenario
from geotruss_sim.sim import TrussSim

sc = get_scenario("source")
sim = TrussSim(sc)
sim.reset(settle_s=0.2)
T, N, W = [], [], []
for k in range(60):
    sim.step(ActuatorCommandSample(sim.time, np.zeros(21), np.full(4, -2.0)), 0.02)
    s = sim.state()
    T.append(s.stamp); N.append(s.nodes); W.append(s.wheel_speeds)
res = render_states(sc, np.array(T), np.array(N), sys.argv[1], wheel_speeds=np.array(W),
                    fps=5.0, width=160, height=120)
print("FRAMES", res.frames)
"""


@pytest.mark.parametrize("ext", [".gif", ".mp4"])
def test_animation_is_written_headless(tmp_path: Path, ext: str) -> None:
    if ext == ".mp4" and importlib.util.find_spec("imageio_ffmpeg") is None:
        pytest.skip("imageio-ffmpeg is not installed (MP4 needs it; GIF does not)")
    out = tmp_path / f"anim{ext}"
    env = dict(os.environ, MUJOCO_GL="egl")
    p = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(out)],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0, p.stdout + p.stderr
    assert "FRAMES 6" in p.stdout
    assert out.stat().st_size > 1000
    import imageio.v2 as imageio

    frames = imageio.mimread(out) if ext == ".gif" else None
    if frames is not None:
        assert len(frames) == 6 and frames[0].shape[:2] == (120, 160)
        assert len({f.tobytes() for f in frames}) > 1  # the robot moves
