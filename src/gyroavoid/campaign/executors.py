"""Running a campaign: skip what the database holds, execute the rest, write each row.

Executors (the database is always written by this process, the client):

- ``workers = 1``: runs one after another in this process;
- ``workers = N > 1``: a pool of N local processes (``spawn`` start method: no state
  inherited from the parent; each worker loads the numba caches once, ≈ 1–2 s, or compiles
  them if stale, ≈ 20–60 s);
- ``scheduler = "tcp://HOST:PORT"``: a Dask distributed cluster (``distributed.Client``); the
  workers need the same gyroavoid installed (checked on every row: a version mismatch stops
  the campaign before its rows are written).

Runs of one scene (a campaign's methods, a grid of controller values, on one seed: consecutive
in ``CampaignSpec.runs``) travel together, at most ``GROUP_MAX`` of them, and the worker
generates their scene's obstacles once (runner.execute_runs; the rows are those of one run at a
time). At most a few groups per worker are in flight, so an interrupted campaign loses only those.
The progress bar (tqdm, on stderr) shows done/total (including rows already present), rate
and ETA.
"""
from __future__ import annotations

import os
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field

from .runner import STATUSES, execute_runs, iter_runs, scene_group_key
from .spec import CampaignSpec, RunSpec, gyroavoid_version
from .storage import claim_run, existing_hashes, insert_row, new_owner, open_db, register_campaign, release_claims

__all__ = ["CampaignSummary", "run_campaign", "iter_local", "iter_pool", "iter_dask", "GROUP_MAX"]

#: most runs sent to a worker as one task (runs of one scene, see the module docstring)
GROUP_MAX = 12


@dataclass
class CampaignSummary:
    name: str
    total: int                 # runs in the campaign
    skipped: int               # already in the database
    completed: int             # run and written now
    wall_time_s: float
    statuses: Counter = field(default_factory=Counter)   # of the rows written now
    elsewhere: int = 0         # claimed by another process sharing the database (it computes them)

    @property
    def runs_per_second(self) -> float:
        return self.completed / self.wall_time_s if self.wall_time_s > 0 else float("nan")


def _groups(runs: Iterable[RunSpec]) -> Iterator[list[RunSpec]]:
    """Consecutive runs of one scene (runner.scene_group_key), at most GROUP_MAX together."""
    group: list[RunSpec] = []
    key = None
    for r in runs:
        k = scene_group_key(r)
        if group and (k != key or len(group) >= GROUP_MAX):
            yield group
            group = []
        group.append(r)
        key = k
    if group:
        yield group


def iter_local(runs: Iterable[RunSpec]) -> Iterator[dict]:
    """Each row as soon as its run completes (runs of one scene share its placements)."""
    return iter_runs(runs)


def iter_pool(runs: Iterable[RunSpec], workers: int) -> Iterator[dict]:
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    ctx = multiprocessing.get_context("spawn")
    ex = ProcessPoolExecutor(max_workers=workers, mp_context=ctx)
    try:
        it = _groups(runs)
        pending = set()
        window = 2 * workers
        for g in it:
            pending.add(ex.submit(execute_runs, g))
            if len(pending) >= window:
                break
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in done:
                yield from f.result()
                nxt = next(it, None)
                if nxt is not None:
                    pending.add(ex.submit(execute_runs, nxt))
    finally:
        ex.shutdown(wait=False, cancel_futures=True)


def iter_dask(runs: Iterable[RunSpec], scheduler: str) -> Iterator[dict]:
    try:
        from distributed import Client, as_completed
    except ImportError as err:  # pragma: no cover - the campaign extra is not installed
        raise RuntimeError("--scheduler needs dask distributed: pip install 'gyroavoid[campaign]'") from err
    client = Client(scheduler, timeout=30)
    try:
        nthreads = max(1, sum(client.nthreads().values()))
        window = 4 * nthreads
        it = _groups(runs)
        futures = [client.submit(execute_runs, g, pure=False) for g in _take(it, window)]
        ac = as_completed(futures)
        for fut in ac:
            rows = fut.result()
            fut.release()
            yield from rows
            nxt = next(it, None)
            if nxt is not None:
                ac.add(client.submit(execute_runs, nxt, pure=False))
    finally:
        client.close()


def _take(it, n):
    out = []
    for r in it:
        out.append(r)
        if len(out) >= n:
            break
    return out


def _progress(total: int, initial: int, enabled: bool):
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        return None
    tty = sys.stderr.isatty()
    return tqdm(total=total, initial=initial, file=sys.stderr, unit="run", disable=not enabled, dynamic_ncols=True,
                mininterval=0.5 if tty else 10.0, smoothing=0.05)


def run_campaign(spec: CampaignSpec, db_path: str | os.PathLike, workers: int = 1, scheduler: str | None = None,
                 progress: bool = True, on_row: Callable[[dict], None] | None = None) -> CampaignSummary:
    """Run every run of ``spec`` that ``db_path`` does not hold yet; one row per run.

    Returns a summary; raises KeyboardInterrupt (after closing the database cleanly) when
    interrupted, RuntimeError when a worker runs another gyroavoid version, ValueError when
    ``spec.model`` was registered in this process (``register_model``) and the runs would go to
    other processes, which import gyroavoid afresh and do not know it.
    """
    from ..control.methods import is_builtin
    from ..vehicles import builtin_model_names

    if (workers > 1 or scheduler) and spec.model not in builtin_model_names():
        raise ValueError(f"model {spec.model!r} is registered in this process only (register_model); worker "
                         "processes import gyroavoid afresh and would not know it: run it with workers = 1, or "
                         "register it where gyroavoid is imported (e.g. in a module the workers import)")
    own = [m for m in spec.methods if not is_builtin(m)]
    if (workers > 1 or scheduler) and own:
        raise ValueError(f"method {own[0]!r} is registered in this process only (register_method); worker "
                         "processes import gyroavoid afresh and would not know it: run it with workers = 1")
    t0 = time.perf_counter()
    conn = open_db(db_path)
    owner = new_owner()
    try:
        register_campaign(conn, spec)
        have = existing_hashes(conn)
        pending = [r for r in spec.runs if r.hash not in have]
        summary = CampaignSummary(spec.name, len(spec.runs), len(spec.runs) - len(pending), 0, 0.0)
        if not pending:
            return summary

        def claimed():   # claimed lazily, as the executor asks for the next run
            for r in pending:
                if claim_run(conn, r.hash, owner):
                    yield r
                elif conn.execute("SELECT 1 FROM runs WHERE hash = ?", (r.hash,)).fetchone() is None:
                    summary.elsewhere += 1
                else:
                    summary.skipped += 1
        version = gyroavoid_version()
        if scheduler:
            rows: Iterable[dict] = iter_dask(claimed(), scheduler)
        elif workers > 1:
            rows = iter_pool(claimed(), min(workers, len(pending)))
        else:
            rows = iter_local(claimed())
        bar = _progress(len(spec.runs), summary.skipped, progress)
        try:
            for row in rows:
                if row.get("version") != version:
                    raise RuntimeError(f"a worker runs gyroavoid {row.get('version')}, this client {version}: "
                                       "install the same version on every worker")
                if insert_row(conn, row):
                    summary.completed += 1
                    summary.statuses[row["status"]] += 1
                if on_row is not None:
                    on_row(row)
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix({s: summary.statuses[s] for s in STATUSES if summary.statuses[s]}, refresh=False)
        finally:
            close = getattr(rows, "close", None)
            if close is not None:
                close()
            if bar is not None:
                bar.close()
        return summary
    finally:
        try:
            release_claims(conn, owner)
        except Exception:   # pragma: no cover - the database went away; claims expire anyway
            pass
        conn.close()
        if "summary" in locals():
            summary.wall_time_s = time.perf_counter() - t0
