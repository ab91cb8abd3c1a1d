"""Animations: frame count, size, formats, speed-up, timing; gyroavoid animate."""
from __future__ import annotations


import numpy as np
import pytest

pytest.importorskip("imageio_ffmpeg")
import imageio_ffmpeg  # noqa: E402
from PIL import Image  # noqa: E402

from _viz_helpers import box_scene_run, synthetic_run  # noqa: E402
from gyroavoid.cli import main  # noqa: E402
from gyroavoid.simulation.scene_io import load_run  # noqa: E402
from gyroavoid.visualization.animation import frame_times, save_animation  # noqa: E402


def _mp4_meta(path):
    gen = imageio_ffmpeg.read_frames(str(path))
    meta = gen.__next__()
    first = next(gen)
    gen.close()
    frames, secs = imageio_ffmpeg.count_frames_and_secs(str(path))
    return meta, first, frames, secs


def test_frame_times():
    ft = frame_times(0.0, 4.0, 20, 1.0)
    assert len(ft) == 81 and ft[0] == 0.0 and ft[-1] == 4.0
    np.testing.assert_allclose(np.diff(ft), 0.05)
    assert len(frame_times(0.0, 4.0, 20, 4.0)) == 21
    assert len(frame_times(1.0, 1.0, 20, 1.0)) == 1
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError):
            frame_times(0.0, 1.0, bad, 1.0)
        with pytest.raises(ValueError):
            frame_times(0.0, 1.0, 10, bad)


@pytest.mark.parametrize("speed", [1.0, 2.5])
def test_mp4_frame_count_and_size(tmp_path, speed):
    run = synthetic_run(duration=4.0)
    fps = 20
    info = save_animation(run, tmp_path / "a.mp4", fps=fps, speed=speed)
    expected = 4.0 * fps / speed
    assert abs(info.frames - expected) <= 1
    meta, first, frames, secs = _mp4_meta(info.path)
    assert abs(frames - expected) <= 1 and frames == info.frames
    assert tuple(meta["size"]) == (960, 540) and info.size == (960, 540)
    assert meta["fps"] == pytest.approx(fps)
    assert secs == pytest.approx(frames / fps, abs=0.11)
    img = np.frombuffer(first, np.uint8).reshape(540, 960, 3)
    assert img.std() > 10                       # not blank
    assert not list(tmp_path.glob("*.tmp*"))


def test_mp4_custom_size_and_frames_differ(tmp_path):
    run = synthetic_run(duration=2.0)
    info = save_animation(run, tmp_path / "small.mp4", fps=10, size=(640, 360))
    gen = imageio_ffmpeg.read_frames(str(info.path))
    meta = next(gen)
    frames = [np.frombuffer(f, np.uint8).reshape(360, 640, 3) for f in gen]
    assert tuple(meta["size"]) == (640, 360) and len(frames) == 21
    # the vehicles move: the first and last frames differ in the 3-D view
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).mean() > 1.0


def test_gif(tmp_path):
    run = synthetic_run(duration=3.0)
    info = save_animation(run, tmp_path / "a.gif", fps=10, speed=1.5)
    assert info.format == "gif" and info.path.read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    im = Image.open(info.path)
    assert im.size == info.size == (720, 406)
    assert abs(im.n_frames - 3.0 * 10 / 1.5) <= 1 and im.n_frames == info.frames
    assert im.info["duration"] == 100
    # format from the argument wins over the suffix
    other = save_animation(run, tmp_path / "anim.bin", fps=5, speed=3.0, fmt="gif")
    assert other.path.read_bytes()[:3] == b"GIF"


def test_bad_arguments(tmp_path):
    run = box_scene_run()
    with pytest.raises(ValueError, match="format"):
        save_animation(run, tmp_path / "a.avi", fmt="avi")
    with pytest.raises(ValueError, match="size"):
        save_animation(run, tmp_path / "a.mp4", size=(641, 360))
    with pytest.raises(ValueError, match="fps"):
        save_animation(run, tmp_path / "a.mp4", fps=0)


def test_20s_at_20fps_gives_401_frames(tmp_path):
    """A 20 s run at 20 fps is 401 frames, first and last time included (render time: benchmarks)."""
    run = synthetic_run(duration=20.0, dt=0.01, n_vehicles=1)
    info = save_animation(run, tmp_path / "long.mp4", fps=20)
    assert info.frames == 401 and (tmp_path / "long.mp4").stat().st_size > 0


def test_cli_animate_on_a_saved_run(tmp_path, capsys):
    out = tmp_path / "run"
    synthetic_run(duration=2.0).save(out)
    assert main(["animate", str(out), "--fps", "10", "--speed", "2"]) == 0
    assert "animation:" in capsys.readouterr().out
    assert imageio_ffmpeg.count_frames_and_secs(str(out / "animation.mp4"))[0] == 11
    assert main(["animate", str(out), "--animation-format", "gif", "--fps", "5"]) == 0
    assert Image.open(out / "animation.gif").n_frames == 11
    assert not (out / "animation.mp4").exists()      # one animation per run directory
    # the loaded run animates the same as the live one
    live = save_animation(synthetic_run(duration=2.0), tmp_path / "live.gif", fps=5)
    assert live.frames == 11 and load_run(out).t.shape == (201,)


@pytest.mark.parametrize("argv, message", [
    (["--speed", "0"], "--speed: must be a number > 0"),
    (["--fps", "-3"], "--fps: must be a number > 0"),
    (["--fps", "1000"], "--fps: at most 240"),
])
def test_cli_animate_bad_options(tmp_path, capsys, argv, message):
    out = tmp_path / "run"
    box_scene_run().save(out)
    assert main(["animate", str(out), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("gyroavoid: error: ") and message in err and "\n" not in err
    assert not (out / "animation.mp4").exists()
