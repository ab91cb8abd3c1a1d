"""Animations of a run: MP4 (H.264 through imageio-ffmpeg's own ffmpeg) or GIF (Pillow).

:func:`save_animation` draws the 3-D scene once (obstacles, goals, axes) and, per frame,
only what moves: the vehicles as their shapes at their current pose, their trails
(orange where the gyroscopic term is active for a single vehicle; thicker for a fleet),
the detection range while avoidance is on (single vehicle), an obstacle when it appears,
a clock, and a cursor on the clearance strip below. Frames are rendered with matplotlib's
Agg canvas by blitting onto the saved static background (no full redraw per frame), and
piped to ffmpeg as raw RGB.

Frame k shows simulated time ``t0 + k * speed / fps``; there are
``round(duration * fps / speed) + 1`` frames, so the first and the last instant are both
shown and the video lasts ``duration / speed`` seconds (plus one frame).

Vehicles are drawn from their geometry (:mod:`~gyroavoid.visualization.glyphs`: a multirotor
as hub, arms and rotors, other vehicles as their bodies) with their body axes in every frame.
Moving shapes are drawn above the static obstacles, not depth-sorted against them; the
trails are depth-honest as in the run figure: a stretch of path that an obstacle present from
the start hides from the viewer is drawn dashed and fainter (pop-up obstacles are not used as
occluders, since a trail drawn before one appears would be marked hidden).
"""
from __future__ import annotations

import dataclasses
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

from .figure import (
    _RC,
    ACTIVE,
    AZIM,
    ELEV,
    INACTIVE,
    LATE_OBSTACLE,
    OBSTACLE,
    _add_surfaces,
    _equal_axes,
    _eye,
    _finite_rot,
    _occluders,
    _outline,
    _sample_index,
    _scene,
    _shade,
    hidden_points,
    vehicle_colors,
)
from .glyphs import AXIS_COLORS, part_rgba, vehicle_glyph
from .meshes import shape_mesh, sphere_wireframe

__all__ = ["save_animation", "frame_times", "AnimationInfo", "FORMATS", "DEFAULT_FPS", "DEFAULT_SIZE"]

FORMATS = ("mp4", "gif")
DEFAULT_FPS = 20
DEFAULT_SIZE = (960, 540)        # pixels (width, height) of an MP4
GIF_SIZE = (720, 406)            # default pixels of a GIF (palette images are large)
_DPI = 100
_TRAIL_POINTS = 1500             # trail samples per vehicle, at most


@dataclass(frozen=True)
class AnimationInfo:
    path: Path
    format: str
    frames: int
    fps: float
    speed: float
    size: tuple[int, int]        # (width, height) px
    render_seconds: float        # wall time of rendering and encoding


def frame_times(t0: float, t1: float, fps: float, speed: float) -> np.ndarray:
    """Simulated times of the frames: t0, t0 + speed/fps, ..., t1 (the last one clamped)."""
    if not (math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps: must be a number > 0, got {fps!r}")
    if not (math.isfinite(speed) and speed > 0):
        raise ValueError(f"speed: must be a number > 0, got {speed!r}")
    n = int(round(max(t1 - t0, 0.0) * fps / speed)) + 1
    return np.minimum(t0 + np.arange(n) * (speed / fps), t1)


def _clock_format(step: float) -> str:
    d = 0 if step >= 1 else min(4, int(math.ceil(-math.log10(step) - 1e-9)))
    return f"{{:.{d}f}}"


def save_animation(run, path, *, fps: float = DEFAULT_FPS, speed: float = 1.0, fmt: str | None = None,
                   size: tuple[int, int] | None = None, show_collision: bool = False) -> AnimationInfo:
    """Render the animation of ``run`` (a SimulationResult or a loaded run) to ``path``.

    ``fmt`` is ``"mp4"`` or ``"gif"`` (default: from the suffix, else MP4). ``speed`` is the
    speed-up (1 = real time, 2 = twice as fast). ``size`` (width, height) in pixels, even
    numbers. ``show_collision``: also draw each multirotor's collision sphere (dotted wireframe,
    as the figure's option). The file is written beside its final name and renamed into place.
    """
    import matplotlib as mpl

    path = Path(path)
    if fmt is None:
        fmt = path.suffix.lower().lstrip(".") if path.suffix.lower().lstrip(".") in FORMATS else "mp4"
    fmt = fmt.lower().lstrip(".")
    if fmt not in FORMATS:
        raise ValueError(f"format: must be one of {', '.join(FORMATS)}, got {fmt!r}")
    w, h = size if size is not None else (DEFAULT_SIZE if fmt == "mp4" else GIF_SIZE)
    w, h = int(w), int(h)
    if w < 64 or h < 64 or w % 2 or h % 2:
        raise ValueError(f"size: width and height must be even numbers >= 64, got {w} x {h}")
    t = np.asarray(run.t, dtype=float)
    if len(t) == 0:
        raise ValueError("the run has no samples")
    times = frame_times(float(t[0]), float(t[-1]), float(fps), float(speed))

    start = time.perf_counter()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp" + path.suffix if path.suffix else path.name + ".tmp")
    try:
        with mpl.rc_context(_RC):
            scene = _AnimatedScene(run, (w, h), speed, 1.0 / fps, show_collision=show_collision)
            if fmt == "mp4":
                _write_mp4(tmp, scene, times, fps, (w, h))
            else:
                _write_gif(tmp, scene, times, fps)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return AnimationInfo(path, fmt, len(times), float(fps), float(speed), (w, h), time.perf_counter() - start)


def _write_mp4(tmp: Path, scene, times, fps, size):
    import imageio_ffmpeg

    gen = imageio_ffmpeg.write_frames(str(tmp), size, fps=fps, codec="libx264", pix_fmt_in="rgba",
                                      pix_fmt_out="yuv420p",
                                      quality=7, macro_block_size=2, ffmpeg_log_level="error",
                                      output_params=["-movflags", "+faststart"])
    gen.send(None)
    try:
        for tk in times:
            gen.send(scene.frame(tk))
    finally:
        gen.close()


def _write_gif(tmp: Path, scene, times, fps):
    from PIL import Image

    # one palette for every frame, from the first, middle and last frames side by side
    picks = [times[0], times[len(times) // 2], times[-1]]
    mosaic = Image.fromarray(np.concatenate([scene.frame(tk)[:, :, :3] for tk in picks], axis=1))
    palette = mosaic.quantize(colors=255, method=Image.Quantize.MEDIANCUT)
    frames = [Image.fromarray(scene.frame(tk)[:, :, :3]).quantize(palette=palette, dither=Image.Dither.NONE)
              for tk in times]
    duration = max(int(round(1000.0 / fps / 10.0)) * 10, 20)   # GIF delays are in 1/100 s
    frames[0].save(tmp, format="GIF", save_all=True, append_images=frames[1:], duration=duration, loop=0,
                   optimize=False, disposal=1)


# ----------------------------------------------------------------------------- the scene


class _AnimatedScene:
    """One figure, drawn once; :meth:`frame` updates the moving artists and returns RGB pixels."""

    def __init__(self, run, size, speed, frame_step, show_collision=False):
        self.show_collision = bool(show_collision)
        sc = _scene(run)
        self.sc = sc
        self.vehicles = list(sc.vehicles)
        N = self.N = len(self.vehicles)
        self.t = np.asarray(run.t, dtype=float)
        self.pos = np.asarray(run.position, dtype=float)
        self.rot = np.asarray(run.rotation, dtype=float)
        w = np.nan_to_num(np.asarray(run.avoidance_weight, dtype=float), nan=0.0)
        self.active = w > 0.0
        self.colors = vehicle_colors(N)
        self.speed = speed
        self.clock_fmt = _clock_format(speed * frame_step)

        W, H = size
        fig = self.fig = Figure(figsize=(W / _DPI, H / _DPI), dpi=_DPI)
        self.canvas = FigureCanvasAgg(fig)
        fig.patch.set_facecolor("white")
        self.ax = fig.add_axes((0.0, 0.2, 1.0, 0.74), projection="3d")
        self.ax2 = fig.add_axes((0.075, 0.065, 0.9, 0.12))
        self._static_scene()
        self._static_clearance()
        self._clearance_lines(run.clearance)
        self._moving_artists()

        fig.text(0.01, 0.985, sc.name, ha="left", va="top", fontsize=11, fontweight="bold")
        if speed != 1.0:
            fig.text(0.99, 0.985, f"×{speed:g} speed", ha="right", va="top", fontsize=9, color="0.3")
        self.clock = fig.text(0.01, 0.935, "", ha="left", va="top", fontsize=10.5, family="monospace",
                              animated=True)
        self.canvas.draw()
        self.background = self.canvas.copy_from_bbox(fig.bbox)
        self.W, self.H = W, H

    # --- static parts

    def _static_scene(self):
        ax, sc = self.ax, self.sc
        ax.computed_zorder = False
        bounds = [self.pos.reshape(-1, 3)]
        o_tri, o_col, o_edges, late = [], [], [], []
        res = 24 if len(sc.obstacles) <= 20 else 12
        for o in sc.obstacles:
            m = shape_mesh(o.shape, o.position, o.attitude, resolution=res)
            bounds.append(m.vertices)
            if o.appears_at > 0.0:
                late.append((o, m))
                continue
            o_tri.append(m.polygons())
            o_col.append(np.tile(to_rgba(OBSTACLE, 0.42), (len(m.triangles), 1)))
            o_edges += _outline(m, o.shape)
        _add_surfaces(ax, o_tri, o_col, zorder=1)
        if o_edges:
            ax.add_collection3d(Line3DCollection(np.concatenate(o_edges), colors=[to_rgba("0.35", 0.7)],
                                                 linewidths=0.6, zorder=1.1))
        # an obstacle that appears later: a dashed outline until then, then its surface
        self.late = []
        for o, m in late:
            ax.add_collection3d(Line3DCollection(m.wire_segments(), colors=[to_rgba("#5e5180", 0.6)],
                                                 linewidths=0.6, linestyles=(0, (3, 2)), zorder=1.1))
            tri = m.polygons()
            n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            tri = tri[n @ _eye() > 0]
            col = _shade(tri, np.tile(to_rgba(LATE_OBSTACLE, 0.55), (len(tri), 1)))
            pc = Poly3DCollection(tri, facecolors=col, edgecolors="none", linewidths=0.0, zorder=1.2,
                                  animated=True)
            ax.add_collection3d(pc, autolim=False)
            self.late.append((float(o.appears_at), pc))

        goals = np.array([v.goal.position for v in self.vehicles])
        bounds.append(goals)
        ms = 90 if self.N <= 8 else 25
        ax.scatter(goals[:, 0], goals[:, 1], goals[:, 2], s=ms, c="gold", edgecolors="k", linewidths=0.5,
                   marker="*", depthshade=False, zorder=4)
        for v in self.vehicles:
            bounds.append(np.asarray(v.goal.position)[None] + v.shape.bounding_radius * np.eye(3))
        self.radius = np.array([v.shape.bounding_radius for v in self.vehicles])
        allp = np.concatenate(bounds)
        # the vehicles' extent around their path
        allp = np.concatenate([allp, (self.pos.reshape(-1, 3)[::max(1, len(self.pos) // 50)]
                                      + self.radius.max() * np.array([[1, 1, 1], [-1, -1, -1]])[:, None]
                                      ).reshape(-1, 3)])
        _equal_axes(ax, allp)
        ax.set_box_aspect(ax.get_box_aspect(), zoom=1.25)
        from matplotlib.ticker import MaxNLocator
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            axis.set_major_locator(MaxNLocator(nbins=5, steps=[1, 2, 2.5, 5, 10]))
        ax.set_xlabel("x [m]", labelpad=-3)
        ax.set_ylabel("y [m]", labelpad=-3)
        ax.set_zlabel("z [m]", labelpad=-3)
        ax.tick_params(axis="both", which="major", pad=-2, labelsize=7)
        ax.set_proj_type("ortho")
        ax.view_init(elev=ELEV, azim=AZIM)
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            axis.set_pane_color((0.97, 0.97, 0.97, 1.0))
            axis._axinfo["grid"]["color"] = (0.85, 0.85, 0.85, 1.0)
            axis._axinfo["grid"]["linewidth"] = 0.5

    def _static_clearance(self):
        ax, t = self.ax2, self.t
        ax.grid(True, lw=0.4, color="0.88")
        ax.tick_params(length=2, pad=1, labelsize=7)
        for s in ("top", "right"):
            ax.spines[s].set_visible(False)
        ax.set_ylabel("clearance [m]", fontsize=7.5)
        ax.set_xlabel("time [s]", fontsize=7.5, labelpad=1)
        ax.set_xlim(float(t[0]), float(t[-1]) if t[-1] > t[0] else float(t[0]) + 1.0)

    def _clearance_lines(self, clearance):
        ax, t = self.ax2, self.t
        idx = _sample_index(len(t), 1500)
        c = np.asarray(clearance, dtype=float)[idx]
        c = np.where(np.isfinite(c), c, np.nan)
        col = [INACTIVE] if self.N == 1 else self.colors
        for i in range(self.N):
            ax.plot(t[idx], c[:, i], color=col[i % len(col)], lw=0.9 if self.N <= 8 else 0.5)
        det = sorted({float(v.detection_range) for v in self.vehicles})
        finite = c[np.isfinite(c)]
        if finite.size:
            lo, hi = float(finite.min()), float(min(finite.max(), 4 * max(det)))
            hi = max(hi, max(det) * 1.1, lo + 1e-3)
            pad = 0.08 * (hi - min(lo, 0.0))
            ax.set_ylim(min(lo, 0.0) - pad, hi + pad)
            ax.axhline(0.0, color="k", lw=0.7)
            for d in det:
                ax.axhline(d, color="0.3", lw=0.7, ls="--")
        else:
            ax.text(0.5, 0.5, "nothing to collide with", transform=ax.transAxes, ha="center", va="center",
                    fontsize=7, color="0.5")

    # --- moving parts

    def _moving_artists(self):
        ax, N = self.ax, self.N
        res = 16 if N <= 8 else 10
        self.local = []
        self.body_rgba = []
        for i, v in enumerate(self.vehicles):       # drawn from the vehicle's geometry (glyphs.py)
            g = vehicle_glyph(v, resolution=res)
            self.local.append(g.vertices()[g.triangles()])
            body = self.colors[i] if N > 1 else "#3b5b8c"
            self.body_rgba.append(np.array([part_rgba(pt.role, body, 0.95) for pt in g.parts])[g.part_of_triangle()])
        self.body_rgba = np.concatenate(self.body_rgba)
        self.bodies = Poly3DCollection(np.concatenate(self.local), facecolors=self.body_rgba, edgecolors="none",
                                       linewidths=0.0, zorder=3, animated=True, antialiased=False)
        ax.add_collection3d(self.bodies, autolim=False)

        # trails: a decimated path per vehicle, split into runs of constant avoidance state,
        # each run one polyline (Line3D) that grows with time
        T = len(self.t)
        self.trail_idx = _sample_index(T, _TRAIL_POINTS if N <= 8 else max(100, _TRAIL_POINTS * 8 // N))
        idx = self.trail_idx
        lw = 1.8 if N == 1 else 1.3 if N <= 8 else 0.7
        self.trail_runs = []        # (vehicle, first, last) indices into trail_idx, Line3D
        occ = _occluders(dataclasses.replace(self.sc, obstacles=tuple(
            o for o in self.sc.obstacles if (getattr(o, "appears_at", None) or 0.0) <= float(self.t[0]))))
        for i in range(N):
            act = self.active[idx, i]
            if len(idx) > 1:        # a segment is 'active' when any sample in its window is
                act = np.logical_or.reduceat(self.active[:, i], idx)
            hid = hidden_points(self.pos[idx, i], occ)          # behind an obstacle, seen from the camera
            hseg = hid | np.concatenate([hid[1:], hid[-1:]])    # the segment from sample a to a + 1
            key = act.astype(np.int8) * 2 + hseg.astype(np.int8)
            cuts = np.nonzero(np.diff(key))[0] + 1
            starts = np.concatenate([[0], cuts])
            ends = np.concatenate([cuts, [len(idx) - 1]])
            for a0, a1 in zip(starts, ends):
                on = bool(act[a0])
                behind = bool(hseg[a0])
                if N == 1:
                    color, width = (ACTIVE if on else INACTIVE), lw
                else:
                    color, width = self.colors[i], lw * (2.2 if on else 1.0)
                (line,) = ax.plot([], [], [], color=color, lw=width, solid_capstyle="round", zorder=2,
                                  animated=True, alpha=0.55 if behind else 1.0,
                                  linestyle=(0, (3.0, 2.0)) if behind else "-",
                                  gid="trail-hidden" if behind else "trail")
                self.trail_runs.append((i, int(a0), int(a1), line))

        # body axes (x red, y green, z blue): the attitude is visible in every frame
        L = 1.35 * self.radius
        self.triad_len = L
        self.triad = Line3DCollection(np.zeros((3 * N, 2, 3)) + self.pos[0, 0], linewidths=1.2 if N <= 8 else 0.6,
                                      colors=[to_rgba(c) for c in AXIS_COLORS] * N, zorder=3.5, animated=True)
        ax.add_collection3d(self.triad, autolim=False)

        self.detect = None
        if N == 1:
            r = float(self.vehicles[0].detection_range)
            self.detect_local = sphere_wireframe(np.zeros(3), r, n_rings=3, n_meridians=3, resolution=36)
            self.detect = Line3DCollection(self.detect_local, colors=[to_rgba(ACTIVE, 0.35)], linewidths=0.6,
                                           zorder=1.5, animated=True)
            ax.add_collection3d(self.detect, autolim=False)
        self.cursor = self.ax2.axvline(float(self.t[0]), color="#d62728", lw=1.0, animated=True)

        # the collision spheres (optional): each multirotor's shape about its position
        self.coll = None
        self.coll_local = []            # (vehicle, (S, 2, 3) wireframe about the origin)
        if self.show_collision:
            for i, v in enumerate(self.vehicles):
                c = vehicle_glyph(v).collision
                if c is not None:   # in the body frame, about the vehicle's origin
                    self.coll_local.append((i, shape_mesh(c, np.zeros(3), np.eye(3), resolution=16).wire_segments()))
            if self.coll_local:
                self.coll = Line3DCollection(np.concatenate([w for _, w in self.coll_local]),
                                             colors=[to_rgba("#7048e8", 0.55)], linewidths=0.6,
                                             linestyles=(0, (1.5, 1.5)), zorder=3.6, animated=True,
                                             gid="collision-shape")
                ax.add_collection3d(self.coll, autolim=False)

    def frame(self, tk: float) -> np.ndarray:
        """RGBA pixels (H, W, 4) uint8 of the scene at simulated time tk (a view of the canvas)."""
        t = self.t
        k = int(np.clip(np.searchsorted(t, tk), 0, len(t) - 1))
        if k > 0 and abs(t[k - 1] - tk) <= abs(t[k] - tk):
            k -= 1
        self.canvas.restore_region(self.background)
        renderer = self.canvas.get_renderer()

        for appears, pc in self.late:
            if tk >= appears:
                pc.do_3d_projection()
                pc.draw(renderer)

        # trails up to sample k
        m = int(np.searchsorted(self.trail_idx, k, side="right"))   # samples of the decimated path ≤ k
        for i, a0, a1, line in self.trail_runs:
            if a0 >= m:
                continue
            sel = self.trail_idx[a0:min(a1, m - 1) + 1]
            p = self.pos[sel, i]
            if a1 >= m - 1 and sel[-1] != k:          # the run in progress reaches the vehicle
                p = np.concatenate([p, self.pos[k, i][None]])
            line.set_data_3d(p[:, 0], p[:, 1], p[:, 2])
            line.draw(renderer)

        if self.detect is not None and self.active[k, 0]:
            self.detect.set_segments(self.detect_local + self.pos[k, 0])
            self.detect.do_3d_projection()
            self.detect.draw(renderer)

        # vehicles at their pose
        tris = [self.local[i] @ self.rot[k, i].T + self.pos[k, i] for i in range(self.N)]
        tri = np.concatenate(tris)
        ok = np.all(np.isfinite(tri), axis=(1, 2))
        tri, col = tri[ok], self.body_rgba[ok]
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        front = n @ _eye() > 0
        self.bodies.set_verts(tri[front])
        self.bodies.set_facecolor(_shade(tri[front], col[front]))
        self.bodies.do_3d_projection()
        self.bodies.draw(renderer)

        if self.triad is not None:
            segs = np.empty((3 * self.N, 2, 3))
            for i in range(self.N):
                R = self.rot[k, i] if np.all(np.isfinite(self.rot[k, i])) else np.eye(3)
                segs[3 * i:3 * i + 3, 0] = self.pos[k, i]
                segs[3 * i:3 * i + 3, 1] = self.pos[k, i] + self.triad_len[i] * R.T
            self.triad.set_segments(segs)
            self.triad.do_3d_projection()
            self.triad.draw(renderer)

        if self.coll is not None:
            self.coll.set_segments(np.concatenate([w @ _finite_rot(self.rot[k, i]).T + self.pos[k, i]
                                                   for i, w in self.coll_local]))
            self.coll.do_3d_projection()
            self.coll.draw(renderer)

        self.cursor.set_xdata([tk, tk])
        self.ax2.draw_artist(self.cursor)
        self.clock.set_text("t = " + self.clock_fmt.format(tk) + " s")
        self.fig.draw_artist(self.clock)
        return np.asarray(self.canvas.buffer_rgba())
