"""Campaign reports: comparison tables per vehicle model and method, plots, CSV export.

``gyroavoid report DB --out DIR`` writes

- ``DIR/summary.md``: per (model, method): runs, success / collision / stuck / timeout /
  error rates, median and 95th-percentile time to goal (successful runs), minimum clearance
  (min, 5th percentile, median over runs that did not fail), median control effort
  (thrust impulse, N s: for a multirotor nearly its weight × time, the same for every method),
  median net force impulse ∫ m‖ẍ‖ dt (N s: what tells methods apart; absent for runs stored
  before it existed), mean CBF infeasible fraction (when recorded); then the same rates
  per scene kind;
- when the runs have grid axes (spec.RunSpec.axes: vehicle tables, controller overrides,
  generator parameters given as ``{ grid = [...] }``): one more table per (label, axis values,
  method) — collision, success, stuck, timeout and error rates, clearance, mean saturated
  fraction, largest peak wrench error, median detection range and start speed as run — in
  ``summary.md`` and
  ``DIR/summary_axes.csv`` (:func:`axes_summary`; every axis of any row is a column, a row
  that does not vary it shows its fixed value, "–" where it has none);
- the median time to goal and path length over the scenes that every method (with its grid
  axes) solves, the fair speed comparison; ``--with OTHER_DB`` adds another database's methods
  to this table only (a study of one method against a campaign's baselines);
- ``DIR/summary.csv``: the first table; ``DIR/runs.csv``: every row of the database;
- ``DIR/success_vs_density.png``: success rate against obstacle volume fraction, one panel
  per (model, scene kind) with its own density-quantile bins, per method side by side with
  95 % Wilson intervals and run counts;
- ``DIR/clearance_hist.png``: histograms of the minimum clearance per method and model;
- ``DIR/report.html``: one self-contained page with all of it and every run
  (:mod:`gyroavoid.campaign.report_html`).

Every text cell is escaped: Markdown (``|``, ``<``, ``>``, ``&``, line breaks) by
:func:`md_escape`, CSV cells that a spreadsheet would evaluate (``= + - @ | %`` first) get a
leading apostrophe (:func:`csv_safe`), HTML by ``html.escape``.
"""
from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path

import numpy as np

from .runner import STATUSES
from .statistics import GROUP_ORDER as _GROUP_ORDER
from .statistics import _f, common_scenes, flat_config, summarize, wilson_interval
from .storage import COLUMNS, read_rows

__all__ = ["summarize", "summary_markdown", "axes_summary", "axes_markdown", "common_markdown", "flat_config",
           "write_report",
           "md_escape", "csv_safe", "wilson_interval"]


def md_escape(text) -> str:
    """A value for a Markdown table cell: one line, ``|`` and ``\\`` escaped, ``<``, ``>``, ``&``
    as HTML entities (so a label can neither split a cell nor inject markup)."""
    t = " ".join(str(text).split())
    t = t.replace("\\", "\\\\").replace("|", "\\|")
    return t.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


_FORMULA_START = ("=", "+", "-", "@", "\t", "\r", "\n", "|", "%")


def csv_safe(value):
    """A CSV cell that a spreadsheet will not evaluate: text starting with ``= + - @ | %`` or a
    control character gets a leading apostrophe (OWASP's CSV-injection rule). Numbers are kept."""
    if isinstance(value, str) and value.startswith(_FORMULA_START):
        try:
            float(value)          # "-0.5" read back from the database as text stays a number
            return value
        except ValueError:
            return "'" + value
    return value


def _axis_names(rows) -> list[str]:
    names = set()
    for r in rows:
        names.update(json.loads(r.get("axes") or "{}"))
    if any(r.get("label") for r in rows):
        names.add("label")

    def order(n):
        g = n.split(".")[0]
        return (_GROUP_ORDER.index(g) if g in _GROUP_ORDER else len(_GROUP_ORDER), n)
    return sorted(names, key=order)


def axes_summary(rows: list[dict]) -> list[dict]:
    """Statistics per (grid axes of the campaign, method): :func:`summarize` grouped by every
    axis any row has (and the label), then the method. Empty when no row has axes."""
    names = _axis_names(rows)
    if not names:
        return []
    return summarize(rows, tuple(names) + ("method",))


def _cell(v):
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_cell(x) for x in v) + "]"
    if isinstance(v, float):
        return f"{v:g}"
    return md_escape(v)


def axes_markdown(rows: list[dict]) -> str:
    """The table of :func:`axes_summary` ("" when the runs have no grid axes)."""
    stats = axes_summary(rows)
    if not stats:
        return ""
    names = _axis_names(rows)
    head = names + ["method", "runs", "collision", "success", "stuck", "timeout", "error", "clearance min [m]",
                    "p5 [m]", "saturated (mean)", "peak wrench error (max)", "detection range median [m]",
                    "start speed median [m/s]"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for s in stats:
        cells = [_cell(s[n]) for n in names] + [md_escape(s["method"]), str(s["runs"])]
        cells += [_f(s[f"{st}_rate"], pct=True) for st in ("collision", "success", "stuck", "timeout", "error")]
        cells += [_f(s["min_clearance_min_m"], ".3f"), _f(s["min_clearance_p5_m"], ".3f"),
                  _f(s["saturated_fraction_mean"], pct=True), _f(s["peak_wrench_error_max"], ".2g"),
                  _f(s["detection_range_median_m"], ".3g"),
                  _f(s["start_speed_median_m_s"], ".3g")]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def common_markdown(rows: list[dict], extra=()) -> str:
    """The table of :func:`~gyroavoid.campaign.statistics.common_scenes` ("" when no model has
    two competitors; one line saying why when the runs cannot be compared scene by scene)."""
    try:
        stats = common_scenes(rows, extra)
    except ValueError as err:
        return f"(scenes every method solves: not computed: {md_escape(err)})"
    if not stats:
        return ""
    lines = ["| model | method | solved | scenes every method solves | time to goal median there [s] | "
             "path length median there [m] |", "|" + "---|" * 6]
    for s in stats:
        lines.append(f"| {md_escape(s['model'])} | {md_escape(s['competitor'])} | {s['solved']} | {s['common']} | "
                     f"{_f(s['time_to_goal_median_s'], '.2f')} | {_f(s['path_length_median_m'], '.2f')} |")
    return "\n".join(lines)


def summary_markdown(rows: list[dict], extra=()) -> str:
    """The report's tables: per (model, method), per scene kind, per grid axes, and over the
    scenes every method solves (with the competitors of ``extra``, see :func:`common_markdown`)."""
    lines = ["| model | method | runs | success | collision | stuck | timeout | error | time to goal median [s] | "
             "p95 [s] | clearance min [m] | p5 [m] | median [m] | effort median [N s] | "
             "net force impulse median [N s] | CBF infeasible |",
             "|" + "---|" * 16]
    for s in summarize(rows):
        lines.append(f"| {md_escape(s['model'])} | {md_escape(s['method'])} | {s['runs']} | "
                     f"{_f(s['success_rate'], pct=True)} | "
                     f"{_f(s['collision_rate'], pct=True)} | {_f(s['stuck_rate'], pct=True)} | "
                     f"{_f(s['timeout_rate'], pct=True)} | {_f(s['error_rate'], pct=True)} | "
                     f"{_f(s['time_to_goal_median_s'], '.1f')} | {_f(s['time_to_goal_p95_s'], '.1f')} | "
                     f"{_f(s['min_clearance_min_m'], '.3f')} | {_f(s['min_clearance_p5_m'], '.3f')} | "
                     f"{_f(s['min_clearance_median_m'], '.3f')} | {_f(s['control_effort_median'], '.3g')} | "
                     f"{_f(s['net_force_impulse_median'], '.3g')} | "
                     f"{_f(s['cbf_infeasible_mean'], pct=True)} |")
    lines += ["", "| model | scene | method | runs | success | collision | stuck | timeout | error |",
              "|" + "---|" * 9]
    for s in summarize(rows, ("model", "scene_kind", "method")):
        lines.append(f"| {md_escape(s['model'])} | {md_escape(s['scene_kind'])} | {md_escape(s['method'])} | {s['runs']} | "
                     + " | ".join(_f(s[f"{st}_rate"], pct=True) for st in STATUSES) + " |")
    axes = axes_markdown(rows)
    if axes:
        lines += ["", axes]
    common = common_markdown(rows, extra)
    if common:
        lines += ["", common]
    return "\n".join(lines)


def _write_csv(path: Path, rows: list[dict], fields) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(fields), extrasaction="ignore")
        w.writerow({k: csv_safe(k) for k in fields})
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else csv_safe(r.get(k))) for k in fields})
    os.replace(tmp, path)


def _plots(rows: list[dict], out: Path) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    models = sorted({r["model"] for r in rows})
    written = []
    # one panel per (model, scene kind): each kind has its own density range; per method the
    # success rate in density-quantile bins with its 95 % Wilson interval, points side by side
    # (never on top of each other) and the run count of each point
    methods = sorted({r["method"] for r in rows})
    cells = [(m, k) for m in models for k in sorted({r["scene_kind"] for r in rows if r["model"] == m})]
    ncol = min(len(cells), 3)
    nrow = int(math.ceil(len(cells) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.6 * ncol, 3.3 * nrow + 0.6), squeeze=False)
    for ax in axes.flat[len(cells):]:
        ax.set_visible(False)
    for ax, (model, kind) in zip(axes.flat, cells):
        rs = [r for r in rows if r["model"] == model and r["scene_kind"] == kind and r["status"] != "error"
              and r["density"] is not None]
        dens = np.array([r["density"] for r in rs])
        n_bins = 4 if len(rs) >= 40 * max(len(methods), 1) else 2 if len(rs) >= 8 * max(len(methods), 1) else 1
        edges = np.unique(np.quantile(dens, np.linspace(0, 1, n_bins + 1))) if dens.size else np.array([0.0, 1.0])
        if edges.size < 2:
            edges = np.array([edges[0], edges[0] + 1e-9])
        for a, method in enumerate(methods):
            d = np.array([r["density"] for r in rs if r["method"] == method])
            ok = np.array([r["status"] == "success" for r in rs if r["method"] == method])
            if not d.size:
                continue
            idx = np.clip(np.searchsorted(edges, d, side="right") - 1, 0, edges.size - 2)
            for b in range(edges.size - 1):
                sel = idx == b
                n = int(sel.sum())
                if not n:
                    continue
                k = int(ok[sel].sum())
                lo, hi = wilson_interval(k, n)
                x = b + (a - (len(methods) - 1) / 2) * 0.8 / max(len(methods), 1)
                ax.errorbar([x], [k / n], yerr=[[max(k / n - lo, 0)], [max(hi - k / n, 0)]], fmt="o", ms=4,
                            capsize=2, color=f"C{a}", label=method if b == 0 else None)
                ax.text(x, min(hi + 0.03, 1.08), str(n), ha="center", va="bottom", fontsize=6.5, color="0.35")
        ax.set_xticks(range(edges.size - 1))
        ax.set_xticklabels([f"{100 * edges[b]:.2g}–{100 * edges[b + 1]:.2g} %" for b in range(edges.size - 1)],
                           fontsize=7.5)
        ax.set_xlim(-0.6, edges.size - 1.4)
        ax.set_title(f"{model}, {kind}", fontsize=9.5)
        ax.set_xlabel("obstacle volume fraction of the corridor (quantile bins)", fontsize=8)
        ax.set_ylabel("success rate (95 % CI)", fontsize=8)
        ax.set_ylim(-0.03, 1.15)
        ax.grid(alpha=0.3)
    hs = [plt.Line2D([], [], color=f"C{a}", marker="o", lw=1.2, label=m if len(m) <= 28 else m[:27] + "…")
          for a, m in enumerate(methods)]
    fig.legend(handles=hs, loc="lower center", ncol=min(len(hs), 6), frameon=False, title="method (numbers: runs)")
    fig.tight_layout(rect=(0, 0.15 if nrow == 1 else 0.07, 1, 1))
    p = out / "success_vs_density.png"
    fig.savefig(p, dpi=120)
    plt.close(fig)
    written.append(p)

    W = 5.5 * len(models) + 3.4
    fig, axes = plt.subplots(1, len(models), figsize=(W, 4), squeeze=False)
    for ax, model in zip(axes[0], models):
        rs = [r for r in rows if r["model"] == model and r["min_clearance_m"] is not None]
        allc = np.array([r["min_clearance_m"] for r in rs])
        if allc.size:
            bins = np.linspace(min(allc.min(), 0.0), allc.max() + 1e-9, 40)
            for method in sorted({r["method"] for r in rs}):
                c = [r["min_clearance_m"] for r in rs if r["method"] == method]
                name = method if len(method) <= 28 else method[:27] + "…"
                ax.hist(c, bins=bins, histtype="step", linewidth=1.5, label=f"{name} ({len(c)} runs)")
        ax.axvline(0.0, color="k", linewidth=0.8)
        ax.set_title(model)
        ax.set_xlabel("minimum clearance over the run [m] (left of 0: contact)")
        ax.set_ylabel("runs")
    hs, ls = axes[0][0].get_legend_handles_labels()
    fig.tight_layout(rect=(0, 0, 1 - 3.4 / W, 1))
    fig.legend(hs, ls, loc="center left", bbox_to_anchor=(1 - 3.3 / W, 0.5), frameon=False, title="method")
    p = out / "clearance_hist.png"
    fig.savefig(p, dpi=120)
    plt.close(fig)
    written.append(p)
    return written


def write_report(db_path: str | os.PathLike, out_dir: str | os.PathLike,
                 final_dir: str | os.PathLike | None = None,
                 compare_with: tuple[str | os.PathLike, ...] = ()) -> tuple[str, list[Path]]:
    """Write the report files into ``out_dir``; returns (the Markdown tables, the files written).
    ``final_dir``: where the folder is moved afterwards, if it is a staging folder (report.html's
    re-run commands name it). ``compare_with``: other databases whose methods join the table of
    the scenes every method solves (only that table)."""
    rows = read_rows(db_path)
    extra = tuple((Path(p).stem, read_rows(p)) for p in compare_with)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    md = summary_markdown(rows, extra) if rows else "(no runs in the database)"
    (out / "summary.md").write_text(f"# Campaign report: {Path(db_path).name}\n\n{md}\n")
    files = [out / "summary.md"]
    stats = summarize(rows)
    if stats:
        _write_csv(out / "summary.csv", stats, list(stats[0]))
        files.append(out / "summary.csv")
    ax = axes_summary(rows)
    if ax:
        _write_csv(out / "summary_axes.csv", [{k: (json.dumps(v) if isinstance(v, (list, tuple)) else v)
                                               for k, v in d.items()} for d in ax], list(ax[0]))
        files.append(out / "summary_axes.csv")
    _write_csv(out / "runs.csv", rows, COLUMNS)
    files.append(out / "runs.csv")
    if rows:
        files += _plots(rows, out)
    from .report_html import write_html

    files.append(write_html(rows, out / "report.html", db_path, final_dir))
    return md, files
