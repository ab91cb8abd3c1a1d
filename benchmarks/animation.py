"""Animation render time: Fig. 4 (`paper-quadrotor`, 30 s) at 20 fps to MP4, frames and wall time."""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

from gyroavoid.scenarios import load_scenario
from gyroavoid.simulation import simulate
from gyroavoid.visualization.animation import save_animation


def run() -> list[tuple[str, float, str, str]]:
    result = simulate(load_scenario("paper-quadrotor"))
    with tempfile.TemporaryDirectory() as d:
        save_animation(simulate(load_scenario("paper-quadrotor", overrides=["duration=0.2"])), Path(d) / "w.mp4")
        t0 = time.perf_counter()
        info = save_animation(result, Path(d) / "a.mp4", fps=20)
        wall = time.perf_counter() - t0
    return [(f"animation of paper-quadrotor, {info.frames} frames at 20 fps, MP4: wall", wall, "s", "-")]
