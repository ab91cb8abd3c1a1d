"""Write the golden behaviour fixture that tests/test_golden.py compares every later change against.

Written before issue 12's refactor (declared extension points), from the code as it was, with::

    python tests/golden/make_golden.py

It runs, in this process and one core:

- every built-in scenario (``gyroavoid list``), whole (no truncation: all 13 together take about
  3 s of CPU once the kernels are compiled), and keeps, per scenario NAME, ``SAMPLES`` recorded
  instants evenly spaced over the run, the last one included (so the final state is kept):
  ``NAME/t`` (S,) s, ``NAME/position`` (S, N, 3) m, ``NAME/velocity`` (S, N, 3) m/s,
  ``NAME/quaternion`` (S, N, 4) w-x-y-z, ``NAME/angular_velocity`` (S, N, 3) rad/s (body),
  ``NAME/clearance`` (S, N) m, ``NAME/controls`` (S, N, C) in the model's input units,
  ``NAME/force`` (S, N, 3) N, ``NAME/torque`` (S, N, 3) N m, ``NAME/avoidance_weight`` (S, N),
  ``NAME/lyapunov`` (S, N), ``NAME/latch_phase`` (S, N) when the scene latches, and
  ``NAME/n_samples`` (the recorded length T) in ``scenarios.npz``; the run's metrics (what
  ``metrics.json`` holds, without ``wall_time_s``) in ``scenarios.json``;
- the small built-in campaigns whole (``*-small`` and ``multirotor-presets``) and the runs of
  seed 0 of every other built-in campaign, each run through :func:`campaign.runner.execute_run`
  (what a worker computes), keeping its database row without ``wall_time_s`` and ``version``
  and with ``metrics`` parsed, in ``campaigns.json``.

A difference anywhere in a run propagates to the later samples and to the metrics, so the
sampling hides little and keeps the fixture small (about 1 MB).

One set per kind of machine: round-off differs between CPUs (numpy's BLAS and SIMD kernels pick
other instructions on another CPU: even the generated scenes' parameters differ in the last
digit between the machine that wrote the first set and an AMD EPYC), and over the long closed
loops of the satellite campaigns a last-digit difference grows past 1e-9. The first set lies in
``tests/golden/`` itself; every other in a folder of its own beside this script, written with
``python tests/golden/make_golden.py --out tests/golden/NAME`` on that machine from the same
code (``platform.json`` says what it was written on). tests/test_golden.py compares against the
set whose generated scenes this machine reproduces exactly (:func:`platform_matches`).

A change of the law can be written into its own machine's set only. The rows it moved are then
listed in the other sets' ``dropped.json`` (campaign → run hashes, and the change), which the
test leaves out of the comparison; writing such a set again on its kind of machine removes it.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
SAMPLES = 21
FIELDS = ("t", "position", "velocity", "quaternion", "angular_velocity", "clearance", "controls",
          "force", "torque", "avoidance_weight", "lyapunov")
#: built-in campaigns run whole; every other built-in campaign contributes its seed-0 runs
WHOLE_CAMPAIGNS = ("bounds-sensing-satellite-small", "gyro-vs-apf-vs-cbf-quadrotor-small",
                   "gyro-vs-apf-vs-cbf-satellite-small", "mesh-traps-quadrotor-small", "multirotor-presets")
#: row columns that are not behaviour (they differ from one run to the next or one version to the next)
ROW_SKIP = ("wall_time_s", "version")


def sample_rows(n: int) -> np.ndarray:
    """Indices of the SAMPLES instants kept out of n recorded ones (first and last included)."""
    return np.unique(np.linspace(0, n - 1, SAMPLES).round().astype(np.int64)) if n else np.zeros(0, np.int64)


def scenario_fingerprint(name: str) -> tuple[dict[str, np.ndarray], dict]:
    """(arrays, metrics) of the built-in scenario ``name`` as simulated now."""
    from gyroavoid.scenarios.registry import load_builtin
    from gyroavoid.simulation import simulate

    res = simulate(load_builtin(name))
    keep = sample_rows(len(res.t))
    arrays = {f: np.asarray(getattr(res, f))[keep] for f in FIELDS}
    if res.latch_phase is not None:
        arrays["latch_phase"] = np.asarray(res.latch_phase)[keep]
    arrays["n_samples"] = np.array(len(res.t))
    metrics = json.loads(json.dumps(_plain(res.metrics)))
    metrics.pop("wall_time_s", None)
    return arrays, metrics


def campaign_runs(name: str) -> list:
    """The RunSpecs of the built-in campaign ``name`` that the fixture keeps."""
    from gyroavoid.campaign import load_campaign

    runs = load_campaign(name).runs
    return list(runs) if name in WHOLE_CAMPAIGNS else [r for r in runs if r.seed == 0]


def campaign_row(run) -> dict:
    """The database row of ``run`` as a worker computes it now, without the ROW_SKIP columns."""
    from gyroavoid.campaign.runner import execute_run

    row = {k: v for k, v in execute_run(run).items() if k not in ROW_SKIP}
    if row.get("metrics"):
        row["metrics"] = json.loads(row["metrics"])
    return json.loads(json.dumps(_plain(row)))


def _plain(x):
    """JSON-ready copy: numpy scalars to Python, non-finite floats to None (as metrics.json)."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, (np.floating, float)):
        return float(x) if np.isfinite(x) else None
    return x


def generated_strings(name: str) -> dict[str, str]:
    """{run hash: the row's ``generated`` column} of the fixture's runs of campaign ``name``, as
    generated now (scene generation only, no simulation: about a millisecond a run)."""
    from gyroavoid.campaign.runner import _plain as plain_row
    from gyroavoid.campaign.runner import run_scenario

    return {r.hash: json.dumps(plain_row(run_scenario(r)[0].params), sort_keys=True) for r in campaign_runs(name)}


def platform_matches(saved_rows: dict[str, list]) -> str:
    """"exact" when every saved row's generated scene equals the one generated now, string for
    string (this machine rounds like the one that wrote the set); "close" when they differ only
    in round-off (every number within 1e-9 relative: another kind of machine); "different"
    otherwise (the generators changed)."""
    verdict = "exact"
    for name, rows in saved_rows.items():
        now = generated_strings(name)
        for r in rows:
            a, b = now.get(r["hash"]), r["generated"]
            if a == b:
                continue
            if a is None or not _close(json.loads(a), json.loads(b)):
                return "different"
            verdict = "close"
    return verdict


def _close(a, b) -> bool:
    if isinstance(a, dict) and isinstance(b, dict):
        return set(a) == set(b) and all(_close(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_close(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float):
        return abs(a - b) <= 1e-9 * max(1.0, abs(b))
    return a == b and type(a) is type(b)


def platform_info() -> dict:
    import platform
    from importlib.metadata import version
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "machine": platform.machine(), "python": platform.python_version(),
            **{pkg: version(pkg) for pkg in ("numpy", "scipy", "numba", "llvmlite", "coal")}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(HERE), help="folder to write into (default: beside this script)")
    args = ap.parse_args(argv)
    from gyroavoid.campaign.spec import builtin_campaigns
    from gyroavoid.scenarios.registry import builtin_names

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    arrays: dict[str, np.ndarray] = {}
    metrics: dict[str, dict] = {}
    for name in builtin_names():
        a, m = scenario_fingerprint(name)
        arrays.update({f"{name}/{k}": v for k, v in a.items()})
        metrics[name] = m
        print(name, int(a["n_samples"]), "samples", flush=True)
    np.savez_compressed(out / "scenarios.npz", **arrays)
    (out / "scenarios.json").write_text(json.dumps(metrics, indent=1, sort_keys=True) + "\n")
    campaigns: dict[str, list] = {}
    for name in sorted(builtin_campaigns()):
        campaigns[name] = [campaign_row(r) for r in campaign_runs(name)]
        print(name, len(campaigns[name]), "runs", flush=True)
    (out / "campaigns.json").write_text(json.dumps(campaigns, indent=1, sort_keys=True) + "\n")
    (out / "platform.json").write_text(json.dumps(platform_info(), indent=1, sort_keys=True) + "\n")
    (out / "dropped.json").unlink(missing_ok=True)     # the set is whole again (tests/test_golden.py _dropped)
    for f in ("scenarios.npz", "scenarios.json", "campaigns.json", "platform.json"):
        print("wrote", out / f, (out / f).stat().st_size, "bytes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
