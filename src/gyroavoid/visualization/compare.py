"""The figure of ``gyroavoid compare``: the variants of one scenario overlaid.

Left, the 3-D scene (obstacles as in the run figure) with every variant's path in its own
colour (one line style per vehicle), the vehicles drawn with their body axes at the end.
Right, against time: each variant's clearance, position error, and its actuator commands
as the band between the smallest and the largest command at each instant (min/max kept
when decimating). One legend below the panels names the variants.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from mpl_toolkits.mplot3d.art3d import Line3DCollection

from .figure import (
    _RC,
    AZIM,
    ELEV,
    MAX_POINTS,
    OBSTACLE,
    _add_surfaces,
    _equal_axes,
    _outline,
    _sample_index,
    _scene,
    envelope,
)
from .glyphs import AXIS_COLORS
from .meshes import shape_mesh

__all__ = ["compare_figure", "save_compare_figure", "VARIANT_COLORS"]

VARIANT_COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf", "#e377c2"]
_STYLES = ["-", "--", ":", "-."]


def compare_figure(results, labels) -> Figure:
    """The overlay figure of ``results`` (SimulationResults of one scenario's variants) with
    their ``labels`` (Agg canvas attached)."""
    import matplotlib as mpl

    if len(results) != len(labels) or not results:
        raise ValueError("compare_figure: one label per result, at least one result")
    with mpl.rc_context(_RC):
        return _build(list(results), [str(x) for x in labels])


def save_compare_figure(results, labels, path, *, dpi: int = 110) -> Path:
    """Write :func:`compare_figure` as PNG to ``path`` (atomically); return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    try:
        fig = compare_figure(results, labels)
        with open(tmp, "wb") as fh:
            fig.savefig(fh, format="png", dpi=dpi, metadata={"Software": "gyroavoid"})
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def _color(k):
    return VARIANT_COLORS[k % len(VARIANT_COLORS)]


def _build(results, labels) -> Figure:
    fig = Figure(figsize=(13.5, 7.6))
    FigureCanvasAgg(fig)
    sc = _scene(results[0])
    ax3 = fig.add_subplot(fig.add_gridspec(1, 1, left=0.0, right=0.55, top=0.92, bottom=0.12)[0, 0],
                          projection="3d")
    gr = fig.add_gridspec(3, 1, left=0.63, right=0.985, top=0.90, bottom=0.16, hspace=0.38)
    axes = [fig.add_subplot(gr[0, 0])]
    axes += [fig.add_subplot(gr[k, 0], sharex=axes[0]) for k in (1, 2)]
    ax3.computed_zorder = False

    bounds = []
    tri, col, edges = [], [], []
    for o in sc.obstacles:
        m = shape_mesh(o.shape, o.position, o.attitude, resolution=24)
        bounds.append(m.vertices)
        tri.append(m.polygons())
        col.append(np.tile(to_rgba(OBSTACLE, 0.35), (len(m.triangles), 1)))
        edges += _outline(m, o.shape)
    _add_surfaces(ax3, tri, col, zorder=1)
    if edges:
        ax3.add_collection3d(Line3DCollection(np.concatenate(edges), colors=[to_rgba("0.35", 0.7)], linewidths=0.6,
                                              zorder=1.1))
    for k, r in enumerate(results):
        pos = np.asarray(r.position, dtype=float)
        rot = np.asarray(r.rotation, dtype=float)
        idx = _sample_index(len(pos), MAX_POINTS)
        bounds.append(pos.reshape(-1, 3))
        for i in range(pos.shape[1]):
            p = pos[idx, i]
            ax3.plot(p[:, 0], p[:, 1], p[:, 2], color=_color(k), lw=1.6, ls=_STYLES[i % len(_STYLES)], zorder=2,
                     gid=f"variant-{k}-path")
            R = rot[-1, i] if np.all(np.isfinite(rot[-1, i])) else np.eye(3)
            L = 1.35 * float(_scene(r).vehicles[i].shape.bounding_radius)
            segs = np.stack([np.repeat(pos[-1, i][None], 3, 0), pos[-1, i] + L * R.T], axis=1)
            ax3.add_collection3d(Line3DCollection(segs, colors=list(AXIS_COLORS), linewidths=1.2, zorder=3))
    goals = np.array([v.goal.position for v in sc.vehicles])
    bounds.append(goals)
    ax3.scatter(goals[:, 0], goals[:, 1], goals[:, 2], s=120, c="gold", edgecolors="k", marker="*",
                depthshade=False, zorder=4)
    _equal_axes(ax3, np.concatenate(bounds))
    ax3.set_proj_type("ortho")
    ax3.view_init(elev=ELEV, azim=AZIM)
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.set_title("paths of the variants (end pose with body axes; ★ goal)", fontsize=9, loc="left")

    for ax in axes:
        ax.grid(True, lw=0.4, color="0.88")
        for s in ("top", "right"):
            ax.spines[s].set_visible(False)
    for k, r in enumerate(results):
        t = np.asarray(r.t, dtype=float)
        idx = _sample_index(len(t), MAX_POINTS // 2)
        clr = np.asarray(r.clearance, dtype=float)
        pos = np.asarray(r.position, dtype=float)
        goals_k = np.array([v.goal.position for v in _scene(r).vehicles])
        err = np.linalg.norm(pos - goals_k[None], axis=2)
        u = np.asarray(r.controls, dtype=float)
        n_c = int(_scene(r).vehicles[0].n_controls)
        for i in range(pos.shape[1]):
            ls = _STYLES[i % len(_STYLES)]
            axes[0].plot(*envelope(t, np.where(np.isfinite(clr[:, i]), clr[:, i], np.nan), idx), color=_color(k),
                         lw=1.2, ls=ls)
            e = np.where(err[:, i] > 0, err[:, i], np.nan)
            axes[1].plot(*envelope(t, e, idx), color=_color(k), lw=1.2, ls=ls)
        with np.errstate(invalid="ignore", all="ignore"):
            lo = np.nanmin(u[:, :, :n_c].reshape(len(t), -1), axis=1)
            hi = np.nanmax(u[:, :, :n_c].reshape(len(t), -1), axis=1)
        if len(idx) < len(t):      # per window: the smallest and the largest command
            with np.errstate(invalid="ignore"):
                lo_e, hi_e = np.fmin.reduceat(lo, idx), np.fmax.reduceat(hi, idx)
            tt = t[idx]
        else:
            tt, lo_e, hi_e = t, lo, hi
        axes[2].fill_between(tt, lo_e, hi_e, color=_color(k), alpha=0.18, lw=0, step="post")
        axes[2].plot(tt, hi_e, color=_color(k), lw=0.9, drawstyle="steps-post")
        axes[2].plot(tt, lo_e, color=_color(k), lw=0.9, drawstyle="steps-post")
    axes[0].axhline(0.0, color="k", lw=0.8)
    axes[1].set_yscale("log")
    v0 = sc.vehicles[0]
    axes[0].set_title("clearance to the nearest obstacle (< 0: contact)", loc="left", fontsize=8, color="0.3")
    axes[1].set_title("position error ‖x − x_goal‖ (log scale)", loc="left", fontsize=8, color="0.3")
    axes[2].set_title(f"{v0.control_name}s: band from the smallest to the largest command", loc="left", fontsize=8,
                      color="0.3")
    axes[0].set_ylabel("clearance [m]")
    axes[1].set_ylabel("position error [m]")
    axes[2].set_ylabel(f"{v0.control_name} [{v0.control_unit}]" if v0.control_unit else v0.control_name)
    axes[2].set_xlabel("time [s]")
    for ax in axes[:-1]:
        ax.tick_params(labelbottom=False)
    t_end = max(float(np.asarray(r.t)[-1]) for r in results)
    axes[0].set_xlim(0.0, t_end if t_end > 0 else 1.0)
    hs = [Line2D([], [], color=_color(k), lw=1.8, label=lab) for k, lab in enumerate(labels)]
    if len(sc.vehicles) > 1:
        hs += [Line2D([], [], color="0.3", lw=1.2, ls=_STYLES[i % len(_STYLES)], label=v.name)
               for i, v in enumerate(sc.vehicles[:len(_STYLES)])]
    fig.legend(handles=hs, loc="lower center", bbox_to_anchor=(0.5, 0.005), ncol=min(len(hs), 4), frameon=False,
               fontsize=8.5, title="variant", title_fontsize=8.5)
    fig.suptitle(f"{sc.name}: {len(results)} variants", x=0.01, ha="left", fontsize=12, fontweight="bold")
    return fig
