"""The campaign database (SQLite, stdlib): one row per run, keyed by the run's content hash.

Durability: WAL journal with ``synchronous = FULL`` and one transaction per row, so a
campaign interrupted at any point (Ctrl-C, kill -9, power loss) keeps every row written
before it and no partial row; ``INSERT OR IGNORE`` on the primary key means a row is never
duplicated, and a resumed campaign skips the hashes already present.

Table ``runs`` (units in the names; NULL where a value does not apply):

=========================== ===== ==========================================================
hash                        TEXT  SHA-256 of the run's identity (spec.RunSpec.hash), PRIMARY KEY
campaign, version           TEXT  campaign name; gyroavoid version that ran it
model, method, scene_kind   TEXT  vehicle model; ControllerConfig.type; scene generator
seed                        INT   scene seed
scene_params, params        TEXT  JSON: resolved generator parameters; controller overrides
density                     REAL  obstacle volume fraction of the corridor
obstacles_per_m3            REAL  obstacle count per m³ of corridor
obstacle_count              INT
status                      TEXT  success / collision / stuck / timeout / error (runner.py)
collided … peak_range_error_m  metrics.json fields of the first vehicle (runner.METRIC_COLUMNS)
end_speed_max_m_s           REAL  largest speed over the final stuck window
duration_s, steps                 simulated time, controller periods
metrics                     TEXT  JSON: every metrics.json field of the first vehicle
error                       TEXT  message of a failed run
wall_time_s                 REAL  wall time of the run in its worker (not deterministic)
label                       TEXT  the scene entry's label (NULL: none)
axes                        TEXT  JSON: the run's grid coordinates (spec.RunSpec.axes)
vehicle                     TEXT  JSON: the resolved vehicle tables (params, sensor, guarantee)
detection_range_m, k_g      REAL  the controller's values as run (after the guarantee table)
start_speed_m_s             REAL  the vehicle's initial speed (approach scenes: after solve_for = "speed")
generated                   TEXT  JSON: the scene as generated (GeneratedScene.params: defaults and draws
                                  included, e.g. the approach's obstacle, impact_parameter, head_on)
=========================== ===== ==========================================================

Table ``campaigns``: name, description, model, methods (JSON), runs (count), first seen.
Table ``claims``: hash, owner (host:pid:nonce), expires — the runs a campaign process is computing
(:func:`claim_run`), so that processes sharing a database share the work.
"""
from __future__ import annotations

import json
import os
import sqlite3
import time

from .runner import METRIC_COLUMNS

__all__ = ["COLUMNS", "open_db", "existing_hashes", "insert_row", "read_rows", "register_campaign", "claim_run",
           "release_claims", "new_owner", "check_campaign_db"]

_INT = {"seed", "obstacle_count", "collided", "steps"}
_TEXT = {"hash", "campaign", "version", "model", "method", "scene_kind", "scene_params", "params", "status",
         "metrics", "error", "label", "axes", "vehicle", "generated"}
COLUMNS = (("hash", "campaign", "version", "model", "method", "scene_kind", "seed", "scene_params", "params",
            "density", "obstacles_per_m3", "obstacle_count", "status") + METRIC_COLUMNS +
           ("end_speed_max_m_s", "duration_s", "steps", "metrics", "error", "wall_time_s",
            "label", "axes", "vehicle", "detection_range_m", "k_g", "start_speed_m_s", "generated"))


def _type(c):
    return "INTEGER" if c in _INT else "TEXT" if c in _TEXT else "REAL"


def open_db(path: str | os.PathLike) -> sqlite3.Connection:
    """Open (creating if needed) a campaign database in WAL mode."""
    conn = sqlite3.connect(os.fspath(path), timeout=60.0, isolation_level=None)
    conn.execute("PRAGMA journal_mode=WAL")
    conn.execute("PRAGMA synchronous=FULL")
    cols = ", ".join(f"{c} {_type(c)}{' PRIMARY KEY' if c == 'hash' else ''}" for c in COLUMNS)
    conn.execute(f"CREATE TABLE IF NOT EXISTS runs ({cols})")
    have = {r[1] for r in conn.execute("PRAGMA table_info(runs)")}
    for c in COLUMNS:                     # a database from an older gyroavoid: add new columns
        if c not in have:
            conn.execute(f"ALTER TABLE runs ADD COLUMN {c} {_type(c)}")
    conn.execute("CREATE TABLE IF NOT EXISTS campaigns (name TEXT PRIMARY KEY, description TEXT, model TEXT, "
                 "methods TEXT, runs INTEGER, created REAL)")
    conn.execute("CREATE TABLE IF NOT EXISTS claims (hash TEXT PRIMARY KEY, owner TEXT, expires REAL)")
    return conn


def check_campaign_db(path) -> str | None:
    """None when ``path`` is a readable campaign database; else the problem, in one line
    (not SQLite, corrupt or truncated, no runs table). Opens it read-only; writes nothing."""
    try:
        conn = sqlite3.connect(f"file:{os.fspath(path)}?mode=ro", uri=True, timeout=5.0)
        try:
            if conn.execute("SELECT 1 FROM sqlite_master WHERE type='table' AND name='runs'").fetchone() is None:
                return "not a campaign database (no runs table)"
            bad = conn.execute("PRAGMA quick_check(1)").fetchone()
            if bad is None or bad[0] != "ok":
                return f"the database is corrupt ({bad[0] if bad else 'no answer'})"
            conn.execute("SELECT count(*) FROM runs").fetchone()
        finally:
            conn.close()
    except sqlite3.DatabaseError as err:
        return f"not a readable campaign database ({' '.join(str(err).split())})"
    return None


def is_campaign_db(path) -> bool:
    try:
        conn = sqlite3.connect(f"file:{os.fspath(path)}?mode=ro", uri=True)
        try:
            return conn.execute("SELECT 1 FROM sqlite_master WHERE type='table' AND name='runs'").fetchone() is not None
        finally:
            conn.close()
    except sqlite3.DatabaseError:
        return False


#: a claim on a run older than this (s) is taken over by another process
CLAIM_LEASE_S = 6 * 3600.0


def _owner_alive(owner: str) -> bool:
    """Whether the process that made a claim still runs (unknown for another host: assumed so)."""
    import socket
    host, _, rest = owner.partition(":")
    pid = rest.partition(":")[0]
    if host != socket.gethostname() or not pid.isdigit():
        return True
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def new_owner() -> str:
    import socket
    return f"{socket.gethostname()}:{os.getpid()}:{os.urandom(4).hex()}"


def claim_run(conn, run_hash: str, owner: str, lease_s: float = CLAIM_LEASE_S) -> bool:
    """Claim a run for ``owner`` unless its row exists or a live process holds it (one transaction).

    Campaign processes sharing a database each claim a run before computing it, so they
    share the work instead of each computing every run; a claim of a process that died (same
    host) or older than ``lease_s`` is taken over.
    """
    now = time.time()
    conn.execute("BEGIN IMMEDIATE")
    try:
        if conn.execute("SELECT 1 FROM runs WHERE hash = ?", (run_hash,)).fetchone() is not None:
            conn.execute("COMMIT")
            return False
        row = conn.execute("SELECT owner, expires FROM claims WHERE hash = ?", (run_hash,)).fetchone()
        if row is not None and row[0] != owner and row[1] > now and _owner_alive(row[0]):
            conn.execute("COMMIT")
            return False
        conn.execute("INSERT OR REPLACE INTO claims VALUES (?, ?, ?)", (run_hash, owner, now + lease_s))
        conn.execute("COMMIT")
        return True
    except BaseException:
        conn.execute("ROLLBACK")
        raise


def release_claims(conn, owner: str) -> None:
    conn.execute("DELETE FROM claims WHERE owner = ?", (owner,))


def register_campaign(conn, spec) -> None:
    with conn:
        conn.execute("BEGIN")
        conn.execute("INSERT OR IGNORE INTO campaigns VALUES (?, ?, ?, ?, ?, ?)",
                     (spec.name, spec.description, spec.model, json.dumps(list(spec.methods)), len(spec.runs),
                      time.time()))
        conn.execute("UPDATE campaigns SET runs = ? WHERE name = ?", (len(spec.runs), spec.name))


def existing_hashes(conn) -> set[str]:
    return {r[0] for r in conn.execute("SELECT hash FROM runs")}


def insert_row(conn, row: dict) -> bool:
    """Insert one run's row in its own transaction; False if its hash was already there."""
    vals = [row.get(c) for c in COLUMNS]
    conn.execute("BEGIN IMMEDIATE")
    try:
        cur = conn.execute(f"INSERT OR IGNORE INTO runs ({', '.join(COLUMNS)}) VALUES ({', '.join('?' * len(COLUMNS))})",
                           vals)
        conn.execute("DELETE FROM claims WHERE hash = ?", (row.get("hash"),))
        conn.execute("COMMIT")
    except BaseException:
        conn.execute("ROLLBACK")
        raise
    return cur.rowcount == 1


def read_rows(path_or_conn, campaign: str | None = None) -> list[dict]:
    """Every row (as dicts, ordered by hash), optionally of one campaign."""
    conn = path_or_conn if isinstance(path_or_conn, sqlite3.Connection) else sqlite3.connect(
        f"file:{os.fspath(path_or_conn)}?mode=ro", uri=True)
    try:
        conn.row_factory = sqlite3.Row
        q = "SELECT * FROM runs" + (" WHERE campaign = ?" if campaign else "") + " ORDER BY hash"
        return [dict(r) for r in conn.execute(q, (campaign,) if campaign else ())]
    finally:
        conn.row_factory = None
        if not isinstance(path_or_conn, sqlite3.Connection):
            conn.close()
