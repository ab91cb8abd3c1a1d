"""Statistics of campaign rows: rates, percentiles and Wilson intervals per group of runs, the
rows' configuration as flat keys, and the number format of the tables. Shared by the Markdown
and CSV report (:mod:`gyroavoid.campaign.report`) and the HTML page
(:mod:`gyroavoid.campaign.report_html`)."""
from __future__ import annotations

import json
import math

import numpy as np

from .runner import STATUSES

__all__ = ["wilson_interval", "flat_config", "summarize", "common_scenes", "competitor", "GROUP_ORDER"]


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval (lo, hi) of a proportion; (0, 1) when n = 0."""
    if n <= 0:
        return 0.0, 1.0
    p = successes / n
    d = 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return max(0.0, c - h), min(1.0, c + h)


def _pct(x, q):
    x = [v for v in x if v is not None and math.isfinite(v)]
    return float(np.percentile(x, q)) if x else None


#: the order of the configuration groups in the axis tables
GROUP_ORDER = ("label", "scene", "params", "controller", "sensor", "lidar", "guarantee")


def flat_config(row: dict) -> dict:
    """A row's configuration as flat keys: ``label``, ``scene.X`` (generator parameters),
    ``controller.X`` (overrides), ``params.X``, ``sensor.X``, ``lidar.X``, ``guarantee.X``,
    ``sensor.enabled`` / ``lidar.enabled`` / ``guarantee.enabled`` (whether the table was applied) and
    ``generated.X`` (the scene as generated, e.g. ``generated.obstacle`` of an approach)."""
    out: dict = {"label": row.get("label")}
    for k, v in json.loads(row.get("generated") or "{}").items():
        out[f"generated.{k}"] = v
    for col, grp in (("scene_params", "scene"), ("params", "controller")):
        for k, v in json.loads(row.get(col) or "{}").items():
            out[f"{grp}.{k}"] = v
    veh = json.loads(row.get("vehicle") or "{}")
    for g in ("params", "sensor", "lidar", "guarantee"):
        tbl = veh.get(g)
        if g != "params":
            out[f"{g}.enabled"] = tbl is not None
        for k, v in (tbl or {}).items():
            out[f"{g}.{k}"] = v
    return out


def _value(row, k, flat=None):
    if k in row:
        return row[k]
    return (flat if flat is not None else flat_config(row)).get(k)


def _hashable(v):
    return tuple(_hashable(x) for x in v) if isinstance(v, (list, tuple)) else v


def _sort_key(v):
    if v is None:
        return (3, "")
    if isinstance(v, (bool, int, float)):
        return (0, float(v), "")
    if isinstance(v, tuple):
        return (2, tuple(_sort_key(x) for x in v), "")
    return (1, 0.0, str(v))


def _group(rows, keys):
    out: dict[tuple, list[dict]] = {}
    for r in rows:
        flat = flat_config(r) if any(k not in r for k in keys) else None
        out.setdefault(tuple(_hashable(_value(r, k, flat)) for k in keys), []).append(r)
    return dict(sorted(out.items(), key=lambda kv: tuple(_sort_key(k) for k in kv[0])))


def _mean(x):
    x = [v for v in x if v is not None and math.isfinite(v)]
    return float(np.mean(x)) if x else None


def summarize(rows: list[dict], keys=("model", "method")) -> list[dict]:
    """One dictionary of statistics per group of ``keys``: row columns (``model``, ``method``,
    ``scene_kind``, ``label``, ...) or :func:`flat_config` keys (``params.thrust_max``,
    ``guarantee.enabled``, ``sensor.noise_std``, ``controller.detection_range``, ...)."""
    out = []
    for key, rs in _group(rows, keys).items():
        n = len(rs)
        st = {s: sum(r["status"] == s for r in rs) for s in STATUSES}
        ok = [r for r in rs if r["status"] != "error"]
        ttg = [r["time_to_goal_s"] for r in rs if r["status"] == "success"]
        clear = [r["min_clearance_m"] for r in ok]
        cbf = [r["cbf_infeasible_fraction"] for r in ok if r.get("cbf_infeasible_fraction") is not None]
        d = dict(zip(keys, key))
        d.update({"runs": n, **{f"{s}_rate": st[s] / n for s in STATUSES},
                  "time_to_goal_median_s": _pct(ttg, 50), "time_to_goal_p95_s": _pct(ttg, 95),
                  "min_clearance_min_m": min((c for c in clear if c is not None), default=None),
                  "min_clearance_p5_m": _pct(clear, 5), "min_clearance_median_m": _pct(clear, 50),
                  "control_effort_median": _pct([r["control_effort"] for r in ok], 50),
                  "net_force_impulse_median": _pct([r.get("net_force_impulse_N_s") for r in ok], 50),
                  "cbf_infeasible_mean": float(np.mean(cbf)) if cbf else None,
                  "saturated_fraction_mean": _mean([r.get("saturated_fraction") for r in ok]),
                  "peak_wrench_error_max": max((r["peak_wrench_error"] for r in ok
                                                if r.get("peak_wrench_error") is not None), default=None),
                  "unseen_fraction_mean": _mean([r.get("unseen_fraction") for r in ok]),
                  "detection_range_median_m": _pct([r.get("detection_range_m") for r in ok], 50),
                  "start_speed_median_m_s": _pct([r.get("start_speed_m_s") for r in ok], 50)})
        out.append(d)
    return out


def competitor(row: dict) -> str:
    """The name a run competes under in :func:`common_scenes`: its method, with its grid axes
    when it has any (``gyroscopic (controller.k_g=1.25)``)."""
    axes = row.get("axes") or {}
    if isinstance(axes, str):
        axes = json.loads(axes) if axes else {}
    if not axes:
        return str(row["method"])
    return f"{row['method']} (" + ", ".join(f"{k}={axes[k]}" for k in sorted(axes)) + ")"


def _scene_key(row: dict) -> tuple:
    sp = row.get("scene_params")
    if not isinstance(sp, str):
        sp = json.dumps(sp, sort_keys=True)
    return row["model"], row["scene_kind"], row["seed"], row.get("label"), sp


def common_scenes(rows: list[dict], extra: tuple[tuple[str, list[dict]], ...] = ()) -> list[dict]:
    """Time to goal over the scenes that every competitor solves, per model: the fair speed
    comparison (a method that fails the hard scenes would otherwise look fast).

    A competitor is :func:`competitor` of a row, followed by ``{campaign}`` when its database
    holds more than one campaign; a scene is (model, scene kind, seed, label, generator
    parameters), so runs of grids over generator parameters are different scenes. ``extra``:
    (name, rows) of other databases whose competitors join the comparison (a study of one
    method against a campaign's baselines), each shown as ``NAME [name]`` (names made unique).
    Raises ValueError if two runs of one competitor fly the same scene (they would be
    indistinguishable). Returns one dictionary per (model, competitor): ``model``,
    ``competitor``, ``solved`` (its successes), ``common`` (the scenes every competitor of the
    model solves), ``time_to_goal_median_s`` and ``path_length_median_m`` over those (None
    when there are none). Empty when a model has fewer than two competitors.
    """
    def named(rs, tag):
        multi = len({r.get("campaign") for r in rs}) > 1
        return [(competitor(r) + (f" {{{r.get('campaign')}}}" if multi else "") + tag, r) for r in rs]

    tagged = named(rows, "")
    seen: set[str] = set()
    for name, rs in extra:
        tag, n = name, 2
        while tag in seen:
            tag, n = f"{name}-{n}", n + 1
        seen.add(tag)
        tagged += named(rs, f" [{tag}]")
    by_model: dict[str, dict[str, dict[tuple, dict]]] = {}
    for c, r in tagged:
        runs = by_model.setdefault(r["model"], {}).setdefault(c, {})
        key = _scene_key(r)
        if key in runs:
            raise ValueError(f"{c!r} flies scene {key[1]} seed {key[2]} twice; cannot compare its runs by scene")
        runs[key] = r
    out = []
    for model in sorted(by_model):
        comps = by_model[model]
        if len(comps) < 2:
            continue
        solved = {c: {k for k, r in runs.items() if r["status"] == "success"} for c, runs in comps.items()}
        common = set.intersection(*solved.values())
        for c in sorted(comps):
            runs = comps[c]
            out.append({"model": model, "competitor": c, "solved": len(solved[c]), "common": len(common),
                        "time_to_goal_median_s": _pct([runs[k]["time_to_goal_s"] for k in common], 50),
                        "path_length_median_m": _pct([runs[k].get("path_length_m") for k in common], 50)})
    return out


def _f(x, spec=".3g", pct=False):
    if x is None:
        return "n/a"
    return f"{100 * x:.1f} %" if pct else f"{x:{spec}}"
