"""``report.html``: one self-contained page for a campaign database (no network, no script
from elsewhere; the plots are inline SVG).

Sections: the summary table per (model, method); success and collision rates per scene kind
with run counts and 95 % Wilson intervals, as a table and a plot; the distributions of the
minimum clearance and of the time to goal per method; every run, with the command that
simulates it again and writes its figure and replay page (``gyroavoid report DB --rerun HASH
--out DIR/runs/HASH``) and the link to that replay page.

Every value that comes from the database is HTML-escaped. Each plot is an ``<svg>`` whose
axes backgrounds have ids ``<plot>-axes-<k>`` and whose legend has id ``<plot>-legend``,
so a browser test can check titles and overlaps from the page itself.
"""
from __future__ import annotations

import html
import io
import math
import re
import shlex
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .runner import STATUSES
from .statistics import _f, summarize, wilson_interval

if TYPE_CHECKING:
    from matplotlib.typing import RcKeyType

__all__ = ["write_html", "report_html", "MAX_RUN_ROWS", "PLOTS"]

MAX_RUN_ROWS = 20_000       # runs listed in the page at most (the CSV has them all)
PLOTS = ("success-by-kind", "clearance", "time-to-goal")
_METHOD_COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf", "#7f7f7f"]
_RC: dict[RcKeyType, Any] = {"font.size": 9, "axes.titlesize": 10, "axes.labelsize": 9, "legend.fontsize": 8.5,
                             "svg.fonttype": "none", "svg.hashsalt": "gyroavoid"}

_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",sans-serif;margin:24px auto;max-width:1180px;color:#222;
padding:0 16px}
h1{font-size:22px;margin-bottom:4px} h2{font-size:17px;margin-top:28px;border-bottom:1px solid #ddd}
p.note{color:#555;font-size:13px;max-width:900px}
table{border-collapse:collapse;font-size:12.5px;margin:8px 0}
th,td{border:1px solid #ddd;padding:3px 7px;text-align:right;white-space:nowrap}
th{background:#f3f3f3} td.t{text-align:left}
tr.collision td{background:#fdecec} tr.error td{background:#fff4d6}
code{font-size:11.5px;background:#f5f5f5;padding:1px 3px}
figure{margin:10px 0} figcaption{font-size:12.5px;color:#555;max-width:900px}
#filter{font-size:13px;padding:3px 6px;width:340px}
div.wide{overflow-x:auto;max-width:100%}
td.cmd{white-space:normal;word-break:break-all;text-align:left;min-width:360px;max-width:520px}
figure svg{max-width:100%;height:auto}
"""


def _e(x) -> str:
    return html.escape("" if x is None else str(x), quote=True)


def _svg(fig, name: str) -> str:
    buf = io.StringIO()
    fig.savefig(buf, format="svg", metadata={"Date": None}, bbox_inches="tight", pad_inches=0.08)
    text = buf.getvalue()
    text = text[text.index("<svg"):]
    return text.replace("<svg ", f'<svg id="{name}-plot" role="img" ', 1)


def _new_figure(width_in: float, height_in: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in))
    FigureCanvasAgg(fig)
    return fig


def _methods(rows) -> list[str]:
    return sorted({str(r["method"]) for r in rows})


def _color(methods, m) -> str:
    return _METHOD_COLORS[methods.index(m) % len(_METHOD_COLORS)]


def _legend_below(fig, axes, methods, name):
    from matplotlib.lines import Line2D

    hs = [Line2D([], [], color=_color(methods, m), marker="o", lw=1.5, label=m) for m in methods]
    leg = fig.legend(handles=hs, loc="lower center", bbox_to_anchor=(0.5, 0.0), ncol=min(len(hs), 6),
                     frameon=False, title="method", title_fontsize=8.5)
    leg.set_gid(f"{name}-legend")
    for k, ax in enumerate(axes):
        ax.patch.set_gid(f"{name}-axes-{k}")


def _plot_success(rows) -> str:
    """Success rate per scene kind and method, 95 % Wilson intervals, run counts on the points."""
    import matplotlib as mpl

    models = sorted({r["model"] for r in rows})
    methods = _methods(rows)
    with mpl.rc_context(_RC):
        fig = _new_figure(max(5.0, 4.2 * len(models)), 3.9)
        gs = fig.add_gridspec(1, len(models), left=0.09, right=0.98, top=0.88, bottom=0.36, wspace=0.25)
        axes = []
        for j, model in enumerate(models):
            ax = fig.add_subplot(gs[0, j])
            axes.append(ax)
            rs = [r for r in rows if r["model"] == model]
            kinds = sorted({r["scene_kind"] for r in rs})
            width = 0.8 / max(len(methods), 1)
            for a, m in enumerate(methods):
                for b, kind in enumerate(kinds):
                    sel = [r for r in rs if r["method"] == m and r["scene_kind"] == kind]
                    if not sel:
                        continue
                    n, k = len(sel), sum(r["status"] == "success" for r in sel)
                    lo, hi = wilson_interval(k, n)
                    x = b - 0.4 + width * (a + 0.5)
                    ax.errorbar([x], [k / n], yerr=[[max(k / n - lo, 0.0)], [max(hi - k / n, 0.0)]], fmt="o", ms=4,
                                color=_color(methods, m), capsize=2, lw=1.2)
                    ax.text(x, min(hi + 0.03, 1.07), f"{n}", ha="center", va="bottom", fontsize=6.5, color="0.35")
            ax.set_xticks(range(len(kinds)))
            ax.set_xticklabels(kinds, rotation=25, ha="right")
            ax.set_xlim(-0.6, len(kinds) - 0.4)
            ax.set_ylim(-0.03, 1.15)
            ax.set_yticks([0, 0.25, 0.5, 0.75, 1.0])
            ax.set_title(f"{model}: success rate per scene kind")
            ax.set_xlabel("scene kind")
            ax.set_ylabel("success rate (95 % CI)")
            ax.grid(axis="y", alpha=0.3)
        _legend_below(fig, axes, methods, "success-by-kind")
        return _svg(fig, "success-by-kind")


def _plot_distribution(rows, key: str, name: str, xlabel: str, title: str, only_success: bool) -> str:
    """Empirical CDF of ``key`` per method (one panel per model), with run counts in the legend."""
    import matplotlib as mpl

    models = sorted({r["model"] for r in rows})
    methods = _methods(rows)
    with mpl.rc_context(_RC):
        fig = _new_figure(max(5.0, 4.2 * len(models)), 3.6)
        gs = fig.add_gridspec(1, len(models), left=0.09, right=0.98, top=0.88, bottom=0.30, wspace=0.25)
        axes = []
        for j, model in enumerate(models):
            ax = fig.add_subplot(gs[0, j])
            axes.append(ax)
            for m in methods:
                vals = [r[key] for r in rows if r["model"] == model and r["method"] == m and r.get(key) is not None
                        and (not only_success or r["status"] == "success") and r["status"] != "error"]
                ordered = np.sort([v for v in vals if math.isfinite(v)])
                if not len(ordered):
                    continue
                y = np.arange(1, len(ordered) + 1) / len(ordered)
                ax.step(np.concatenate([[ordered[0]], ordered]), np.concatenate([[0.0], y]), where="post",
                        color=_color(methods, m), lw=1.4)
                ax.plot([np.median(ordered)], [0.5], "o", ms=3.5, color=_color(methods, m))
            if key == "min_clearance_m":
                ax.axvline(0.0, color="k", lw=0.8)
            ax.set_ylim(0, 1.02)
            ax.set_title(f"{model}: {title}")
            ax.set_xlabel(xlabel)
            ax.set_ylabel("fraction of runs ≤ x")
            ax.grid(alpha=0.3)
        _legend_below(fig, axes, methods, name)
        return _svg(fig, name)


def _counts(rows, keys):
    out = {}
    for r in rows:
        out.setdefault(tuple(r[k] for k in keys), []).append(r)
    return dict(sorted(out.items(), key=lambda kv: tuple(str(x) for x in kv[0])))


def _rate_ci(rs, status) -> str:
    n, k = len(rs), sum(r["status"] == status for r in rs)
    lo, hi = wilson_interval(k, n)
    return f"{100 * k / n:.1f} % <small>[{100 * lo:.1f}, {100 * hi:.1f}]</small>"


def _short(h: str) -> str:
    return str(h)[:12]


def report_html(rows: list[dict], db_path, out_dir) -> str:
    """The page as a string. ``db_path`` and ``out_dir`` (the report's folder) go into the
    re-run commands as given."""
    db = str(db_path)
    out = Path(out_dir)
    title = f"Campaign report: {Path(db).name}"
    parts = [f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{_e(title)}</title>"
             f"<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\"><style>{_CSS}</style>"
             "</head><body>", f"<h1>{_e(title)}</h1>"]
    campaigns = sorted({str(r.get("campaign")) for r in rows})
    versions = sorted({str(r.get("version")) for r in rows})
    parts.append(f"<p class=\"note\">{len(rows)} runs · campaign(s) {_e(', '.join(campaigns))} · gyroavoid "
                 f"{_e(', '.join(versions))} · database <code>{_e(db)}</code>. Success: no collision and the goal "
                 "reached within the duration; stuck: neither, and at rest over the end of the run; timeout: still "
                 "moving. Intervals are 95 % Wilson score intervals.</p>")
    if not rows:
        parts.append("<p>(no runs in the database)</p></body></html>\n")
        return "".join(parts)

    # summary per model and method
    head = ["model", "method", "runs", "success", "collision", "stuck", "timeout", "error",
            "time to goal median [s]", "p95 [s]", "clearance min [m]", "p5 [m]", "median [m]",
            "effort median [N s]", "net force impulse median [N s]", "CBF infeasible"]
    parts.append("<h2 id=\"summary\">Summary per method</h2><div class=\"wide\"><table id=\"summary-table\"><tr>"
                 + "".join(f"<th>{_e(h)}</th>" for h in head) + "</tr>")
    by = _counts(rows, ("model", "method"))
    for s in summarize(rows):
        rs = by[(s["model"], s["method"])]
        cells = [f"<td class=t>{_e(s['model'])}</td>", f"<td class=t>{_e(s['method'])}</td>", f"<td>{s['runs']}</td>"]
        cells += [f"<td>{_rate_ci(rs, st)}</td>" for st in STATUSES]
        cells += [f"<td>{_f(s[k], '.1f' if 'time' in k else '.3f')}</td>" for k in
                  ("time_to_goal_median_s", "time_to_goal_p95_s", "min_clearance_min_m", "min_clearance_p5_m",
                   "min_clearance_median_m")]
        cells += [f"<td>{_f(s['control_effort_median'], '.3g')}</td>", f"<td>{_f(s['net_force_impulse_median'], '.3g')}</td>",
                  "<td>" + ("n/a" if s["cbf_infeasible_mean"] is None else f"{100 * s['cbf_infeasible_mean']:.1f} %") + "</td>"]
        parts.append("<tr>" + "".join(cells) + "</tr>")
    parts.append("</table></div>")

    # per scene kind
    parts.append("<h2 id=\"kinds\">Per scene kind</h2><div class=\"wide\"><table id=\"kind-table\"><tr>"
                 + "".join(f"<th>{h}</th>" for h in ("model", "scene kind", "method", "runs", "success",
                                                       "collision", "stuck", "timeout", "error")) + "</tr>")
    for (model, kind, method), rs in _counts(rows, ("model", "scene_kind", "method")).items():
        parts.append(f"<tr><td class=t>{_e(model)}</td><td class=t>{_e(kind)}</td><td class=t>{_e(method)}</td>"
                     f"<td>{len(rs)}</td>" + "".join(f"<td>{_rate_ci(rs, st)}</td>" for st in STATUSES) + "</tr>")
    parts.append("</table></div>")
    parts.append("<figure>" + _plot_success(rows) + "<figcaption>Success rate of each method in each scene kind, "
                 "with its 95 % interval; the number above each point is the number of runs.</figcaption></figure>")

    parts.append("<h2 id=\"distributions\">Distributions</h2>")
    parts.append("<figure>" + _plot_distribution(rows, "min_clearance_m", "clearance", "minimum clearance over the run "
                 "[m]", "minimum clearance", only_success=False)
                 + "<figcaption>Empirical distribution of each run's minimum clearance (runs that did not fail "
                 "with an error); left of the black line: contact. Dots: medians.</figcaption></figure>")
    parts.append("<figure>" + _plot_distribution(rows, "time_to_goal_s", "time-to-goal", "time to goal [s]",
                                                 "time to goal (successful runs)", only_success=True)
                 + "<figcaption>Empirical distribution of the time to goal of the successful runs. "
                 "Dots: medians.</figcaption></figure>")

    # every run, with its drill-down command
    rerun_cmd = f"gyroavoid report {shlex.quote(db)} --rerun HASH --out " + shlex.quote(str(out / "runs")) + "/HASH"
    parts.append("<h2 id=\"runs\">Runs</h2><p class=\"note\">Each run can be simulated again from the database and "
                 "drawn (figure.png, replay.html): run the command in its row; the link then opens its replay page. "
                 "Type to filter the rows (status, kind, method, seed, hash).</p>"
                 f"<p class=\"note\">The command of a run (also in its row's tooltip): "
                 f"<code>{_e(rerun_cmd)}</code></p>"
                 "<input id=\"filter\" placeholder=\"filter, e.g. collision\" oninput=\"filterRuns(this.value)\">")
    parts.append("<div class=\"wide\"><table id=\"runs-table\"><tr>" + "".join(f"<th>{h}</th>" for h in (
        "run", "model", "method", "scene kind", "seed", "label", "status", "min clearance [m]", "time to goal [s]",
        "re-render")) + "</tr>")
    order = {s: k for k, s in enumerate(("collision", "error", "stuck", "timeout", "success"))}
    listed = sorted(rows, key=lambda r: (order.get(r["status"], 9), str(r["model"]), str(r["method"]),
                                         str(r["scene_kind"]), r["seed"] if r["seed"] is not None else 0))
    for r in listed[:MAX_RUN_ROWS]:
        h = _short(r["hash"])
        target = out / "runs" / h
        cmd = f"gyroavoid report {shlex.quote(db)} --rerun {h} --out {shlex.quote(str(target))}"
        parts.append(
            f"<tr class=\"{_e(r['status'])}\"><td class=t><code>{_e(h)}</code></td><td class=t>{_e(r['model'])}</td>"
            f"<td class=t>{_e(r['method'])}</td><td class=t>{_e(r['scene_kind'])}</td><td>{_e(r['seed'])}</td>"
            f"<td class=t>{_e(r.get('label') or '')}</td><td class=t>{_e(r['status'])}</td>"
            f"<td>{_f(r.get('min_clearance_m'), '.3f')}</td><td>{_f(r.get('time_to_goal_s'), '.1f')}</td>"
            f"<td class=t title=\"{_e(cmd)}\" data-cmd=\"{_e(cmd)}\"><code>--rerun {_e(h)}</code> → "
            f"<a href=\"runs/{_e(h)}/replay.html\">replay</a></td></tr>")
    parts.append("</table></div>")
    if len(listed) > MAX_RUN_ROWS:
        parts.append(f"<p class=\"note\">{len(listed) - MAX_RUN_ROWS} more runs in runs.csv.</p>")
    parts.append("<script>function filterRuns(q){q=q.toLowerCase();var rows=document.querySelectorAll("
                 "'#runs-table tr');for(var i=1;i<rows.length;i++){rows[i].style.display="
                 "rows[i].textContent.toLowerCase().indexOf(q)<0?'none':'';}}</script>")
    parts.append("</body></html>\n")
    return "".join(parts)


def write_html(rows: list[dict], path, db_path, final_dir=None) -> Path:
    """Write ``report.html`` (atomically) beside the other report files; return its path.
    ``final_dir``: the folder the report will be read from, when ``path`` is written into a
    staging folder that is moved there afterwards (the CLI's outputs): the page's re-run
    commands name it (default: ``path``'s folder)."""
    path = Path(path)
    from ..outputs import write_text_atomic

    return write_text_atomic(path, report_html(rows, db_path, path.parent if final_dir is None else final_dir))


def find_row(rows: list[dict], prefix: str) -> dict:
    """The row whose hash starts with ``prefix`` (at least 6 hex digits); ValueError otherwise."""
    p = str(prefix).strip().lower()
    if not re.fullmatch(r"[0-9a-f]{6,64}", p):
        raise ValueError(f"--rerun: expected 6 to 64 hex digits of a run's hash, got {prefix!r}")
    hits = [r for r in rows if str(r["hash"]).startswith(p)]
    if not hits:
        raise ValueError(f"--rerun: no run with a hash starting with {p}")
    if len(hits) > 1:
        raise ValueError(f"--rerun: {len(hits)} runs have a hash starting with {p}; give more digits")
    return hits[0]
