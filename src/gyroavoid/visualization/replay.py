"""The interactive replay page ``replay.html``: one self-contained file, plotly.js inline.

Left, a 3-D scene that can be rotated and zoomed (equal axis scales): obstacles as meshes of
their shapes, vehicles drawn from their geometry (:mod:`~gyroavoid.visualization.glyphs`: a
multirotor as hub, arms and rotors, other vehicles as their bodies) with their body axes
(x red, y green, z blue) so the attitude is visible in every frame, a multirotor's
collision sphere behind a legend toggle, each vehicle's whole path (faint) and its trail up
to the current instant, the goals. Axis titles are upright page text (scene annotations)
at the edges nearest the viewer. At load the orthographic view is zoomed so the box of
everything drawn spans ``SCENE_FILL`` of it (``window.replaySceneExtent()`` gives the
largest clip coordinate of the box's corners: ≤ 1 means all in view). Right, the clearance
(with the detection ranges labelled) and the avoidance weight against time, each with a
caption, and a cursor that follows the time slider. The legend sits below the scene, clear
of every plot. Below, a play/pause button and the time slider; its label is the clock.

The run is decimated to at most ``max_frames`` (default 200) animation frames; each frame
updates the vehicles' coordinates, their axes, the trails, the cursors and the opacity of
obstacles that appear later. Coordinates are rounded (0.1 mm static, 1 mm in frames), and
plotly.js and the run are stored gzip-compressed in base64 and inflated by the browser
(DecompressionStream: Chrome/Edge 80+, Firefox 113+, Safari 16.4+): about 2 MB a page
instead of 5–7 MB. Nothing is fetched from the network.

Every trace carries ``meta = {"role": ..., "name": ...}`` with role one of ``obstacle``,
``vehicle`` (with ``kind``: ``multirotor`` or ``body``), ``axes``, ``collision``, ``trail``,
``path``, ``goal``, ``key`` (legend entries), ``clearance``, ``detection``, ``weight``,
``cursor``, so tests and scripts can find them in the page's ``gd.data``. The plot's
element id is ``replay``; it gets the attribute ``data-ready="1"`` once the frames are
loaded and the view framed.
"""
from __future__ import annotations

import html
import json
import math
from pathlib import Path

import numpy as np
from matplotlib.colors import to_hex

from .figure import ACTIVE, AZIM, ELEV, INACTIVE, LATE_OBSTACLE, OBSTACLE, _sample_index, _scene, vehicle_colors
from .figure import _summary as _fig_summary
from .glyphs import AXIS_COLORS, part_rgba, vehicle_glyph
from .meshes import shape_mesh

__all__ = ["save_replay", "replay_html", "MAX_FRAMES"]

MAX_FRAMES = 200
SCENE_DOMAIN_X = (0.0, 0.62)   # paper fractions of the 3-D scene
SCENE_DOMAIN_Y = (0.21, 1.0)
CAMERA_DISTANCE = 2.0          # |eye| in plotly's normalised scene units
SCENE_ZOOM = 1.0               # initial scale of the aspect ratio (in an orthographic view it sets the zoom)
SCENE_FILL = 0.86              # at load the view is zoomed so the scene box spans this fraction of it
_DECIMALS = 4            # coordinates rounded to 0.1 mm
_SERIES_POINTS = 1500    # samples per time-series line, at most


def _r(a, d: int = _DECIMALS) -> list:
    a = np.round(np.asarray(a, dtype=float), d)
    return np.where(np.isfinite(a), a, np.nan).tolist()


def _js(obj) -> str:
    """JSON for inlining in a <script> (NaN → null, no '</' sequences)."""
    text = json.dumps(obj, separators=(",", ":"), allow_nan=True)
    text = text.replace("NaN", "null").replace("Infinity", "null")
    return text.replace("</", "<\\/").replace("<!--", "<\\!--")


def _hex(c) -> str:
    return to_hex(c, keep_alpha=False)


def _mesh_trace(mesh, name, role, color, opacity, **extra) -> dict:
    kw = mesh.plotly_kwargs()
    return {"type": "mesh3d", "name": name, "meta": {"role": role, "name": name},
            "x": _r(kw["x"]), "y": _r(kw["y"]), "z": _r(kw["z"]),
            "i": kw["i"].tolist(), "j": kw["j"].tolist(), "k": kw["k"].tolist(),
            "color": color, "opacity": opacity, "flatshading": True, "showlegend": True,
            "lighting": {"ambient": 0.45, "diffuse": 0.9, "specular": 0.2, "roughness": 0.5,
                         "facenormalsepsilon": 0},
            "lightposition": {"x": -1e5, "y": -1.2e5, "z": 1.6e5}, "hoverinfo": "name", **extra}


_PLOTLY_GZ: str | None = None


def _gz64(text: str) -> str:
    import base64
    import gzip

    return base64.b64encode(gzip.compress(text.encode("utf-8"), compresslevel=9, mtime=0)).decode("ascii")


def _plotly_gz() -> str:
    """plotly.js (the copy the plotly package ships), gzip-compressed and base64-encoded; once per process."""
    global _PLOTLY_GZ
    if _PLOTLY_GZ is None:
        from plotly.offline import get_plotlyjs

        _PLOTLY_GZ = _gz64(get_plotlyjs())
    return _PLOTLY_GZ


_LOADER = """
// The page carries plotly.js and the run gzip-compressed (base64); the browser inflates them
// (DecompressionStream: Chrome/Edge 80+, Firefox 113+, Safari 16.4+). Nothing is fetched.
function inflate(id) {
  var b64 = document.getElementById(id).textContent.trim();
  var bin = atob(b64), bytes = new Uint8Array(bin.length);
  for (var i = 0; i < bin.length; i++) { bytes[i] = bin.charCodeAt(i); }
  var stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream('gzip'));
  return new Response(stream).text();
}
// plotly.js rejects an interrupted animation's promise without a reason (pause, a slider
// step during play); that is not an error of the page
window.addEventListener('unhandledrejection', function (e) {
  if (e.reason === undefined) { e.preventDefault(); } });
var gd = document.getElementById('replay');
function frameOnce() { return new Promise(function (ok) { requestAnimationFrame(function () {
  requestAnimationFrame(ok); }); }); }
function mul(M, v) {              // 4x4 column-major matrix times a 4-vector
  var o = [0, 0, 0, 0];
  for (var i = 0; i < 4; i++) { for (var j = 0; j < 4; j++) { o[i] += M[j * 4 + i] * v[j]; } }
  return o;
}
// The largest |x| and |y| of the scene box's corners in the 3-D view's clip coordinates:
// at most 1 when the whole box (every path, vehicle, obstacle and goal) is in view.
window.replaySceneExtent = function () {
  var sc = gd._fullLayout.scene, s = sc._scene, cp = s.glplot.cameraParams, ds = s.dataScale;
  var r = [sc.xaxis.range, sc.yaxis.range, sc.zaxis.range], m = 0;
  for (var i = 0; i < 8; i++) {
    var p = [r[0][i & 1] * ds[0], r[1][(i >> 1) & 1] * ds[1], r[2][(i >> 2) & 1] * ds[2], 1];
    var c = mul(cp.projection, mul(cp.view, mul(cp.model, p)));
    m = Math.max(m, Math.abs(c[0] / c[3]), Math.abs(c[1] / c[3]));
  }
  return m;
};
// zoom the orthographic view (its scale follows the aspect ratio) so the box fills FILL of it
function frameScene() {
  return frameOnce().then(function () {
    var m = window.replaySceneExtent(), ar = gd.layout.scene.aspectratio, k = FILL / m;
    if (!(k > 0 && isFinite(k)) || Math.abs(k - 1) < 0.01) { return; }
    return Plotly.relayout(gd, {'scene.aspectratio': {x: ar.x * k, y: ar.y * k, z: ar.z * k}}).then(frameOnce);
  });
}
if (typeof DecompressionStream === 'undefined') {
  gd.textContent = 'This replay needs a browser that supports DecompressionStream ' +
    '(Chrome/Edge 80+, Firefox 113+, Safari 16.4+).';
} else {
  inflate('plotly-gz').then(function (lib) {
    var s = document.createElement('script'); s.text = lib; document.head.appendChild(s);
    return inflate('run-gz');
  }).then(function (text) {
    var spec = JSON.parse(text);
    window.replaySpec = spec;
    return Plotly.newPlot(gd, spec.data, spec.layout, {responsive: true, displaylogo: false, scrollZoom: true})
      .then(function () { return Plotly.addFrames(gd, spec.frames); });
  }).then(frameScene).then(frameScene).then(function () { gd.setAttribute('data-ready', '1'); });
}
"""


def replay_html(run, *, max_frames: int = MAX_FRAMES, speed: float = 1.0) -> str:
    """The page as a string (see the module docstring)."""
    spec = _replay_spec(run, max_frames=max_frames, speed=speed)
    title = html.escape(spec["title"])
    payload = _js({"data": spec["data"], "layout": spec["layout"], "frames": spec["frames"]})
    return (
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n"
        f"<title>{title} · gyroavoid replay</title>\n"
        "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
        "<style>html,body{margin:0;padding:0;background:#fff;font-family:sans-serif}"
        "#replay{width:100vw;height:100vh;min-height:520px}</style>\n"
        "</head><body>\n<div id=\"replay\"></div>\n"
        f"<script type=\"application/gzip;base64\" id=\"plotly-gz\">{_plotly_gz()}</script>\n"
        f"<script type=\"application/gzip;base64\" id=\"run-gz\">{_gz64(payload)}</script>\n"
        f"<script type=\"text/javascript\">var FILL = {SCENE_FILL};\n{_LOADER}</script>\n</body></html>\n")


def save_replay(run, path, *, max_frames: int = MAX_FRAMES, speed: float = 1.0) -> Path:
    """Write the replay page of ``run`` to ``path`` (atomically); return the path.

    ``speed`` sets the play button's pace (1 = real time).
    """
    path = Path(path)
    from ..outputs import write_text_atomic

    text = replay_html(run, max_frames=max_frames, speed=speed)
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_text_atomic(path, text)


# ----------------------------------------------------------------------------- the figure


def _nearest(t: np.ndarray, times: np.ndarray) -> np.ndarray:
    k = np.clip(np.searchsorted(t, times), 0, len(t) - 1)
    prev = np.maximum(k - 1, 0)
    return np.where(np.abs(t[prev] - times) <= np.abs(t[k] - times), prev, k)


def _time_label(step: float):
    d = 0 if step >= 1 else min(4, int(math.ceil(-math.log10(max(step, 1e-9)) - 1e-9)))
    return lambda x: f"{x:.{d}f}"


def _replay_spec(run, *, max_frames: int, speed: float) -> dict:
    if not (math.isfinite(speed) and speed > 0):
        raise ValueError(f"speed: must be a number > 0, got {speed!r}")
    sc = _scene(run)
    vehicles = list(sc.vehicles)
    N = len(vehicles)
    t = np.asarray(run.t, dtype=float)
    T = len(t)
    if T == 0:
        raise ValueError("the run has no samples")
    pos = np.asarray(run.position, dtype=float)
    rot = np.asarray(run.rotation, dtype=float)
    clr = np.asarray(run.clearance, dtype=float)
    w = np.nan_to_num(np.asarray(run.avoidance_weight, dtype=float), nan=0.0)
    colors = [_hex(c) for c in vehicle_colors(N)]
    body = [colors[i] if N > 1 else "#3b5b8c" for i in range(N)]

    # large fleets get fewer frames so the page stays a few tens of MB at most
    F = int(max(2, min(max_frames, T, max(60, 6000 // max(N, 1)))))
    times = np.linspace(t[0], t[-1], F) if T > 1 else np.array([t[0]])
    kf = _nearest(t, times)
    label = _time_label((t[-1] - t[0]) / max(F - 1, 1))

    data: list[dict] = []
    radius = max((float(v.shape.bounding_radius) for v in vehicles), default=0.0)
    fin = pos.reshape(-1, 3)
    fin = fin[np.all(np.isfinite(fin), axis=1)]
    bounds = [fin.min(axis=0, keepdims=True) - 1.4 * radius, fin.max(axis=0, keepdims=True) + 1.4 * radius] \
        if len(fin) else []
    bounds.append(np.array([v.goal.position for v in vehicles], dtype=float))

    # obstacles
    late = []
    for j, o in enumerate(sc.obstacles):
        m = shape_mesh(o.shape, o.position, o.attitude, resolution=24 if len(sc.obstacles) <= 20 else 12)
        bounds.append(m.vertices)
        name = o.name or f"obstacle {j + 1}"
        if o.appears_at > 0:
            name += f" (appears at t={o.appears_at:g} s)"
        tr = _mesh_trace(m, name, "obstacle", OBSTACLE if o.appears_at <= 0 else LATE_OBSTACLE,
                         0.5 if o.appears_at <= t[0] else 0.12, legendgroup="obstacles",
                         showlegend=j == 0 or o.appears_at > 0)
        tr["meta"]["appears_at"] = float(o.appears_at)
        if o.appears_at > 0:
            late.append((len(data), float(o.appears_at)))
        else:
            tr["name"] = "obstacles" if j == 0 else name
            tr["hovertext"] = name
        data.append(tr)

    # whole paths (faint), goals
    idx = _sample_index(T, 1500 if N <= 8 else max(150, 1500 * 8 // N))
    for i, v in enumerate(vehicles):
        p = pos[idx, i]
        data.append({"type": "scatter3d", "mode": "lines", "name": f"{v.name} path",
                     "meta": {"role": "path", "name": v.name},
                     "x": _r(p[:, 0], 3), "y": _r(p[:, 1], 3), "z": _r(p[:, 2], 3),
                     "line": {"color": colors[i] if N > 1 else INACTIVE, "width": 2}, "opacity": 0.3,
                     "hoverinfo": "skip", "showlegend": False, "legendgroup": v.name})
    goals = np.array([v.goal.position for v in vehicles])
    data.append({"type": "scatter3d", "mode": "markers", "name": "goal", "meta": {"role": "goal", "name": "goal"},
                 "x": _r(goals[:, 0]), "y": _r(goals[:, 1]), "z": _r(goals[:, 2]),
                 "marker": {"symbol": "diamond", "size": 5, "color": "gold", "line": {"color": "black", "width": 1}},
                 "text": [v.name for v in vehicles], "hoverinfo": "text+x+y+z"})

    if N == 1:
        for key, colr in (("path, avoidance off", INACTIVE), ("path, avoidance on", ACTIVE)):
            data.append({"type": "scatter3d", "mode": "lines", "name": key, "meta": {"role": "key", "name": key},
                         "x": [None], "y": [None], "z": [None], "line": {"color": colr, "width": 6},
                         "hoverinfo": "skip"})

    # trails and vehicles (the animated traces)
    trail_len = F if N <= 4 else 40
    trail_idx, veh_idx = [], []
    local = []
    res = 14 if N <= 8 else 8
    for i, v in enumerate(vehicles):
        trail_idx.append(len(data))
        p0 = pos[kf[:1], i]
        data.append({"type": "scatter3d", "mode": "lines", "name": f"{v.name} trail",
                     "meta": {"role": "trail", "name": v.name}, "x": _r(p0[:, 0]), "y": _r(p0[:, 1]),
                     "z": _r(p0[:, 2]), "line": _trail_line(colors[i], N, w[kf[:1], i]),
                     "hoverinfo": "skip", "showlegend": False, "legendgroup": v.name})
    axes_idx, coll_idx, coll_local = [], [], []
    glyphs = [vehicle_glyph(v, resolution=res) for v in vehicles]
    for i, v in enumerate(vehicles):
        veh_idx.append(len(data))
        g = glyphs[i]
        local.append(g.vertices())
        R0 = _safe_rot(rot[kf[0], i])
        vv, _ = g.place(_safe_pos(pos[kf[0], i]), R0)
        faces = g.triangles()
        fc = [_hex(part_rgba(g.parts[k].role, body[i])) for k in g.part_of_triangle()]
        tr = {"type": "mesh3d", "name": v.name, "meta": {"role": "vehicle", "name": v.name, "kind": g.kind},
              "x": _r(vv[:, 0]), "y": _r(vv[:, 1]), "z": _r(vv[:, 2]),
              "i": faces[:, 0].tolist(), "j": faces[:, 1].tolist(), "k": faces[:, 2].tolist(),
              "facecolor": fc, "opacity": 1.0, "flatshading": True, "legendgroup": v.name,
              "showlegend": N <= 12, "hoverinfo": "name",
              "lighting": {"ambient": 0.5, "diffuse": 0.85, "specular": 0.15, "roughness": 0.6,
                           "facenormalsepsilon": 0},
              "lightposition": {"x": -1e5, "y": -1.2e5, "z": 1.6e5}}
        data.append(tr)
    if N <= 12:
        for i, v in enumerate(vehicles):
            axes_idx.append(len(data))
            data.append(_axes_trace(glyphs[i], _safe_pos(pos[kf[0], i]), _safe_rot(rot[kf[0], i]), v.name,
                                    showlegend=False))
        for a, colr in zip(("x", "y", "z"), AXIS_COLORS):
            key = f"body {a} axis"
            data.append({"type": "scatter3d", "mode": "lines", "name": key, "meta": {"role": "key", "name": key},
                         "x": [None], "y": [None], "z": [None], "line": {"color": colr, "width": 5},
                         "hoverinfo": "skip", "legendgroup": "axes"})
    for i, v in enumerate(vehicles):
        collision = glyphs[i].collision
        if collision is None or N > 12:
            continue
        m = shape_mesh(collision, np.zeros(3), np.eye(3), resolution=12)
        segs = m.wire_segments()
        coll_local.append((i, segs))
        coll_idx.append(len(data))
        data.append({"type": "scatter3d", "mode": "lines", "name": "collision sphere",
                     "meta": {"role": "collision", "name": v.name}, **_segments_xyz(segs + pos[kf[0], i]),
                     "line": {"color": "#7048e8", "width": 1.5}, "opacity": 0.6, "visible": "legendonly",
                     "legendgroup": "collision", "showlegend": len(coll_idx) == 1, "hoverinfo": "skip"})

    # time series: clearance and avoidance weight, with cursors
    sidx = _sample_index(T, _SERIES_POINTS if N <= 8 else max(200, _SERIES_POINTS * 8 // N))
    ts = _r(t[sidx], 4)
    with np.errstate(invalid="ignore"):
        cmin = np.minimum.reduceat(np.where(np.isfinite(clr), clr, np.inf), sidx, axis=0) if T > 1 else clr
    cmin = np.where(np.isfinite(cmin), cmin, np.nan)
    for i, v in enumerate(vehicles):
        data.append({"type": "scatter", "mode": "lines", "name": f"{v.name} clearance",
                     "meta": {"role": "clearance", "name": v.name}, "x": ts, "y": _r(cmin[:, i]),
                     "xaxis": "x", "yaxis": "y", "line": {"color": colors[i] if N > 1 else "#1f3b66", "width": 1.5},
                     "showlegend": False, "hovertemplate": f"{html.escape(v.name)}: %{{y:.3f}} m at t=%{{x:.2f}} s"
                     "<extra></extra>"})
    det = sorted({float(v.detection_range) for v in vehicles})
    gaps = bool((~np.isfinite(clr)).any() and np.isfinite(clr).any())
    finite = cmin[np.isfinite(cmin)]
    c_hi = float(min(finite.max(), 4 * max(det))) if finite.size else 1.0
    c_lo = float(min(finite.min(), 0.0)) if finite.size else 0.0
    c_hi = max(c_hi, 1.1 * max(det))
    pad = 0.06 * (c_hi - c_lo)
    c_range = [c_lo - pad, c_hi + pad]
    for d in det:
        data.append({"type": "scatter", "mode": "lines", "name": "detection range",
                     "meta": {"role": "detection", "name": "detection range"},
                     "x": [float(t[0]), float(t[-1])], "y": [d, d], "xaxis": "x", "yaxis": "y",
                     "line": {"color": "#555", "width": 1, "dash": "dash"}, "hoverinfo": "name", "showlegend": False})
    wmax = np.maximum.reduceat(w, sidx, axis=0) if T > 1 else w
    for i, v in enumerate(vehicles):
        data.append({"type": "scatter", "mode": "lines", "name": f"{v.name} avoidance weight",
                     "meta": {"role": "weight", "name": v.name}, "x": ts, "y": _r(wmax[:, i], 3),
                     "xaxis": "x2", "yaxis": "y2", "line": {"color": colors[i] if N > 1 else ACTIVE, "width": 1.5,
                                                            "shape": "hv"},
                     "showlegend": False, "hoverinfo": "skip"})
    cur1, cur2 = len(data), len(data) + 1
    data.append(_cursor(times[0], c_range, "x", "y"))
    data.append(_cursor(times[0], [-0.05, 1.1], "x2", "y2"))
    mark = len(data)
    data.append({"type": "scatter", "mode": "markers", "name": "clearance now",
                 "meta": {"role": "cursor", "name": "clearance now"},
                 "x": [float(times[0])] * N, "y": _r(np.nan_to_num(clr[kf[0]], nan=np.nan, posinf=np.nan)),
                 "xaxis": "x", "yaxis": "y", "marker": {"color": colors if N > 1 else "#d62728", "size": 7},
                 "showlegend": False, "hoverinfo": "skip"})

    # frames
    frames = []
    animated = trail_idx + veh_idx + axes_idx + coll_idx + [cur1, cur2, mark] + [j for j, _ in late]
    for f, (tf, k) in enumerate(zip(times, kf)):
        upd = []
        lo = max(0, f + 1 - trail_len)
        for i in range(N):
            p = pos[kf[lo:f + 1], i]
            tr = {"x": _r(p[:, 0], 3), "y": _r(p[:, 1], 3), "z": _r(p[:, 2], 3)}
            if N == 1:
                tr["line"] = _trail_line(colors[i], N, w[kf[lo:f + 1], i])
            upd.append(tr)
        for i in range(N):
            vv = local[i] @ _safe_rot(rot[k, i]).T + _safe_pos(pos[k, i])
            upd.append({"x": _r(vv[:, 0], 3), "y": _r(vv[:, 1], 3), "z": _r(vv[:, 2], 3)})
        for j in range(len(axes_idx)):
            _, ax_w = glyphs[j].place(_safe_pos(pos[k, j]), _safe_rot(rot[k, j]))
            upd.append(_segments_xyz(ax_w, 3))
        for i, segs in coll_local:
            upd.append(_segments_xyz(segs + _safe_pos(pos[k, i]), 3))
        upd.append({"x": [float(tf), float(tf)]})
        upd.append({"x": [float(tf), float(tf)]})
        c_now = clr[k]
        upd.append({"x": [float(tf)] * N, "y": _r(np.where(np.isfinite(c_now), c_now, np.nan))})
        for _, appears in late:
            upd.append({"opacity": 0.5 if tf >= appears else 0.12})
        frames.append({"name": f"f{f}", "data": upd, "traces": animated})

    # layout
    ms_per_frame = 1000.0 * (times[-1] - times[0]) / max(F - 1, 1) / speed
    play = {"frame": {"duration": max(ms_per_frame, 20.0), "redraw": True}, "fromcurrent": True,
            "transition": {"duration": 0}, "mode": "immediate"}
    steps = [{"method": "animate", "label": label(tf),
              "args": [[f"f{f}"], {"mode": "immediate", "frame": {"duration": 0, "redraw": True},
                                   "transition": {"duration": 0}}]} for f, tf in enumerate(times)]
    # the scene's box: every path, vehicle, obstacle and goal, with a margin; the camera looks
    # at its centre from (ELEV, AZIM) and is zoomed so the whole box is in view
    box = np.concatenate(bounds)
    box = box[np.all(np.isfinite(box), axis=1)]
    lo, hi = box.min(axis=0), box.max(axis=0)
    span = np.maximum(hi - lo, 1e-3)
    span = np.maximum(span, 0.25 * span.max())
    c = 0.5 * (lo + hi)
    lo, hi = c - 0.53 * span, c + 0.53 * span
    ratio = span / span.max()
    el, az = math.radians(ELEV), math.radians(AZIM)
    direction = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    eye = CAMERA_DISTANCE * direction
    title = sc.name
    summary = _summary(run)
    axis3 = {"showbackground": True, "backgroundcolor": "#f6f6f6", "gridcolor": "#dcdcdc", "zeroline": False,
             "title": {"text": ""}, "tickfont": {"size": 10}}
    names = ("x", "y", "z")
    scene_axes = {f"{a}axis": {**axis3, "range": [float(lo[k]), float(hi[k])]} for k, a in enumerate(names)}
    # axis titles as scene annotations (drawn as page text, upright, at the middle of the
    # axis edge nearest the viewer), not WebGL labels (whose orientation follows the view)
    ann3 = []
    near = np.where(direction < 0, lo, hi)          # the box faces towards the viewer
    spots = {"x": ((c[0], near[1], lo[2]), 0, -34), "y": ((near[0], c[1], lo[2]), 26, -30),
             "z": ((lo[0] if -direction[1] > 0 else hi[0], lo[1] if direction[0] > 0 else hi[1], c[2]), -34, 0)}
    for a in names:
        (x, y, z), dx, dy = spots[a]
        ann3.append({"x": float(x), "y": float(y), "z": float(z), "text": f"{a} [m]", "showarrow": False,
                     "font": {"size": 13, "color": "#333"}, "xshift": dx, "yshift": dy, "xanchor": "center",
                     "yanchor": "middle", "name": f"{a}-title"})
    layout = {
        "title": {"text": f"<b>{html.escape(title)}</b>" + (f"<br><sup>{html.escape(summary)}</sup>" if summary
                                                              else ""), "x": 0.01, "xanchor": "left"},
        "margin": {"l": 10, "r": 20, "t": 70, "b": 10},
        "paper_bgcolor": "white", "plot_bgcolor": "white",
        "legend": {"x": 0.0, "y": SCENE_DOMAIN_Y[0] - 0.01, "xanchor": "left", "yanchor": "top", "orientation": "h",
                   "bgcolor": "rgba(255,255,255,0)", "font": {"size": 10.5}, "itemsizing": "constant",
                   "tracegroupgap": 2},
        "scene": {"domain": {"x": list(SCENE_DOMAIN_X), "y": list(SCENE_DOMAIN_Y)}, "aspectmode": "manual",
                  "aspectratio": {a: float(SCENE_ZOOM * ratio[k]) for k, a in enumerate(names)}, **scene_axes,
                  "annotations": ann3,
                  "camera": {"eye": {"x": float(eye[0]), "y": float(eye[1]), "z": float(eye[2])},
                             "center": {"x": 0.0, "y": 0.0, "z": 0.0}, "up": {"x": 0, "y": 0, "z": 1},
                             "projection": {"type": "orthographic"}}},
        "xaxis": {"domain": [0.72, 0.99], "anchor": "y", "range": [float(t[0]), float(t[-1])],
                  "showticklabels": False, "gridcolor": "#e6e6e6"},
        "yaxis": {"domain": [0.62, 0.95], "anchor": "x", "title": {"text": "clearance [m]"}, "range": c_range,
                  "gridcolor": "#e6e6e6", "zeroline": True, "zerolinecolor": "#222", "automargin": True},
        "xaxis2": {"domain": [0.72, 0.99], "anchor": "y2", "range": [float(t[0]), float(t[-1])],
                   "title": {"text": "time [s]"}, "gridcolor": "#e6e6e6", "matches": "x", "automargin": True},
        "yaxis2": {"domain": [0.40, 0.58], "anchor": "x2", "title": {"text": "avoidance<br>weight"},
                   "range": [-0.05, 1.1], "gridcolor": "#e6e6e6", "automargin": True},
        "annotations": [
            {"xref": "paper", "yref": "paper", "x": 0.72, "y": 0.955, "xanchor": "left", "yanchor": "bottom",
             "text": "distance to the nearest " + ("obstacle or vehicle" if N > 1 else "obstacle")
                     + (" (dashed: detection range;<br>no line: nothing within range)" if gaps
                        else " (dashed: detection range)"),
             "showarrow": False, "font": {"size": 11, "color": "#555"},
             "name": "clearance-caption"},
            {"xref": "paper", "yref": "paper", "x": 0.72, "y": 0.585, "xanchor": "left", "yanchor": "bottom",
             "text": "weight of the gyroscopic term (0 off, 1 fully on)", "showarrow": False,
             "font": {"size": 11, "color": "#555"}, "name": "weight-caption"},
            *[{"xref": "x", "yref": "y", "x": float(t[-1]), "y": d, "xanchor": "right", "yanchor": "bottom",
               "text": f"detection range {d:g} m", "showarrow": False, "font": {"size": 10, "color": "#555"},
               "name": "detection-label"} for d in det],
        ],
        "updatemenus": [{"type": "buttons", "direction": "left", "showactive": False, "x": 0.0, "y": 0.02,
                         "xanchor": "left", "yanchor": "bottom", "pad": {"r": 8, "t": 0},
                         "buttons": [{"label": "▶ play", "method": "animate", "args": [None, play]},
                                     {"label": "❚❚ pause", "method": "animate",
                                      "args": [[None], {"mode": "immediate", "frame": {"duration": 0, "redraw": False},
                                                        "transition": {"duration": 0}}]}]}],
        "sliders": [{"active": 0, "steps": steps, "x": 0.14, "len": 0.85, "y": 0.02, "yanchor": "bottom",
                     "pad": {"t": 0, "b": 0}, "transition": {"duration": 0}, "ticklen": 0, "minorticklen": 0,
                     "font": {"size": 1, "color": "rgba(0,0,0,0)"},
                     "currentvalue": {"prefix": "t = ", "suffix": " s", "visible": True, "xanchor": "left",
                                      "font": {"size": 14, "color": "#222"}}}],
    }
    return {"title": title, "data": data, "layout": layout, "frames": frames}


def _trail_line(color, N, weight) -> dict:
    """A fleet's trails in the vehicles' colours; a single vehicle's blue, orange where avoiding."""
    if N > 1:
        return {"color": color, "width": 5}
    return {"color": (np.asarray(weight) > 0).astype(int).tolist(), "cmin": 0, "cmax": 1, "width": 6,
            "colorscale": [[0.0, INACTIVE], [0.5, INACTIVE], [0.5, ACTIVE], [1.0, ACTIVE]]}


def _cursor(t0, yrange, xa, ya) -> dict:
    return {"type": "scatter", "mode": "lines", "name": "now", "meta": {"role": "cursor", "name": "now"},
            "x": [float(t0), float(t0)], "y": [float(yrange[0]), float(yrange[1])], "xaxis": xa, "yaxis": ya,
            "line": {"color": "#d62728", "width": 1.5}, "hoverinfo": "skip", "showlegend": False}


def _safe_pos(p) -> np.ndarray:
    p = np.asarray(p, dtype=float)
    return p if np.all(np.isfinite(p)) else np.zeros(3)


def _segments_xyz(segs, d: int = _DECIMALS) -> dict:
    """x, y, z lists of (S, 2, 3) segments, separated by gaps (None)."""
    segs = np.asarray(segs, dtype=float)
    pts = np.concatenate([segs, np.full((len(segs), 1, 3), np.nan)], axis=1).reshape(-1, 3)
    return {"x": _r(pts[:, 0], d), "y": _r(pts[:, 1], d), "z": _r(pts[:, 2], d)}


def _axes_trace(glyph, position, rotation, name, showlegend) -> dict:
    """The body axes of one vehicle (x red, y green, z blue) as one line trace."""
    _, ax_w = glyph.place(position, rotation)
    tr = {"type": "scatter3d", "mode": "lines", "name": "body axes x / y / z",
          "meta": {"role": "axes", "name": name}, **_segments_xyz(ax_w),
          "line": {"color": [0, 0, 0, 1, 1, 1, 2, 2, 2], "cmin": 0, "cmax": 2, "width": 5,
                   "colorscale": [[0.0, AXIS_COLORS[0]], [0.33, AXIS_COLORS[0]], [0.34, AXIS_COLORS[1]],
                                  [0.66, AXIS_COLORS[1]], [0.67, AXIS_COLORS[2]], [1.0, AXIS_COLORS[2]]]},
          "legendgroup": "axes", "showlegend": showlegend, "hoverinfo": "skip"}
    return tr


def _safe_rot(R) -> np.ndarray:
    R = np.asarray(R, dtype=float)
    return R if np.all(np.isfinite(R)) else np.eye(3)


def _summary(run) -> str:
    return _fig_summary(run).replace("  ·  ", " · ")
