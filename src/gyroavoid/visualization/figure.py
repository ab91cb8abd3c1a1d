"""The per-run figure: a 3-D view of the scene and stacked time series of one run.

Built on :class:`matplotlib.figure.Figure` with an Agg canvas, never pyplot, so it works
headless and leaves an interactive user's backend alone.

Left: obstacles as their real shapes (translucent grey; obstacles that appear later dashed
and labelled), each vehicle's path (coloured where the gyroscopic term is active), the
vehicle drawn from its geometry (:mod:`~gyroavoid.visualization.glyphs`: a multirotor's
hub, arms and rotors, rotor 1 in orange; a satellite's or a mirror segment's body) with its
body axes at a few instants along the path, start and goal markers, and the detection range
at the first instant avoidance switched on. Depth is honest: a stretch of path (or a
vehicle) that an obstacle hides from the viewer (:func:`hidden_points`, a ray cast towards
the orthographic camera) is drawn dashed *under* the obstacle's translucent surface.
Axes have equal scales. The legend is below the view.
Right, sharing the time axis, each panel with a one-line caption: clearance, position
error, attitude error (when a goal attitude is given), speed, actuator commands and the
Lyapunov function; their legend is above them, the actuators' beside their panel, never
on the data.

Long runs are decimated for drawing without losing extremes: every line is drawn through
each window's minimum and maximum (:func:`envelope`), so e.g. the rotor panel reaches
exactly the recorded smallest and largest rotor speed.
"""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import LogLocator, NullFormatter
from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

from ..geometry.so3 import rotation_angle_deg
from ..simulation.scene_io import Scene, as_scene
from .glyphs import AXIS_COLORS, ROLE_COLORS, part_rgba, vehicle_glyph
from .meshes import shape_mesh, silhouette_edges, sphere_wireframe

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.typing import RcKeyType

__all__ = ["run_figure", "save_run_figure", "vehicle_colors", "envelope", "hidden_points", "FIGSIZE", "MAX_POINTS"]

FIGSIZE = (13.5, 8.0)      # inches; 1485 x 880 px at the default 110 dpi
MAX_POINTS = 2000          # samples per drawn line, at most
_MAX_SEGMENT_POINTS = 240_000  # points per time-series panel over all its lines
_FORMATS = {".png": "png", ".pdf": "pdf", ".svg": "svg"}

INACTIVE = "#1f77b4"       # path colour of a single vehicle while avoidance is off
ACTIVE = "#e8590c"         # path colour (and shading) while avoidance is on
OBSTACLE = "#8c8c8c"
LATE_OBSTACLE = "#9b8fb8"
_FEW = ["#1f77b4", "#2ca02c", "#9467bd", "#17becf", "#8c564b", "#e377c2", "#bcbd22", "#7f7f7f"]

_RC: dict[RcKeyType, Any] = {
    "font.size": 8.5, "axes.labelsize": 8.5, "axes.titlesize": 10, "xtick.labelsize": 7.5,
    "ytick.labelsize": 7.5, "legend.fontsize": 7.5, "axes.linewidth": 0.7,
    "xtick.major.width": 0.6, "ytick.major.width": 0.6, "svg.fonttype": "none",
}


# ----------------------------------------------------------------------------- public API


def run_figure(result, *, show_collision: bool = False) -> Figure:
    """The figure of one :class:`~gyroavoid.simulation.SimulationResult` (Agg canvas attached).

    ``show_collision``: also draw each multirotor's collision sphere (dotted wireframe).
    The 3-D axes keep what they show of each vehicle in ``ax._gyroavoid_vehicles``: a list of
    (vehicle index, sample index, position (3,) m, rotation (3, 3)).
    """
    import matplotlib as mpl

    with mpl.rc_context(_RC):
        return _build(result, show_collision=show_collision)


def save_run_figure(result, path, *, dpi: int = 110, fmt: str | None = None,
                    show_collision: bool = False) -> Path:
    """Write the run figure to ``path``; PNG unless the suffix or ``fmt`` says PDF or SVG.

    The PNG is exactly ``FIGSIZE * dpi`` pixels. The file is written next to its final
    name and renamed into place, so a reader never sees half a figure. Returns the path.
    """
    path = Path(path)
    if fmt is None:
        fmt = _FORMATS.get(path.suffix.lower(), "png")
    fmt = fmt.lower().lstrip(".")
    if fmt not in _FORMATS.values():
        raise ValueError(f"fmt: must be one of png, pdf, svg, got {fmt!r}")
    import matplotlib as mpl

    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    try:
        with mpl.rc_context(_RC):
            fig = _build(result, show_collision=show_collision)
            with open(tmp, "wb") as fh:
                fig.savefig(fh, format=fmt, dpi=dpi, metadata=_metadata(fmt))
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def _metadata(fmt):
    if fmt == "png":
        return {"Software": "gyroavoid"}
    if fmt == "pdf":
        return {"Creator": "gyroavoid", "CreationDate": None}
    return {"Date": None}


# ----------------------------------------------------------------------------- helpers


def _n_controls(spec) -> int:
    return int(spec.n_controls)


def _scene(result):
    """The run's scene description (a live Scenario is converted once and remembered)."""
    sc = result.scenario
    if isinstance(sc, Scene):
        return sc
    cached = getattr(result, "_gyroavoid_scene", None)
    if cached is None or cached[0] is not sc:
        cached = (sc, as_scene(sc))
        try:
            result._gyroavoid_scene = cached
        except AttributeError:  # pragma: no cover - a frozen or slotted result object
            pass
    return cached[1]


def vehicle_colors(n: int) -> list:
    """One colour per vehicle, none of them close to the 'avoidance active' orange."""
    if n <= len(_FEW):
        return [to_rgba(c) for c in _FEW[:n]]
    from matplotlib import colormaps

    return [tuple(c) for c in colormaps["viridis"](np.linspace(0.0, 0.92, n))]


def _sample_index(T: int, max_points: int) -> np.ndarray:
    """Indices of at most max_points samples, always including the first and the last."""
    if T <= max_points:
        return np.arange(T)
    return np.unique(np.linspace(0, T - 1, max_points).round().astype(np.int64))


def _window_reduce(x: np.ndarray, idx: np.ndarray, ufunc) -> np.ndarray:
    """ufunc-reduce x (T, ...) over the windows that start at each idx (the last is a point)."""
    if len(idx) == x.shape[0]:
        return x
    out = ufunc.reduceat(x, idx, axis=0)
    out[-1] = x[idx[-1]]
    return out


class _Series:
    """Lines of one panel gathered as a single LineCollection (fast for hundreds of lines)."""

    def __init__(self, log: bool = False):
        self.log = log
        self.lines: list[np.ndarray] = []
        self.colors: list = []
        self.widths: list[float] = []

    def add(self, t, y, color, lw):
        y = np.asarray(y, dtype=float)
        y = np.where(np.isfinite(y) & ((y > 0) if self.log else True), y, np.nan)
        if np.all(np.isnan(y)):
            return
        self.lines.append(np.column_stack([t, y]))
        self.colors.append(color)
        self.widths.append(lw)

    def draw(self, ax, ylim=None, floor=None, min_span=0.0, empty="no data"):
        if not self.lines:
            ax.text(0.5, 0.5, empty, transform=ax.transAxes, ha="center", va="center",
                    color="0.5", fontsize=8)
            if self.log:
                ax.set_yscale("log")
            return False
        ax.add_collection(LineCollection(self.lines, colors=self.colors, linewidths=self.widths,
                                         capstyle="butt", joinstyle="round"), autolim=False)
        ys = np.concatenate([ln[:, 1] for ln in self.lines])
        ys = ys[np.isfinite(ys)]
        lo, hi = float(ys.min()), float(ys.max())
        if ylim is not None:
            lo = lo if ylim[0] is None else ylim[0]
            hi = hi if ylim[1] is None else min(hi, ylim[1])
        if self.log:
            ax.set_yscale("log")
            ax.yaxis.set_minor_formatter(NullFormatter())
            ax.yaxis.set_major_locator(LogLocator(base=10.0, numticks=5))
            if floor is not None:
                lo = max(lo, floor)
            lo = min(lo, hi / 10.0) if hi > 0 else lo
            f = (hi / lo) ** 0.06
            ax.set_ylim(lo / f, hi * f)
        else:
            hi = max(hi, lo + min_span)
            span = hi - lo if hi > lo else max(abs(hi), 1.0)
            ax.set_ylim(lo - 0.06 * span, hi + 0.08 * span)
        return True


# ----------------------------------------------------------------------------- the figure


def _build(result, show_collision: bool = False) -> Figure:
    sc = _scene(result)
    vehicles = list(sc.vehicles)
    N = len(vehicles)
    colors = vehicle_colors(N)

    fig = Figure(figsize=FIGSIZE)
    FigureCanvasAgg(fig)
    fig.patch.set_facecolor("white")

    has_att = any(v.goal.attitude is not None for v in vehicles)
    panels = ["clearance", "position", *(["attitude"] if has_att else []), "speed", "controls", "lyapunov"]
    gl = fig.add_gridspec(1, 1, left=0.0, right=0.585, top=0.915, bottom=0.075)
    gr = fig.add_gridspec(len(panels), 1, left=0.662, right=0.925, top=0.86, bottom=0.065, hspace=0.42)
    ax3 = fig.add_subplot(gl[0, 0], projection="3d")
    axes: list[Axes] = []
    for k in range(len(panels)):
        axes.append(fig.add_subplot(gr[k, 0], sharex=axes[0] if axes else None))

    w = np.nan_to_num(np.asarray(result.avoidance_weight, dtype=float), nan=0.0)
    active = w > 0.0

    _draw_scene(ax3, result, colors, active, show_collision=show_collision)
    _draw_series(axes, panels, result, colors, active)

    title = sc.name
    fig.suptitle(title, x=0.01, y=0.985, ha="left", fontsize=12.5, fontweight="bold")
    sub = _summary(result)
    if getattr(sc, "description", ""):
        sub = sc.description.strip().splitlines()[0] + ("\n" + sub if sub else "")
    if sub:
        fig.text(0.01, 0.955, sub, ha="left", va="top", fontsize=8.5, color="0.25")
    return fig


def _g(x: float, unit: str = "") -> str:
    """A number for the summary line: 3 significant digits, tiny values as '< 0.001'."""
    x = float(x)
    return (f"< 0.001{unit}" if 0 <= x < 1e-3 else f"{x:.3g}{unit}")


def _summary(result) -> str:
    m = result.metrics or {}
    vs = m.get("vehicles") or []
    if not vs:
        return ""

    def num(key):
        return [v.get(key) for v in vs if v.get(key) is not None]

    parts = []
    if len(vs) == 1:
        v = vs[0]
        if v.get("min_clearance_m") is not None:
            parts.append(f"min clearance {v['min_clearance_m']:.3g} m")
        if v.get("final_position_error_m") is not None:
            parts.append(f"final position error {_g(v['final_position_error_m'], ' m')}")
        if v.get("final_attitude_error_deg") is not None:
            parts.append(f"final attitude error {_g(v['final_attitude_error_deg'], '°')}")
        if v.get("time_to_goal_s") is not None:
            parts.append(f"goal reached at {v['time_to_goal_s']:.3g} s")
        if v.get("avoidance_active_fraction") is not None:
            parts.append(f"avoidance active {100 * v['avoidance_active_fraction']:.0f} % of the time")
        parts.append(f"COLLISION at t = {v['first_collision_time_s']:.3g} s" if v.get("collided")
                     else "no collision")
    else:
        parts.append(f"{len(vs)} vehicles")
        before = num("min_clearance_before_latching_m")
        mc = num("min_clearance_m")
        if before:    # latching fleets: contact at latching is intended, report what came before
            parts.append(f"min clearance before latching {min(before):.3g} m")
        elif mc:
            parts.append(f"min clearance {min(mc):.3g} m")
        fe = num("final_position_error_m")
        if fe:
            worst = _g(max(fe), ' m')
            parts.append(f"final position error {worst}" if worst.startswith("<") else f"final position error ≤ {worst}")
        reached = sum(v.get("time_to_goal_s") is not None for v in vs)
        parts.append(f"{reached}/{len(vs)} at goal")
        nc = sum(bool(v.get("collided")) for v in vs)
        parts.append(f"{nc} collided" if nc else "no collision")
    parts.append(f"duration {m.get('duration_s', float(result.t[-1])):.3g} s")
    return "  ·  ".join(parts)


# ----------------------------------------------------------------------------- 3-D view


def _snapshot_indices(pos: np.ndarray, n: int, size: float = 0.0) -> np.ndarray:
    """Up to n sample indices evenly spaced in path length, the last and first always
    included, and none closer than 2.2 * size to an already chosen one (no overlapping
    drawings)."""
    T = len(pos)
    if T == 1 or n <= 1:
        return np.array([T - 1])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pos, axis=0), axis=1))])
    if s[-1] <= 1e-9:
        return np.array([T - 1])
    cand = np.clip(np.searchsorted(s, np.linspace(0.0, s[-1], n)), 0, T - 1)
    order = [T - 1, 0, *cand[1:-1]]
    keep: list[int] = []
    for k in order:
        if all(np.linalg.norm(pos[k] - pos[j]) > 2.2 * size for j in keep):
            keep.append(int(k))
    return np.array(sorted(set(keep)))


ELEV, AZIM = 24.0, -58.0   # view of the 3-D panel, degrees


def _eye() -> np.ndarray:
    e, a = math.radians(ELEV), math.radians(AZIM)
    return np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])


def _is_polytope(shape) -> bool:
    return shape.vertices() is not None


def _outline(m, shape) -> list:
    """The lines that outline a mesh: its sharp edges, and the silhouette of a curved shape."""
    out = []
    if len(m.edges):
        out.append(m.edge_segments())
    if not _is_polytope(shape):
        out.append(m.vertices[silhouette_edges(m, _eye())])
    return out


def _add_surfaces(ax, tris: list, cols: list, zorder: float, antialiased: bool = True):
    """Triangles as one shaded collection; back faces (convex shapes, orthographic view) culled."""
    if not tris:
        return
    tri = np.concatenate(tris)
    col = np.concatenate(cols)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    front = n @ _eye() > -1e-12 * np.linalg.norm(n, axis=1)
    tri, col = tri[front], col[front]
    ax.add_collection3d(Poly3DCollection(tri, facecolors=_shade(tri, col), edgecolors="none", linewidths=0.0,
                                         antialiased=antialiased, zorder=zorder))


def _draw_scene(ax, result, colors, active, show_collision=False):
    sc = _scene(result)
    vehicles = list(sc.vehicles)
    N = len(vehicles)
    pos = np.asarray(result.position, dtype=float)
    rot = np.asarray(result.rotation, dtype=float)
    T = pos.shape[0]

    ax.computed_zorder = False   # explicit layers: obstacles, paths, vehicles, markers
    bounds = [pos.reshape(-1, 3)]
    labels = []

    # obstacles (translucent; the ones that appear later dashed and tinted)
    n_obs = len(sc.obstacles)
    res_obs = 24 if n_obs <= 20 else 14
    any_late = False
    o_tri, o_col, o_edges, o_late_edges = [], [], [], []
    for o in sc.obstacles:
        m = shape_mesh(o.shape, o.position, o.attitude, resolution=res_obs)
        bounds.append(m.vertices)
        late = o.appears_at > 0.0
        any_late |= late
        o_tri.append(m.polygons())
        o_col.append(np.tile(to_rgba(LATE_OBSTACLE if late else OBSTACLE, 0.22 if late else 0.42),
                             (len(m.triangles), 1)))
        if late:
            o_late_edges.append(m.wire_segments())
            top = m.vertices[np.argmax(m.vertices[:, 2])]
            label = f"appears at t={o.appears_at:g} s"
            labels.append((top, f"{o.name}: {label}" if o.name else label))
        else:
            o_edges += _outline(m, o.shape)
    _add_surfaces(ax, o_tri, o_col, zorder=1)
    if o_edges:
        ax.add_collection3d(Line3DCollection(np.concatenate(o_edges), colors=[to_rgba("0.35", 0.7)],
                                             linewidths=0.6, zorder=1.1))
    if o_late_edges:
        ax.add_collection3d(Line3DCollection(np.concatenate(o_late_edges), colors=[to_rgba("#5e5180", 0.8)],
                                             linewidths=0.7, linestyles=(0, (3, 2)), zorder=1.1))

    # detection range at the first instant avoidance became active
    det_drawn = False
    if N == 1:
        for i, v in enumerate(vehicles):
            on = np.nonzero(active[:, i])[0]
            if not len(on):
                continue
            r = float(v.controller.detection_range)
            ws = sphere_wireframe(pos[on[0], i], r, n_rings=3, n_meridians=3, resolution=40)
            ax.add_collection3d(Line3DCollection(ws, colors=[to_rgba(ACTIVE, 0.30)], linewidths=0.6, zorder=1.5))
            bounds.append(ws.reshape(-1, 3))
            det_drawn = True

    # paths, coloured by avoidance activity: one vehicle blue/orange; several vehicles in
    # their own colours over an orange halo where avoidance is on. A segment that an obstacle
    # hides from the viewer is drawn dashed *below* the obstacle's translucent surface.
    occ = _occluders(sc)
    idx = _sample_index(T, MAX_POINTS if N <= 8 else max(200, MAX_POINTS * 8 // N))
    segs, segc, halo, hid = [], [], [], []
    lw = 1.8 if N == 1 else 1.4 if N <= 8 else 0.8
    for i in range(N):
        p = pos[idx, i]
        if len(p) < 2:
            continue
        act = _window_reduce(active[:, i], idx, np.logical_or)[:-1]
        hidden = hidden_points(p, occ)
        hseg = hidden[:-1] | hidden[1:]
        sg = np.stack([p[:-1], p[1:]], axis=1)
        c = np.tile(np.asarray(to_rgba(INACTIVE) if N == 1 else colors[i]), (len(sg), 1))
        if N == 1:
            c[act] = to_rgba(ACTIVE)
        else:
            halo.append(sg[act & ~hseg])
        segs.append(sg[~hseg])
        segc.append(c[~hseg])
        faded = c[hseg].copy()
        faded[:, 3] *= 0.55                  # behind the obstacle: fainter, and dashed
        hid.append((sg[hseg], faded))
    if hid and sum(len(h[0]) for h in hid):
        ax.add_collection3d(Line3DCollection(np.concatenate([h[0] for h in hid]),
                                             colors=np.concatenate([h[1] for h in hid]), linewidths=lw,
                                             linestyles=(0, (2.0, 1.6)), zorder=0.9, gid="path-hidden"))
    if halo and sum(map(len, halo)):
        ax.add_collection3d(Line3DCollection(np.concatenate(halo), colors=[to_rgba(ACTIVE, 0.45)],
                                             linewidths=lw + (3.5 if N <= 8 else 2.0), capstyle="round",
                                             zorder=1.9))
    if segs and sum(map(len, segs)):
        ax.add_collection3d(Line3DCollection(np.concatenate(segs), colors=np.concatenate(segc),
                                             linewidths=lw, capstyle="round", zorder=2, gid="path"))
    any_hidden = bool(hid and sum(len(h[0]) for h in hid))

    # the vehicles as drawn from their geometry (glyphs.py) at a few instants along their
    # paths, each with its body axes; one hidden by an obstacle is drawn below it
    n_snap = 5 if N == 1 else 4 if N <= 3 else 3 if N <= 8 else 2
    res_veh = 16 if N <= 8 else 10
    drawn = []           # (vehicle, sample, position, rotation): what the artists show
    layers = {False: ([], [], [], []), True: ([], [], [], [])}   # hidden -> tris, cols, edges, axes
    for i, v in enumerate(vehicles):
        body = colors[i] if N > 1 else to_rgba("#3b5b8c")
        g = vehicle_glyph(v, resolution=res_veh)
        tri_local = g.vertices()[g.triangles()]
        part_col = np.array([part_rgba(pt.role, body, 0.92) for pt in g.parts])[g.part_of_triangle()]
        for k in _snapshot_indices(pos[:, i], n_snap, v.shape.bounding_radius):
            R = _finite_rot(rot[k, i])
            if not np.all(np.isfinite(pos[k, i])):
                continue
            h = bool(hidden_points(pos[k, i][None], occ)[0])
            tris, cols, edges, axs = layers[h]
            tris.append(tri_local @ R.T + pos[k, i])
            cols.append(part_col)
            if g.kind == "body":
                m = shape_mesh(v.shape, pos[k, i], R, resolution=res_veh)
                edges += _outline(m, v.shape)
            axs.append(g.axes @ R.T + pos[k, i])
            drawn.append((i, int(k), pos[k, i].copy(), R.copy()))
    for h, (tris, cols, edges, axs) in layers.items():
        z = 0.95 if h else 3
        _add_surfaces(ax, tris, cols, zorder=z)
        if edges:
            ax.add_collection3d(Line3DCollection(np.concatenate(edges), colors=[to_rgba("0.1", 0.8)],
                                                 linewidths=0.4 if N > 8 else 0.5, zorder=z + 0.1))
        if axs:
            ax.add_collection3d(Line3DCollection(np.concatenate(axs), colors=[to_rgba(c) for c in AXIS_COLORS] * len(axs),
                                                 linewidths=0.8 if N > 8 else 1.3, zorder=z + 0.2,
                                                 gid="vehicle-axes-hidden" if h else "vehicle-axes"))
    if show_collision:
        wires = []
        for i, v in enumerate(vehicles):
            if vehicle_glyph(v).collision is None:
                continue
            for (j, k, p, R) in drawn:
                if j == i:
                    wires.append(shape_mesh(v.shape, p, R, resolution=16).wire_segments())
        if wires:
            ax.add_collection3d(Line3DCollection(np.concatenate(wires), colors=[to_rgba("#7048e8", 0.45)],
                                                 linewidths=0.5, linestyles=(0, (1.5, 1.5)), zorder=3.3,
                                                 gid="collision-shape"))
    ax._gyroavoid_vehicles = drawn
    any_multirotor = any(vehicle_glyph(v).kind == "multirotor" for v in vehicles)

    start = pos[0]
    goals = np.array([v.goal.position for v in vehicles])
    bounds.append(goals)
    ms = 28 if N <= 8 else 10
    ax.scatter(start[:, 0], start[:, 1], start[:, 2], s=ms, c=[colors[i] if N > 1 else INACTIVE for i in range(N)],
               edgecolors="k", linewidths=0.5, marker="o", depthshade=False, zorder=4)
    ax.scatter(goals[:, 0], goals[:, 1], goals[:, 2], s=150 if N <= 8 else 40, c="gold", edgecolors="k",
               linewidths=0.6, marker="*", depthshade=False, zorder=4.1, alpha=0.95)

    for top, label in labels:
        ax.text(top[0], top[1], top[2], "  " + label, fontsize=7.5, color="#4b3f72", ha="left", va="bottom",
                zorder=5)

    _equal_axes(ax, np.concatenate(bounds))
    ax.set_xlabel("x [m]", labelpad=2)
    ax.set_ylabel("y [m]", labelpad=2)
    ax.set_zlabel("z [m]", labelpad=-3)
    from matplotlib.ticker import MaxNLocator
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(nbins=6, steps=[1, 2, 2.5, 5, 10]))
    ax.tick_params(axis="both", which="major", pad=-1)
    ax.set_proj_type("ortho")
    ax.view_init(elev=ELEV, azim=AZIM)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_pane_color((0.97, 0.97, 0.97, 1.0))
        axis._axinfo["grid"]["color"] = (0.85, 0.85, 0.85, 1.0)
        axis._axinfo["grid"]["linewidth"] = 0.5

    # legend: below the 3-D view, never over it
    if N == 1:
        handles = [Line2D([], [], color=INACTIVE, lw=1.8, label="path, avoidance off"),
                   Line2D([], [], color=ACTIVE, lw=1.8, label="path, avoidance on")]
    else:
        handles = [Line2D([], [], color="0.45", lw=1.4, label="path (vehicle colour)"),
                   Line2D([], [], color=to_rgba(ACTIVE, 0.45), lw=4.9, label="avoidance on")]
    if any_hidden:
        handles.append(Line2D([], [], color="0.35", lw=1.4, ls=(0, (2.0, 1.6)), label="path behind an obstacle"))
    handles += [Line2D([], [], ls="none", marker="o", mfc=INACTIVE if N == 1 else "0.6", mec="k", mew=0.5,
                       ms=5, label="start"),
                Line2D([], [], ls="none", marker="*", mfc="gold", mec="k", mew=0.6, ms=10, label="goal")]
    if n_obs:
        handles.append(Patch(facecolor=to_rgba(OBSTACLE, 0.45), edgecolor="0.35", lw=0.5, label="obstacle"))
    if any_late:
        handles.append(Patch(facecolor=to_rgba(LATE_OBSTACLE, 0.3), edgecolor="#5e5180", lw=0.7, ls="--",
                             label="obstacle appearing later"))
    if det_drawn:
        handles.append(Line2D([], [], color=to_rgba(ACTIVE, 0.5), lw=0.8,
                              label="detection range (first activation)"))
    handles.append(Line2D([], [], color=AXIS_COLORS[0], lw=1.3, label="body axes x / y / z"))
    handles.append(Line2D([], [], color=AXIS_COLORS[1], lw=1.3, label="_"))
    handles.append(Line2D([], [], color=AXIS_COLORS[2], lw=1.3, label="_"))
    handles = [h for h in handles if h.get_label() != "_"]
    if any_multirotor:
        handles.append(Patch(facecolor=ROLE_COLORS["front-rotor"], edgecolor="none", label="rotor 1 (body +x)"))
    if show_collision:
        handles.append(Line2D([], [], color=to_rgba("#7048e8", 0.7), lw=0.8, ls=(0, (1.5, 1.5)),
                              label="collision sphere"))
    handles.append(Patch(facecolor=to_rgba("#3b5b8c" if N == 1 else "0.6", 0.9), edgecolor="none",
                         label="vehicle at evenly spaced instants"))
    ax.figure.legend(handles=handles, loc="lower left", bbox_to_anchor=(0.008, 0.004), ncol=4, frameon=False,
                     fontsize=7.2, handlelength=1.8, columnspacing=1.2, borderaxespad=0.2)


def _finite_rot(R) -> np.ndarray:
    R = np.asarray(R, dtype=float)
    return R if np.all(np.isfinite(R)) else np.eye(3)


def _screen_basis() -> np.ndarray:
    """(2, 3) unit vectors spanning the view plane of the orthographic 3-D panel."""
    e = _eye()
    u = np.cross([0.0, 0.0, 1.0], e)
    u /= np.linalg.norm(u)
    return np.stack([u, np.cross(e, u)])


def _occluders(sc) -> list:
    """(triangles (F, 3, 3), 2-D outline Path, 2-D bounding box) of every obstacle, in the view."""
    from matplotlib.path import Path as MPath
    from scipy.spatial import ConvexHull as Hull

    B = _screen_basis()
    out = []
    for o in sc.obstacles:
        m = shape_mesh(o.shape, o.position, o.attitude, resolution=20)
        q = m.vertices @ B.T
        if not np.all(np.isfinite(q)):
            continue
        try:
            hull = Hull(q)
        except Exception:    # a degenerate (flat) outline hides nothing
            continue
        out.append((m.polygons(), MPath(q[hull.vertices]), (q.min(axis=0), q.max(axis=0))))
    return out


def hidden_points(points: np.ndarray, occluders: list) -> np.ndarray:
    """(P,) True where an obstacle lies between the point (P, 3) m and the viewer of the 3-D
    panel (orthographic, elevation ELEV, azimuth AZIM): the ray from the point towards the
    viewer enters one of the ``occluders`` (:func:`_occluders`) meshes."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    hidden = np.zeros(len(pts), dtype=bool)
    if not occluders or not len(pts):
        return hidden
    ok = np.all(np.isfinite(pts), axis=1)
    e = _eye()
    q = pts @ _screen_basis().T
    for tri, outline, (lo, hi) in occluders:
        cand = ok & ~hidden & np.all((q >= lo) & (q <= hi), axis=1)
        if not cand.any():
            continue
        ci = np.nonzero(cand)[0]
        ci = ci[outline.contains_points(q[ci])]
        if not len(ci):
            continue
        # Möller–Trumbore: does p + s e (s > 0) cross a triangle?
        v0, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
        pv = np.cross(e, e2)                               # (F, 3)
        det = np.einsum("ij,ij->i", e1, pv)
        good = np.abs(det) > 1e-14
        v0, e1, e2, pv, inv = v0[good], e1[good], e2[good], pv[good], 1.0 / det[good]
        for c0 in range(0, len(ci), 512):
            c = ci[c0:c0 + 512]
            tv = pts[c][:, None, :] - v0[None]             # (C, F, 3)
            u = np.einsum("cfk,fk->cf", tv, pv) * inv
            qv = np.cross(tv, e1[None])
            w = (qv @ e) * inv
            s = np.einsum("cfk,fk->cf", qv, e2) * inv
            hit = (u >= 0) & (w >= 0) & (u + w <= 1) & (s > 1e-9)
            hidden[c[hit.any(axis=1)]] = True
    return hidden


_LIGHT = np.array([-0.45, -0.55, 0.70]) / np.linalg.norm([-0.45, -0.55, 0.70])


def _shade(tri: np.ndarray, rgba: np.ndarray) -> np.ndarray:
    """Lambert shading of triangle colours under a fixed light from the upper front-left."""
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    k = 0.56 + 0.44 * np.clip(n @ _LIGHT, -1.0, 1.0)
    out = rgba.copy()
    out[:, :3] = np.clip(rgba[:, :3] * k[:, None], 0.0, 1.0)
    return out


def _equal_axes(ax, pts: np.ndarray):
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if not len(pts):
        pts = np.zeros((1, 3))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    c = 0.5 * (lo + hi)
    span = hi - lo
    big = max(float(span.max()), 1e-3)
    span = np.maximum(span, 0.3 * big) * 1.06
    ax.set_xlim(c[0] - span[0] / 2, c[0] + span[0] / 2)
    ax.set_ylim(c[1] - span[1] / 2, c[1] + span[1] / 2)
    ax.set_zlim(c[2] - span[2] / 2, c[2] + span[2] / 2)
    ax.set_box_aspect(tuple(span / big), zoom=0.96)


# ----------------------------------------------------------------------------- time series


def _control_label(vehicles) -> str:
    kinds = {(v.control_name, v.control_unit) for v in vehicles}
    if len(kinds) == 1:
        name, unit = kinds.pop()
        name = name.replace(" ", "\n", 1) if len(name) > 8 else name
        return f"{name} [{unit}]" if unit else name
    return "control\ninput"


def _draw_limits(ax, vehicles):
    """Dashed lines at the actuators' limits; limits far off the data's scale are named instead."""
    limits = sorted({v.control_limits for v in vehicles if v.control_limits is not None})
    if not limits:
        return
    lo, hi = ax.get_ylim()
    span = hi - lo
    off = []
    for k, (a, b) in enumerate(limits):
        for val in (a, b):
            if lo - 0.6 * span <= val <= hi + 0.6 * span:
                ax.axhline(val, color="#d62728", lw=0.8, ls="--", alpha=0.8)
                lo, hi = min(lo, val - 0.05 * span), max(hi, val + 0.05 * span)
            else:
                off.append(val)
    ax.set_ylim(lo, hi)
    unit = vehicles[0].control_unit
    text = "limits " + ", ".join(f"{a:g}–{b:g}" for a, b in limits) + (f" {unit}" if unit else "")
    if off:
        text += " (" + ", ".join(f"{x:g}" for x in off) + " off scale)"
    ax.text(0.995, 0.04, text, transform=ax.transAxes, ha="right", va="bottom", fontsize=6.5, color="#a31f1f",
            bbox=dict(boxstyle="square,pad=0.15", facecolor="white", edgecolor="none", alpha=0.75))


def envelope(t: np.ndarray, y: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A line (T,) decimated to the windows that start at ``idx`` without losing extremes:
    each window contributes its minimum and its maximum (NaN ignored) at its start time,
    so the drawn line reaches exactly the recorded minimum and maximum. Returns (t', y');
    the line itself when no decimation is needed."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if len(idx) >= len(t):
        return t, y
    with np.errstate(invalid="ignore"):
        lo = np.fmin.reduceat(y, idx)
        hi = np.fmax.reduceat(y, idx)
    return np.repeat(t[idx], 2), np.column_stack([lo, hi]).ravel()


def _lyapunov_label(vehicles) -> str:
    kinds = {bool(v.fully_actuated) for v in vehicles}
    if kinds == {True}:
        return "V of eq. (9)"
    if kinds == {False}:
        return "V₂ of eq. (26)"
    return "V of eq. (9) / (26)"


def _draw_series(axes, panels, result, colors, active):
    sc = _scene(result)
    vehicles = list(sc.vehicles)
    N = len(vehicles)
    t = np.asarray(result.t, dtype=float)
    T = len(t)
    pos = np.asarray(result.position, dtype=float)
    vel = np.asarray(result.velocity, dtype=float)
    lw = 1.2 if N == 1 else 0.9 if N <= 8 else 0.5
    alpha = 1.0 if N <= 8 else 0.6
    col = [to_rgba(c, alpha) for c in colors] if N > 1 else [to_rgba("#1f3b66")]

    n_ctrl = [_n_controls(v) for v in vehicles]
    n_lines = {"controls": max(sum(n_ctrl), 1)}
    idx_cache = {}
    decimated = []

    def sample(kind):
        """Window starts: half the point budget, as each window draws its min and max."""
        n = n_lines.get(kind, N)
        budget = int(min(MAX_POINTS, max(200, _MAX_SEGMENT_POINTS // n))) // 2
        if budget not in idx_cache:
            idx_cache[budget] = _sample_index(T, budget)
        if len(idx_cache[budget]) < T:
            decimated.append(kind)
        return idx_cache[budget]

    ax_by = dict(zip(panels, axes))
    for ax in axes:
        ax.grid(True, lw=0.4, color="0.88")
        ax.set_axisbelow(True)
        ax.tick_params(length=2.5, pad=1.5)
        for s in ("top", "right"):
            ax.spines[s].set_visible(False)

    def explain(ax, text):
        ax.set_title(text, loc="left", fontsize=7, color="0.3", pad=2.5)

    fleet = N > 1
    # --- clearance
    ax = ax_by["clearance"]
    idx = sample("clearance")
    clr = np.asarray(result.clearance, dtype=float)
    clr = np.where(np.isfinite(clr), clr, np.nan)
    s = _Series()
    for i in range(N):
        s.add(*envelope(t, clr[:, i], idx), col[i], lw)
    det = sorted({float(v.controller.detection_range) for v in vehicles})
    cap = 4.0 * max(det) if det else None
    gaps = bool(np.isnan(clr).any() and np.isfinite(clr).any())
    if s.draw(ax, ylim=(None, cap), empty="nothing to collide with"):
        ax.axhline(0.0, color="k", lw=0.8)
        lo = ax.get_ylim()[0]
        if lo < 0:
            ax.axhspan(lo, 0.0, color="#d62728", alpha=0.08, lw=0)
        for k, d in enumerate(det):
            ax.axhline(d, color="0.3", lw=0.8, ls="--", label="detection range" if k == 0 else None)
        top = ax.get_ylim()[1]
        if max(det) > top:
            ax.set_ylim(top=max(det) * 1.1)
    for o in sc.obstacles:
        if o.appears_at > 0:
            ax.axvline(o.appears_at, color="#5e5180", lw=0.8, ls=":")
    if any(o.appears_at > 0 for o in sc.obstacles):
        ax.plot([], [], color="#5e5180", lw=0.8, ls=":", label="obstacle appears")
    what = "obstacle or vehicle" if fleet else "obstacle"
    # where nothing is within the detection range the clearance is not measured (no line)
    explain(ax, f"clearance to the nearest {what}" + (" within detection range" if gaps else "") + " (< 0: contact)")
    ax.set_ylabel("clearance\n[m]")

    # --- position error
    ax = ax_by["position"]
    idx = sample("position")
    goals = np.array([v.goal.position for v in vehicles])
    err = np.linalg.norm(pos - goals[None], axis=2)
    s = _Series(log=True)
    for i in range(N):
        s.add(*envelope(t, err[:, i], idx), col[i], lw)
    if s.draw(ax, floor=1e-6):
        tols = sorted({float(v.goal.tolerance) for v in vehicles})
        for k, tol in enumerate(tols):
            ax.axhline(tol, color="0.3", lw=0.8, ls=":", label="goal tolerance" if k == 0 else None)
    explain(ax, "position error ‖x − x_goal‖ (log scale; dotted: goal tolerance)")
    ax.set_ylabel("position\nerror [m]")

    # --- attitude error
    if "attitude" in ax_by:
        ax = ax_by["attitude"]
        idx = sample("attitude")
        rot = np.asarray(result.rotation, dtype=float)
        s = _Series()
        for i, v in enumerate(vehicles):
            if v.goal.attitude is not None:
                s.add(*envelope(t, rotation_angle_deg(rot[:, i], v.goal.attitude), idx), col[i], lw)
        s.draw(ax, ylim=(0.0, None), min_span=1.0)
        explain(ax, "attitude error: rotation angle from the goal attitude")
        ax.set_ylabel("attitude\nerror [deg]")

    # --- speed
    ax = ax_by["speed"]
    idx = sample("speed")
    spd = np.linalg.norm(vel, axis=2)
    s = _Series()
    for i in range(N):
        s.add(*envelope(t, spd[:, i], idx), col[i], lw)
    s.draw(ax, ylim=(0.0, None), min_span=1e-3)
    explain(ax, "speed ‖ẋ‖")
    ax.set_ylabel("speed\n[m/s]")

    # --- controls
    ax = ax_by["controls"]
    idx = sample("controls")
    u = np.asarray(result.controls, dtype=float)
    s = _Series()
    if N == 1:
        from matplotlib import colormaps

        C = n_ctrl[0]
        cmap = colormaps["tab10" if C <= 10 else "tab20"]
        for j in range(min(C, u.shape[2])):
            s.add(*envelope(t, u[:, 0, j], idx), cmap(j % cmap.N), 0.9)
    else:
        for i in range(N):
            for j in range(min(n_ctrl[i], u.shape[2])):
                s.add(*envelope(t, u[:, i, j], idx), to_rgba(colors[i], 0.75 if N <= 8 else 0.4),
                      0.7 if N <= 8 else 0.35)
    drawn = s.draw(ax)
    ax.set_ylabel(_control_label(vehicles))
    kinds = {v.control_name for v in vehicles}
    name = kinds.pop() if len(kinds) == 1 else "actuator command"
    symbol = "ω_i" if name == "rotor speed" else "u_i"
    explain(ax, f"{name}s {symbol} as applied" + (" (per window: min and max)" if "controls" in decimated else ""))
    if drawn:
        _draw_limits(ax, vehicles)
    if N == 1 and n_ctrl[0] <= 12 and s.lines:
        pre = "ω" if name == "rotor speed" else "u"
        hs = [Line2D([], [], color=c, lw=1.2, label=f"{pre}{j + 1}") for j, c in enumerate(s.colors)]
        ax.legend(handles=hs, loc="upper left", bbox_to_anchor=(1.01, 1.05), ncol=1 if len(hs) <= 5 else 2,
                  fontsize=6.5, frameon=False, handlelength=1.0, columnspacing=0.6, handletextpad=0.3,
                  borderaxespad=0.0, labelspacing=0.25)

    # --- Lyapunov function
    ax = ax_by["lyapunov"]
    idx = sample("lyapunov")
    V = np.asarray(result.lyapunov, dtype=float)
    s = _Series(log=True)
    for i in range(N):
        s.add(*envelope(t, V[:, i], idx), col[i], lw)
    s.draw(ax, floor=1e-12, empty="V = 0 throughout")
    explain(ax, f"Lyapunov function {_lyapunov_label(vehicles)} (log scale)")
    ax.set_ylabel("Lyapunov\nfunction V")

    # --- shared decorations
    t0, t1 = (float(t[0]), float(t[-1])) if T else (0.0, 1.0)
    axes[0].set_xlim(t0, t1 if t1 > t0 else t0 + 1.0)
    for ax in axes[:-1]:
        ax.tick_params(labelbottom=False)
    axes[-1].set_xlabel("time [s]")
    for ax in axes:
        ax.yaxis.set_label_coords(-0.085, 0.5)

    # one legend for the panels, above them (never on the data)
    hs = []
    if N == 1 and T > 1:
        idx = sample("position")
        act = _window_reduce(active[:, 0], idx, np.logical_or)
        if act.any():
            for ax in axes:
                ax.fill_between(t[idx], 0, 1, where=act, step="post", transform=ax.get_xaxis_transform(),
                                color=ACTIVE, alpha=0.10, lw=0)
            hs.append(Patch(facecolor=to_rgba(ACTIVE, 0.25), label="avoidance on"))
    elif 1 < N <= 8:
        hs = [Line2D([], [], color=colors[i], lw=1.4, label=v.name) for i, v in enumerate(vehicles)]
    elif N > 8:
        hs = [Line2D([], [], color=colors[0], lw=1.0, label=f"{N} vehicles, one colour each")]
    for name in ("clearance", "position"):
        extra, _ = ax_by[name].get_legend_handles_labels()
        hs += extra
    if hs:
        axes[0].figure.legend(handles=hs, loc="lower right", bbox_to_anchor=(0.925, 0.895), fontsize=7,
                              frameon=False, ncol=min(len(hs), 6), borderaxespad=0.0, handlelength=1.4,
                              columnspacing=0.9)
