"""One spelling per option across commands, and the figure of ``gyroavoid compare``."""
from __future__ import annotations

import argparse

import numpy as np
import pytest

from gyroavoid.cli import build_parser, main
from gyroavoid.visualization.compare import compare_figure

SCENE = """
name = "cmp"
duration = 6.0
dt = 0.01
[[vehicles]]
name = "sat"
model = "satellite"
position = [-3.0, 0.2, 0.0]
goal = { position = [2.0, 0.0, 0.0] }
[[obstacles]]
type = "sphere"
radius = 0.5
position = [-0.5, 0.0, 0.0]
"""


def _subparsers():
    p = build_parser()
    sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices


def test_animation_format_is_spelled_the_same_in_every_command(capsys):
    subs = _subparsers()
    for name in ("run", "show", "animate"):
        opts = {s for a in subs[name]._actions for s in a.option_strings}
        assert "--animation-format" in opts, name
    # the option names of the same meaning are one spelling across commands
    spellings = {}
    for name, sp in subs.items():
        for a in sp._actions:
            if a.help == argparse.SUPPRESS:
                continue
            for s in a.option_strings:
                spellings.setdefault(a.dest, set()).add(s)
    assert spellings["animation_format"] == {"--animation-format"}
    # the old spelling of show/animate still works, and says so
    args = build_parser().parse_args(["show", "DIR", "--format", "gif"])
    assert args.animation_format == "gif"
    assert "--format is deprecated; use --animation-format" in capsys.readouterr().err
    args = build_parser().parse_args(["animate", "DIR", "--animation-format", "gif"])
    assert args.animation_format == "gif" and capsys.readouterr().err == ""


def test_compare_writes_a_figure_of_every_variant(tmp_path, capsys):
    scene = tmp_path / "cmp.toml"
    scene.write_text(SCENE)
    out = tmp_path / "cmp-out"
    assert main(["compare", str(scene), "--vary", "controller.k_g=2,10", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"figure: {out / 'compare.png'}" in printed
    assert (out / "compare.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_compare_figure_overlays_paths_clearances_and_controls():
    from _viz_helpers import synthetic_run

    a = synthetic_run(duration=3.0, n_vehicles=1)
    b = synthetic_run(duration=3.0, n_vehicles=1)
    b.position[..., 1] += 0.5
    fig = compare_figure([a, b], ["k_g=2", "k_g=10"])
    ax3 = fig.axes[0]
    for k, r in enumerate((a, b)):
        (line,) = [ln for ln in ax3.lines if ln.get_gid() == f"variant-{k}-path"]
        x, y, z = line.get_data_3d()
        np.testing.assert_allclose(y[[0, -1]], r.position[[0, -1], 0, 1])
    titles = [ax.get_title(loc="left") for ax in fig.axes[1:]]
    assert any("clearance" in t for t in titles) and any("band" in t for t in titles)
    assert all(len(ax.lines) + len(ax.collections) >= 2 for ax in fig.axes[1:])   # both variants drawn
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    (leg,) = fig.legends
    lb = leg.get_window_extent(r)
    assert [t.get_text() for t in leg.get_texts()] == ["k_g=2", "k_g=10"]
    for ax in fig.axes:
        ab = ax.get_window_extent(r)
        assert min(lb.x1, ab.x1) <= max(lb.x0, ab.x0) or min(lb.y1, ab.y1) <= max(lb.y0, ab.y0)
    with pytest.raises(ValueError, match="one label per result"):
        compare_figure([a], ["x", "y"])
