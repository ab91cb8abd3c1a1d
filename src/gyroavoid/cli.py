"""The ``gyroavoid`` command.

::

    gyroavoid run SCENARIO [--out DIR] [--no-figure] [--no-replay] [--animate] [--set KEY=VALUE ...]
    gyroavoid show DIR [--animate] [--no-figure] [--no-replay]   # re-render a saved run
    gyroavoid animate DIR [--speed X] [--fps N] [--animation-format mp4|gif]
    gyroavoid compare SCENARIO --vary KEY=V1,V2[,...] [--vary ...] [--markdown FILE] [--out DIR]
    gyroavoid list                                       # built-in scenarios
    gyroavoid campaign SPEC [--workers N | --scheduler tcp://HOST:PORT] [--db FILE]
    gyroavoid report DB [--out DIR] [--with OTHER_DB]    # report.html, tables, plots, CSV of a campaign
    gyroavoid report DB --rerun HASH [--out DIR]         # simulate and draw one run of the database again
    gyroavoid --version

Exit codes: 0 when the command completed (a run that collides has completed: a collision
is a result), 1 when results could not be written (the earlier results are left as they
were), 2 for bad input (usage, scenario file, scenario values, saved run folders, campaign
specs and databases, work limits), 3 when a run's state became non-finite (the run stopped;
what it recorded before is saved), 130 when interrupted. Every error is one line
``gyroavoid: error: ...`` on stderr; bad input is reported before anything is written.
Outputs are written to a fresh folder beside ``--out`` and moved into place when complete
(:mod:`gyroavoid.outputs`); work limits are in :mod:`gyroavoid.limits`.

Each subcommand is one ``_cmd_<name>(args) -> int`` function registered in
:func:`build_parser`; set-up problems are raised as :class:`UsageError`.
"""
from __future__ import annotations

import argparse
import sqlite3
import sys
from pathlib import Path

__all__ = ["main", "build_parser", "UsageError"]

PROG = "gyroavoid"
EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2
EXIT_DIVERGED = 3


class UsageError(Exception):
    """Bad input from the user: reported as one line, exit code 2."""


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version("gyroavoid")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
        return "unknown"


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


def _fmt(x, unit: str = "", spec: str = ".3g") -> str:
    return "n/a" if x is None else f"{x:{spec}}{unit}"


# --------------------------------------------------------------------------- run

def _setup_run(args):
    """Load and check everything a run needs; raise UsageError on bad input. Writes nothing."""
    from .dynamics.actuators import AllocationError
    from .errors import ScenarioError
    from .scenarios import load_scenario

    try:
        scenario = load_scenario(args.scenario, overrides=getattr(args, "set", None) or ())
    except ScenarioError as err:
        prefix = f"{err.source}: " if err.source else ""
        raise UsageError(f"{prefix}{err}") from err
    except ValueError as err:   # a library check the loader does not wrap (includes AllocationError)
        raise UsageError(f"{args.scenario}: {_one_line(err)}") from err
    out = None
    if getattr(args, "writes", True):
        out = _output_target(args.out if args.out is not None else Path("runs") / scenario.name, "run")
    try:
        # The packing the simulator does first, so that a set-up problem of the packing would be
        # reported as bad input before anything is written. It checks no value again: the loader
        # checked the file's values and the objects their fields, once (gyroavoid.checks); the
        # packing reads them (e.g. thrust_bounds() uses the parameter set's cached validation).
        from .simulation.world import pack_world
        pack_world(scenario)
    except (AllocationError, ValueError) as err:
        raise UsageError(f"{args.scenario}: {_one_line(err)}") from err
    return scenario, out


def _output_target(out, kind: str, option: str = "--out") -> Path:
    from .outputs import OutputError, check_target
    try:
        return check_target(out, kind, option)
    except OutputError as err:
        raise UsageError(str(err)) from None


def _shown(out) -> str:
    """A folder as the user named it (relative to the working directory when below it)."""
    try:
        return str(Path(out).relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(out)


def _summary_lines(result, out: Path | str) -> list[str]:
    m = result.metrics
    lines = [f"{m['scenario']}: simulated {m['duration_s']:.6g} s in {m['steps']} steps "
             f"({m['wall_time_s']:.2f} s wall time){', stopped at the first collision' if m.get('stopped_at_collision') else ''}"]
    from .simulation.metrics import summary_lines  # one line per vehicle, or a fleet summary
    lines += summary_lines(m)
    lines.append(f"results: {out}")
    return lines


def _write_figure(result, figure: Path, enabled: bool, show_collision: bool = False) -> None:
    """Draw ``figure`` (lazy import: matplotlib is slow to load). Raises OSError on write errors."""
    if not enabled:
        return
    try:
        from .visualization.figure import save_run_figure
    except ModuleNotFoundError as err:
        if err.name not in ("gyroavoid.visualization", "gyroavoid.visualization.figure", "matplotlib"):
            raise
        print(f"{PROG}: warning: figure not written ({err.name} is not available)", file=sys.stderr)
        return
    save_run_figure(result, figure, show_collision=show_collision)


ANIMATION_FILES = ("animation.mp4", "animation.gif")


def _check_animation_args(args) -> None:
    import math
    for key in ("speed", "fps"):
        val = getattr(args, key, None)
        if val is not None and not (math.isfinite(val) and val > 0):
            raise UsageError(f"--{key}: must be a number > 0, got {val:g}")
    if getattr(args, "fps", None) is not None and args.fps > 240:
        raise UsageError(f"--fps: at most 240, got {args.fps:g}")


_VIEW_LIBRARIES = {"replay": ("plotly",), "animation": ("imageio_ffmpeg",)}


def _optional_viz(what: str):
    """Import gyroavoid.visualization.<what>; None (with a warning) when it or a library is missing."""
    import importlib
    try:
        mod = importlib.import_module(f".visualization.{what}", __package__)
        for lib in _VIEW_LIBRARIES.get(what, ()):   # imported lazily by the module itself
            importlib.import_module(lib)
        return mod
    except ModuleNotFoundError as err:
        known = ("gyroavoid.visualization", f"gyroavoid.visualization.{what}", "gyroavoid.visualization.figure",
                 "matplotlib", "plotly", "imageio_ffmpeg", "PIL")
        if err.name not in known and not str(err.name).startswith(known):
            raise
        print(f"{PROG}: warning: {what} not written ({err.name} is not available)", file=sys.stderr)
        return None


#: the replay page of a scene with more obstacles than this draws the nearest ones only
REPLAY_MAX_OBSTACLES = 2000


def _bounded_for_replay(run):
    """``run`` with at most REPLAY_MAX_OBSTACLES obstacles (those nearest to any vehicle's path),
    so that the replay page of a huge scene has a bounded size; and a note, or None."""
    import dataclasses

    import numpy as np
    scene = run.scenario
    obs = tuple(getattr(scene, "obstacles", ()))
    if len(obs) <= REPLAY_MAX_OBSTACLES:
        return run, None
    path = run.position.reshape(-1, 3)[:: max(1, run.position.reshape(-1, 3).shape[0] // 2000)]
    centres = np.array([o.position for o in obs], float)
    near = np.full(len(obs), np.inf)
    for k in range(0, len(path), 64):
        d = np.linalg.norm(centres[:, None, :] - path[None, k:k + 64, :], axis=2).min(axis=1)
        near = np.minimum(near, d)
    keep = np.sort(np.argsort(near, kind="stable")[:REPLAY_MAX_OBSTACLES])
    from .simulation.scene_io import as_scene
    sc = as_scene(scene)
    sc = dataclasses.replace(sc, obstacles=tuple(sc.obstacles[i] for i in keep))
    return dataclasses.replace(run, scenario=sc), (f"replay: {len(obs)} obstacles, the {REPLAY_MAX_OBSTACLES} "
                                                   "nearest to the paths drawn")


def _write_views(run, out: Path, *, figure: bool, replay: bool, animate: str | None,
                 speed: float = 1.0, fps: float = 20.0, shown: Path | None = None,
                 collision: bool = False) -> list[str]:
    """Figure, replay page and animation of ``run`` into the (fresh) folder ``out``; ``shown``:
    the folder named in the returned lines (where the files will be). Raises OSError on write errors."""
    lines = []
    shown = out if shown is None else shown
    _write_figure(run, out / "figure.png", figure, show_collision=collision)
    if replay:
        mod = _optional_viz("replay")
        if mod is not None:
            bounded, note = _bounded_for_replay(run)
            path = mod.save_replay(bounded, out / "replay.html")
            lines.append(f"replay: {_shown(shown / path.name)} ({path.stat().st_size / 1e6:.1f} MB)")
            if note:
                lines.append(note)
    if animate:
        mod = _optional_viz("animation")
        if mod is not None:
            info = mod.save_animation(run, out / f"animation.{animate}", fps=fps, speed=speed, fmt=animate,
                                      show_collision=collision)
            lines.append(f"animation: {_shown(shown / Path(info.path).name)} ({info.frames} frames at "
                         f"{info.fps:g} fps, x{info.speed:g} speed, {info.render_seconds:.1f} s to render)")
    return lines


def _saved_views(result, out: Path):
    """The saved run read back (so that 'show' later draws exactly the same pictures)."""
    from .simulation.scene_io import load_run
    return load_run(out)


def _cmd_run(args) -> int:
    _check_animation_args(args)
    scenario, out = _setup_run(args)
    import warnings

    from .outputs import staged_folder
    from .simulation import simulate
    from .simulation.scene_io import RunLoadError
    with warnings.catch_warnings():   # overflow on the way to a non-finite state: reported below, in one line
        warnings.simplefilter("ignore", RuntimeWarning)
        result = simulate(scenario)
    shown = _shown(out)
    div = result.metrics.get("diverged")
    if div and div["samples_kept"] == 0:
        # non-finite from the first evaluation: there is nothing to save, and the folder is left alone
        print(f"{PROG}: error: the state of vehicle {div['vehicle']!r} became non-finite at t = {div['time_s']:.6g} s, "
              f"the first evaluation; nothing was saved and {shown} was not changed", file=sys.stderr)
        return EXIT_DIVERGED
    try:
        with staged_folder(out, "run", {"scenario": scenario.name}) as stage:
            result.save(stage)
            views = _write_views(_saved_views(result, stage), stage, figure=not args.no_figure,
                                 replay=not args.no_replay, animate=args.animation_format if args.animate else None,
                                 speed=args.speed, fps=args.fps, shown=out, collision=args.collision_sphere)
    except (OSError, RunLoadError) as err:
        print(f"{PROG}: error: cannot write results to {shown}: {_one_line(err)}; nothing there was changed",
              file=sys.stderr)
        return EXIT_FAILURE
    lines = _summary_lines(result, shown)
    for line in lines[:-1] + views + lines[-1:]:
        print(line)
    div = result.metrics.get("diverged")
    if div:
        print(f"{PROG}: error: the state of vehicle {div['vehicle']!r} became non-finite at t = {div['time_s']:.6g} s; "
              f"the run stopped there and its {div['samples_kept']} samples before are saved in {shown}",
              file=sys.stderr)
        return EXIT_DIVERGED
    return EXIT_OK


# --------------------------------------------------------------------------- show / animate

def _load_saved(directory: str):
    from .simulation.scene_io import RunLoadError, load_run
    try:
        return load_run(directory)
    except RunLoadError as err:
        raise UsageError(str(err)) from err


def _cmd_show(args) -> int:
    from .outputs import staged_files
    _check_animation_args(args)
    run = _load_saved(args.dir)
    out = Path(args.dir)
    animate = args.animation_format if args.animate else None
    if animate is None:   # re-render an animation the directory already has, in its format
        animate = next((n.rsplit(".", 1)[1] for n in ANIMATION_FILES if (out / n).is_file()), None)
    try:
        with staged_files(out, "run", replaces=ANIMATION_FILES if animate else ()) as stage:
            views = _write_views(run, stage, figure=not args.no_figure, replay=not args.no_replay, animate=animate,
                                 speed=args.speed, fps=args.fps, shown=out, collision=args.collision_sphere)
    except OSError as err:
        print(f"{PROG}: error: cannot write to {out}: {_one_line(err)}; the files there are unchanged",
              file=sys.stderr)
        return EXIT_FAILURE
    if not args.no_figure and (out / "figure.png").exists():
        print(f"figure: {out / 'figure.png'}")
    for line in views:
        print(line)
    return EXIT_OK


def _cmd_animate(args) -> int:
    from .outputs import staged_files
    _check_animation_args(args)
    run = _load_saved(args.dir)
    out = Path(args.dir)
    mod = _optional_viz("animation")
    if mod is None:
        return EXIT_FAILURE
    try:
        with staged_files(out, "run", replaces=ANIMATION_FILES) as stage:   # one animation per run folder
            info = mod.save_animation(run, stage / f"animation.{args.animation_format}", fps=args.fps,
                                      show_collision=args.collision_sphere,
                                      speed=args.speed, fmt=args.animation_format)
    except OSError as err:
        print(f"{PROG}: error: cannot write to {out}: {_one_line(err)}; the earlier animation (if any) is unchanged",
              file=sys.stderr)
        return EXIT_FAILURE
    print(f"animation: {out / Path(info.path).name} ({info.frames} frames at {info.fps:g} fps, x{info.speed:g} "
          f"speed, {info.render_seconds:.1f} s to render)")
    return EXIT_OK


# --------------------------------------------------------------------------- compare

COMPARE_COLUMNS = (
    ("collided", "collided", "{}"),
    ("min_clearance_m", "min clearance [m]", "{:.3f}"),
    ("final_position_error_m", "final error [m]", "{:.2e}"),
    ("time_to_goal_s", "time to goal [s]", "{:.1f}"),
    ("saturated_fraction", "saturated", "{:.2%}"),
    ("peak_torque_N_m", "peak torque [N m]", "{:.3f}"),
    ("peak_command_rate", "peak command rate [/s]", "{:.3g}"),
    ("max_lyapunov_increase", "max V increase", "{:.3g}"),
)


def _split_values(text: str) -> list[str]:
    """Split V1,V2,... at top-level commas (not inside [...] or quotes)."""
    out, depth, quote, cur = [], 0, None, ""
    for ch in text:
        if quote:
            quote = None if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch == "[":
            depth += 1
        elif ch == "]":
            depth -= 1
        elif ch == "," and depth == 0:
            out.append(cur)
            cur = ""
            continue
        cur += ch
    out.append(cur)
    return [v.strip() for v in out if v.strip()]


def _compare_variants(args) -> list[list[str]]:
    import itertools
    axes = []
    for item in args.vary:
        if "=" not in item:
            raise UsageError(f"--vary: expected KEY=V1,V2,..., got {item!r}")
        key, values = item.split("=", 1)
        vals = _split_values(values)
        if not vals:
            raise UsageError(f"--vary {key}: no values given")
        axes.append([f"{key.strip()}={v}" for v in vals])
    return [list(base) + list(combo) for base in [args.set or []] for combo in itertools.product(*axes)]


def _cmd_compare(args) -> int:
    from .simulation import simulate

    variants = _compare_variants(args)
    scenarios = []
    for overrides in variants:      # validate every variant before running any
        ns = argparse.Namespace(scenario=args.scenario, out=None, set=overrides, writes=False)
        scenarios.append(_setup_run(ns)[0])
    header = ["variant", "vehicle"] + [title for _, title, _ in COMPARE_COLUMNS]
    rows = []
    results, labels = [], []
    out = Path(args.out) if args.out is not None else Path("runs") / f"{scenarios[0].name}-compare"
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out: {out} exists and is not a directory")
    for overrides, scenario in zip(variants, scenarios):
        result = simulate(scenario)
        label = ", ".join(o for o in overrides if o not in (args.set or [])) or "(as given)"
        results.append(result)
        labels.append(label)
        for v in result.metrics["vehicles"]:
            cells = [label, v["name"]]
            for key, _, fmt in COMPARE_COLUMNS:
                x = v.get(key)
                cells.append("n/a" if x is None else ("yes" if x is True else "no" if x is False else fmt.format(x)))
            rows.append(cells)
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    table = "\n".join(lines)
    print(table)
    if not args.no_figure:
        try:
            from .visualization.compare import save_compare_figure
            path = save_compare_figure(results, labels, out / "compare.png")
        except OSError as err:
            print(f"{PROG}: error: cannot write {out / 'compare.png'}: {_one_line(err)}", file=sys.stderr)
            return EXIT_FAILURE
        print(f"figure: {path}")
    if args.markdown:
        try:
            Path(args.markdown).write_text(table + "\n")
        except OSError as err:
            print(f"{PROG}: error: cannot write {args.markdown}: {_one_line(err)}", file=sys.stderr)
            return EXIT_FAILURE
    return EXIT_OK


# --------------------------------------------------------------------------- list

def _cmd_list(args) -> int:
    from .errors import ScenarioError
    from .scenarios import list_builtin

    try:
        items = list_builtin()
    except ScenarioError as err:
        raise UsageError(str(err)) from err
    width = max((len(name) for name, _ in items), default=0)
    for name, desc in items:
        print(f"{name:<{width}}  {_one_line(desc)}".rstrip())
    return EXIT_OK


# --------------------------------------------------------------------------- campaign / report

def _cmd_campaign(args) -> int:
    from .errors import ScenarioError

    if args.list:
        import tomllib

        from .campaign.spec import builtin_campaigns
        items = []
        for name, f in builtin_campaigns().items():
            try:
                desc = tomllib.loads(f.read_text(encoding="utf-8")).get("description", "")
            except tomllib.TOMLDecodeError:
                desc = "(invalid TOML)"
            items.append((name, str(desc)))
        width = max((len(n) for n, _ in items), default=0)
        for name, desc in items:
            print(f"{name:<{width}}  {_one_line(desc)}".rstrip())
        return EXIT_OK
    if args.spec is None:
        raise UsageError("campaign: a SPEC (built-in campaign name or .toml file) is required")
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers: must be >= 1, got {args.workers}")
    if args.scheduler is not None:
        if args.workers is not None:
            raise UsageError("--workers: not used with --scheduler (the cluster's workers run the campaign)")
        if not args.scheduler.startswith(("tcp://", "tls://")):
            raise UsageError(f"--scheduler: expected tcp://HOST:PORT, got {args.scheduler!r}")
        try:
            import distributed  # noqa: F401
        except ImportError as err:
            raise UsageError("--scheduler needs dask distributed: pip install 'gyroavoid[campaign]'") from err
    from .campaign import load_campaign, run_campaign

    try:
        spec = load_campaign(args.spec)
    except ScenarioError as err:
        prefix = f"{err.source}: " if err.source else ""
        raise UsageError(f"{prefix}{err}") from err
    if args.db is not None and not str(args.db).strip():
        raise UsageError("--db: must be a file path, got an empty string")
    db = Path(args.db) if args.db else Path("campaigns") / f"{spec.name}.sqlite"
    _check_db(db, "--db", must_exist=False)
    if args.scheduler is not None:
        _check_scheduler(args.scheduler)
    try:
        db.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        print(f"{PROG}: error: cannot create {db.parent}: {_one_line(err)}", file=sys.stderr)
        return EXIT_FAILURE
    where = f"Dask cluster {args.scheduler}" if args.scheduler else f"{args.workers or 1} local worker(s)"
    print(f"campaign {spec.name}: {len(spec.runs)} runs ({spec.n_scenes} scenes x {len(spec.methods)} methods"
          f"{'' if len(spec.runs) == spec.n_scenes * len(spec.methods) else ' x parameters'}) on {where}; "
          f"database {db}", file=sys.stderr)
    try:
        summary = run_campaign(spec, db, workers=args.workers or 1, scheduler=args.scheduler,
                               progress=not args.no_progress)
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted; the rows written so far are in {db}: run the same command to resume",
              file=sys.stderr)
        return 130
    except RuntimeError as err:
        print(f"{PROG}: error: {_one_line(err)}", file=sys.stderr)
        return EXIT_FAILURE
    except (sqlite3.DatabaseError, OSError) as err:
        print(f"{PROG}: error: {db}: {_one_line(err)}", file=sys.stderr)
        return EXIT_FAILURE
    st = ", ".join(f"{k} {v}" for k, v in sorted(summary.statuses.items()))
    rate = f" ({summary.runs_per_second:.2f} runs/s)" if summary.completed else ""
    print(f"campaign {spec.name}: {summary.completed} runs done in {summary.wall_time_s:.1f} s{rate}, "
          f"{summary.skipped} already in the database"
          f"{f', {summary.elsewhere} being run by another process on this database' if summary.elsewhere else ''}"
          f"{'; ' + st if st else ''}")
    print(f"results: {db} (gyroavoid report {db})")
    return EXIT_OK


def _check_db(db: Path, what: str, must_exist: bool) -> None:
    """A campaign database path: absent (when allowed), or a regular file holding a readable
    campaign database. Raises UsageError in one line; opens nothing for writing."""
    import os
    import stat
    try:
        st = os.stat(db)
    except FileNotFoundError:
        if must_exist:
            raise UsageError(f"{db}: no such database") from None
        return
    except OSError as err:
        raise UsageError(f"{what}: {db}: {err.strerror or err}") from None
    if not stat.S_ISREG(st.st_mode):
        raise UsageError(f"{what}: {db} exists and is not a regular file")
    if st.st_size == 0 and not must_exist:
        return
    from .campaign.storage import check_campaign_db
    problem = check_campaign_db(db)
    if problem:
        raise UsageError(f"{db}: {problem}")


def _check_scheduler(address: str, timeout: float = 3.0) -> None:
    """Refuse, within ``timeout`` seconds, a scheduler address where nothing listens."""
    import socket
    from urllib.parse import urlsplit
    try:
        u = urlsplit(address)
        host, port = u.hostname, u.port
    except ValueError as err:
        raise UsageError(f"--scheduler: {_one_line(err)}") from None
    if not host or port is None:
        raise UsageError(f"--scheduler: expected tcp://HOST:PORT, got {address!r}")
    try:
        sock = socket.create_connection((host, port), timeout=timeout)
    except OSError as err:
        raise UsageError(f"--scheduler: nothing answers at {host}:{port} within {timeout:g} s "
                         f"({_one_line(err.strerror or err)})") from None
    with sock:
        if u.scheme != "tcp":
            return
        # A Dask scheduler sends its handshake at once: an 8-byte little-endian message length first.
        import struct
        head = b""
        try:
            while len(head) < 8:
                chunk = sock.recv(8 - len(head))
                if not chunk:
                    break
                head += chunk
        except OSError:
            pass
        if len(head) < 8 or not 0 < struct.unpack("<Q", head)[0] < 1 << 26:
            raise UsageError(f"--scheduler: {host}:{port} answers but is not a Dask scheduler "
                             f"(no handshake within {timeout:g} s)")


def _cmd_report(args) -> int:
    from .campaign.report import write_report
    from .outputs import staged_folder

    db = Path(args.db)
    _check_db(db, "DB", must_exist=True)
    for w in args.with_db:
        _check_db(Path(w), "--with", must_exist=True)
    if args.rerun is not None and args.with_db:
        raise UsageError("--with: only for the report's tables, not with --rerun")
    if args.rerun is not None:
        return _rerun(db, args)
    out = _output_target(args.out if args.out is not None else db.with_name(db.stem + "-report"), "report")
    try:
        with staged_folder(out, "report", {"database": str(db)}) as stage:
            md, files = write_report(Path(db).resolve(), stage, final_dir=out,   # commands work from anywhere
                                     compare_with=tuple(Path(w).resolve() for w in args.with_db))
    except sqlite3.DatabaseError as err:
        raise UsageError(f"{db}: cannot read the database ({_one_line(err)})") from None
    except OSError as err:
        print(f"{PROG}: error: cannot write the report to {_shown(out)}: {_one_line(err)}; nothing there was changed",
              file=sys.stderr)
        return EXIT_FAILURE
    print(md)
    print(f"report: {', '.join(_shown(out / Path(f).name) for f in files)}")
    return EXIT_OK


def _rerun(db: Path, args) -> int:
    """``report DB --rerun HASH``: simulate one run of the database again, save it as a run
    directory (metrics, trajectory, figure, replay page) and say whether it reproduced the row."""
    from .campaign.report_html import find_row
    from .campaign.runner import run_from_row, run_scenario
    from .campaign.storage import read_rows
    from .simulation import simulate

    try:
        row = find_row(read_rows(db), args.rerun)
    except ValueError as err:
        raise UsageError(str(err)) from err
    out = _output_target(args.out if args.out else Path("runs") / str(row["hash"])[:12], "run")
    try:
        _, scenario = run_scenario(run_from_row(row))
    except (ValueError, KeyError, TypeError) as err:
        raise UsageError(f"--rerun {args.rerun}: the row cannot be rebuilt ({_one_line(err)})") from err
    result = simulate(scenario)
    from .outputs import staged_folder

    try:
        with staged_folder(out, "run", {"scenario": scenario.name, "database": str(db)}) as stage:
            result.save(stage)
            views = _write_views(_saved_views(result, stage), stage, figure=True, replay=True, animate=None)
    except OSError as err:
        print(f"{PROG}: error: cannot write results to {out}: {_one_line(err)}", file=sys.stderr)
        return EXIT_FAILURE
    m = result.metrics["vehicles"][0]
    was, now = row.get("min_clearance_m"), m.get("min_clearance_m")
    same = was is not None and now is not None and abs(was - now) <= 1e-9 * max(1.0, abs(was))
    print(f"run {str(row['hash'])[:12]} ({row['model']}, {row['method']}, {row['scene_kind']} seed {row['seed']}): "
          f"min clearance {_fmt(now, ' m')} (database: {_fmt(was, ' m')}{', reproduced' if same else ''})")
    for line in views:
        print(line)
    print(f"results: {out}")
    return EXIT_OK


# --------------------------------------------------------------------------- parser

def _collision_option(p) -> None:
    p.add_argument("--collision-sphere", action="store_true",
                   help="also draw each multirotor's collision sphere (dotted) in figure.png and the animation "
                        "(the replay page has it in its legend)")


def _animation_options(p) -> None:
    p.add_argument("--speed", type=float, default=1.0, metavar="X",
                   help="animation speed-up: 1 = real time (default), 4 = four times faster")
    p.add_argument("--fps", type=float, default=20.0, metavar="N", help="animation frames per second (default 20)")


class _DeprecatedAlias(argparse.Action):
    """An old spelling of an option: stores into the new option's dest and warns once."""

    def __init__(self, option_strings, dest, new: str = "", **kw):
        self.new = new
        super().__init__(option_strings, dest, **kw)

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"{PROG}: warning: {option_string} is deprecated; use {self.new}", file=sys.stderr)
        setattr(namespace, self.dest, values)


def _animation_format_option(p) -> None:
    """``--animation-format mp4|gif``, the one spelling in run, show and animate (``--format``:
    the old spelling of show and animate, kept as a deprecated alias)."""
    p.add_argument("--animation-format", choices=("mp4", "gif"), default="mp4",
                   help="animation format: mp4 (H.264) or gif (default mp4)")
    p.add_argument("--format", dest="animation_format", choices=("mp4", "gif"), action=_DeprecatedAlias,
                   new="--animation-format", help=argparse.SUPPRESS)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser; each subparser sets ``func`` to its ``_cmd_*`` function."""
    parser = argparse.ArgumentParser(
        prog=PROG, description="Gyroscopic obstacle avoidance for rigid-body vehicles in 3-D.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = sub.add_parser("run", help="simulate a scenario and save its results",
                       description="Simulate a scenario; write metrics.json, trajectory.npz and figure.png.")
    p.add_argument("scenario", metavar="SCENARIO", help="a built-in scenario name (see 'gyroavoid list') or a .toml file")
    p.add_argument("--out", metavar="DIR", default=None, help="output directory (default: runs/<scenario name>)")
    p.add_argument("--no-figure", action="store_true", help="do not draw figure.png (removes one left in DIR by an earlier run)")
    p.add_argument("--no-replay", action="store_true", help="do not write the interactive replay.html")
    p.add_argument("--animate", action="store_true", help="also write animation.mp4 (or .gif, see --animation-format)")
    _animation_format_option(p)
    _animation_options(p)
    _collision_option(p)
    p.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                   help="override a scenario field, e.g. controller.k_g=5 or vehicles[0].position=[0,0,1] (repeatable)")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("compare", help="run variants of a scenario and print a table of their metrics",
                       description="Run every combination of the --vary values and print a Markdown table.")
    p.add_argument("scenario", metavar="SCENARIO", help="a built-in scenario name or a .toml file")
    p.add_argument("--vary", metavar="KEY=V1,V2", action="append", required=True,
                   help="a field and the values to try, e.g. controller.activation=on-off,smooth (repeatable)")
    p.add_argument("--set", metavar="KEY=VALUE", action="append", default=[], help="a fixed override for every variant")
    p.add_argument("--markdown", metavar="FILE", default=None, help="also write the table to FILE")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="where compare.png goes (default runs/<scenario name>-compare)")
    p.add_argument("--no-figure", action="store_true", help="do not draw compare.png")
    p.set_defaults(func=_cmd_compare)

    p = sub.add_parser("list", help="list the built-in scenarios", description="List the built-in scenarios.")
    p.set_defaults(func=_cmd_list)

    p = sub.add_parser("show", help="re-render the figure, replay page (and animation) of a saved run",
                       description="Re-render figure.png, replay.html and, when asked or already present, the "
                                   "animation of a saved run directory, without simulating again.")
    p.add_argument("dir", metavar="DIR", help="a run directory written by 'gyroavoid run'")
    p.add_argument("--no-figure", action="store_true", help="do not draw figure.png")
    p.add_argument("--no-replay", action="store_true", help="do not write replay.html")
    p.add_argument("--animate", action="store_true", help="also write the animation (re-rendered anyway if DIR has one)")
    _animation_format_option(p)
    _animation_options(p)
    _collision_option(p)
    p.set_defaults(func=_cmd_show)

    p = sub.add_parser("animate", help="write the animation of a saved run",
                       description="Write DIR/animation.mp4 (or .gif) from a saved run directory.")
    p.add_argument("dir", metavar="DIR", help="a run directory written by 'gyroavoid run'")
    _animation_format_option(p)
    _animation_options(p)
    _collision_option(p)
    p.set_defaults(func=_cmd_animate)

    p = sub.add_parser("campaign", help="run a campaign of generated scenes x methods x seeds into a SQLite database",
                       description="Run every run of a campaign spec not yet in the database (resumable: "
                                   "rerun the same command after an interruption).")
    p.add_argument("spec", metavar="SPEC", nargs="?", default=None,
                   help="a built-in campaign name (see --list) or a campaign .toml file")
    p.add_argument("--workers", metavar="N", type=int, default=None, help="local worker processes (default 1)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", default=None,
                   help="run on this Dask distributed scheduler instead (the database stays here)")
    p.add_argument("--db", metavar="FILE", default=None, help="results database (default campaigns/<name>.sqlite)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--list", action="store_true", help="list the built-in campaigns and exit")
    p.set_defaults(func=_cmd_campaign)

    p = sub.add_parser("report", help="tables, plots and CSV of a campaign database",
                       description="Print and write (Markdown, CSV, PNG) the comparison of the methods in a "
                                   "campaign database.")
    p.add_argument("db", metavar="DB", help="a database written by 'gyroavoid campaign'")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="output directory (default <DB stem>-report beside DB; with --rerun: runs/<hash>)")
    p.add_argument("--with", dest="with_db", metavar="OTHER_DB", action="append", default=[],
                   help="another campaign database whose methods join the table of the scenes every method "
                        "solves (repeatable)")
    p.add_argument("--rerun", metavar="HASH", default=None,
                   help="simulate the run whose hash starts with HASH again and write its run directory "
                        "(figure.png, replay.html), as report.html's commands do")
    p.set_defaults(func=_cmd_report)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); return the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # usage errors (2), --help and --version (0)
        code = exc.code
        return code if isinstance(code, int) else (EXIT_OK if code is None else EXIT_USAGE)
    try:
        return args.func(args)
    except UsageError as err:
        print(f"{PROG}: error: {_one_line(err)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except Exception as err:   # a bug, not bad input: still one line (GYROAVOID_TRACEBACK=1 shows where)
        import os
        if os.environ.get("GYROAVOID_TRACEBACK"):
            raise
        print(f"{PROG}: internal error: {type(err).__name__}: {_one_line(err)[:500]} "
              "(set GYROAVOID_TRACEBACK=1 to see where; please report it)", file=sys.stderr)
        return EXIT_FAILURE


if __name__ == "__main__":
    raise SystemExit(main())
