"""The adversarial corpus of issue 14: hostile scenario files, command lines, run folders and
campaign specs, and the runner that plays each one through ``gyroavoid.cli.main``.

Each case is ``Case(id, kind, argv, setup, expect)``: ``setup(root)`` writes the inputs into a
fresh folder ``root`` (the working directory while the case runs), ``argv`` is the command
line, ``expect`` the exit codes allowed (0, 2 or 3 = divergence; never 1 or a traceback).
After the command, nothing outside the command's own outputs (``out/``, ``runs/``,
``campaigns/``, ``*-report/``, the run folder given to show/animate) may have changed.

Run by tests/test_adversarial_corpus.py in one subprocess with a memory limit (RLIMIT_AS) and
low work limits (GYROAVOID_MAX_WORK etc.), so that no case can run long or grow large.
"""
from __future__ import annotations

import io
import json
import os
import shutil
import signal
import sys
import traceback
from contextlib import redirect_stderr, redirect_stdout
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

#: work limits while the corpus runs (a case can neither run long nor allocate much)
ENV = {"GYROAVOID_MAX_WORK": "2e6", "GYROAVOID_MAX_RECORD": "2e8", "GYROAVOID_MAX_INPUT": "4e6"}
MEMORY_LIMIT = 6 * 1024**3      # RLIMIT_AS of the corpus process, bytes
WATCHDOG_S = 120                # a case still running after this is reported as hung (SIGALRM)

BASE = """
name = "base"
duration = 0.05
dt = 0.01
[[vehicles]]
name = "sat"
model = "satellite"
position = [-3.0, 0.2, 0.0]
goal = { position = [0.0, 0.0, 0.0], attitude = [1.0, 0.0, 0.0, 0.0] }
[[obstacles]]
type = "sphere"
radius = 0.5
position = [-1.5, 0.0, 0.0]
"""

FLEET = """
name = "fl"
duration = 0.05
dt = 0.01
[fleet]
count = 4
model = "satellite"
start = { kind = "grid", spacing = 3.0, center = [0.0, 0.0, 0.0] }
formation = { kind = "grid", spacing = 1.5, center = [0.0, 0.0, 0.0] }
"""

CAMPAIGN = """
name = "c"
model = "satellite"
methods = ["none"]
seeds = 1
[run]
duration = 1.0
[[scenes]]
kind = "trap"
"""

RUN_OPTS = ["--out", "out", "--no-figure", "--no-replay"]
OK, BAD, DIVERGE = 0, 2, 3


@dataclass
class Case:
    id: str
    kind: str                                   # scenario | cli | run-folder | campaign
    argv: list[str]
    setup: Callable[[Path], None] | None = None
    expect: tuple[int, ...] = (BAD,)
    outputs: tuple[str, ...] = ("out", "runs", "campaigns")   # paths the command may write
    env: dict = field(default_factory=dict)


def _write(name: str, text: str | bytes):
    def setup(root: Path):
        p = root / name
        if isinstance(text, bytes):
            p.write_bytes(text)
        else:
            p.write_text(text)
    return setup


def _vehicle_patch(patch: str) -> str:
    return BASE.replace('model = "satellite"', f'model = "satellite"\n{patch}', 1)


def _top_patch(patch: str) -> str:
    return BASE.replace('duration = 0.05\ndt = 0.01', patch, 1)


def scenario_cases() -> list[Case]:
    cases = []

    def sc(id, text, expect=(BAD,), opts=tuple(RUN_OPTS)):
        cases.append(Case(f"scenario:{id}", "scenario", ["run", "s.toml", *opts], _write("s.toml", text), expect))

    # extreme finite values (issue 14: "LinAlgError: SVD did not converge" while saving)
    for key, val in [("mass", "1e300"), ("mass", "1e-300"), ("mass", "1e9"), ("mass", "1e-9"),
                     ("thrust_max", "1e300"), ("thrust_max", "1e-300")]:
        sc(f"params.{key}={val}", _vehicle_patch(f"params = {{ {key} = {val} }}"), (OK, BAD, DIVERGE))
    for key, val in [("k_g", "1e300"), ("k_g", "1e9"), ("k_g", "1e-300"), ("v_max", "1e300"),
                     ("detection_range", "1e300"), ("detection_range", "1e-300"), ("k_x", "1e300"), ("k_v", "1e-300")]:
        sc(f"controller.{key}={val}", _vehicle_patch(f"controller = {{ {key} = {val} }}"), (OK, BAD, DIVERGE))
    for val in ("1e300", "1e9", "-1e300", "1e8"):
        sc(f"position={val}", BASE.replace("position = [-3.0, 0.2, 0.0]", f"position = [{val}, 0.2, 0.0]"),
           (OK, BAD, DIVERGE))
        sc(f"velocity={val}", _vehicle_patch(f"velocity = [{val}, 0.0, 0.0]"), (OK, BAD, DIVERGE))
        sc(f"goal={val}", BASE.replace("goal = { position = [0.0, 0.0, 0.0]", f"goal = {{ position = [{val}, 0.0, 0.0]"),
           (OK, BAD, DIVERGE))
        sc(f"angular_velocity={val}", _vehicle_patch(f"angular_velocity = [0.0, 0.0, {val}]"), (OK, BAD, DIVERGE))
    for g in ("1e300", "1e9", "-1e300"):
        sc(f"gravity={g}", BASE + f"[environment]\ngravity = [0.0, 0.0, {g}]\n", (OK, BAD, DIVERGE))
    for r in ("1e300", "1e9", "10.0"):
        sc(f"orbit_rate={r}", BASE + f"[environment]\norbit_rate = {r}\n", (OK, BAD, DIVERGE))
    sc("obstacle.radius=1e300", BASE.replace("radius = 0.5", "radius = 1e300"))
    sc("obstacle.radius=1e-300", BASE.replace("radius = 0.5", "radius = 1e-300"), (OK, BAD))
    sc("appears_at=1e300", BASE + "appears_at = 1e300\n")
    sc("appears_at=1e9 (figure)", BASE.replace("radius = 0.5", "radius = 0.5\nappears_at = 1e9"), (BAD,),
       ("--out", "out", "--no-replay"))
    sc("appears_at=0.03 (figure)", BASE.replace("radius = 0.5", "radius = 0.5\nappears_at = 0.03"), (OK,),
       ("--out", "out", "--no-replay"))
    sc("record_every=1e20", _top_patch("duration = 1.0\ndt = 0.01\nrecord_every = 100000000000000000000"))
    sc("record_every=1e9 long", _top_patch("duration = 1e7\ndt = 1e-4\nrecord_every = 1000000000"))
    sc("duration=1e7 dt=1e-4", _top_patch("duration = 1e7\ndt = 1e-4"))
    sc("substeps=1e8", _top_patch("duration = 100.0\ndt = 0.01\nsubsteps = 100000000"))
    sc("duration=1e300", _top_patch("duration = 1e300\ndt = 0.01"))
    sc("fleet 20000", FLEET.replace("count = 4", "count = 20000"))
    sc("fleet 2e9", FLEET.replace("count = 4", "count = 2000000000"))
    sc("fleet 10**30", FLEET.replace("count = 4", "count = 1000000000000000000000000000000"))
    sc("fleet count 0", FLEET.replace("count = 4", "count = 0"))
    sc("fleet count float", FLEET.replace("count = 4", "count = 4.5"))
    sc("fleet formation unknown", FLEET.replace('kind = "grid", spacing = 1.5', 'kind = "blob", spacing = 1.5'))
    sc("fleet ok", FLEET, (OK,))
    sc("goal inside obstacle", BASE.replace("goal = { position = [0.0, 0.0, 0.0]", "goal = { position = [-1.5, 0.0, 0.0]"))
    sc("starts inside obstacle", BASE.replace("position = [-3.0, 0.2, 0.0]", "position = [-1.5, 0.0, 0.0]"))
    sc("negative mass", _vehicle_patch("params = { mass = -1.0 }"))
    sc("nan", _vehicle_patch("params = { mass = nan }"))
    sc("inf", _vehicle_patch("params = { mass = inf }"))
    sc("int too big for float", _vehicle_patch("params = { mass = " + "9" * 400 + " }"))
    sc("empty file", "")
    sc("binary garbage", bytes(range(256)) * 4)
    sc("invalid utf-8", b"name = \"\xff\xfe\"\n")
    sc("deep nesting", "x = " + "[" * 100_000 + "]" * 100_000 + "\n")
    sc("deep inline tables", "x = " + "{a=" * 5000 + "1" + "}" * 5000 + "\n")
    sc("huge name", BASE.replace('name = "base"', 'name = "' + "a" * 100_000 + '"'), (OK, BAD))
    sc("name with slash", BASE.replace('name = "base"', 'name = "../../escape"'))
    sc("unknown key", BASE + "frobnicate = 1\n")
    sc("string for number", BASE.replace("radius = 0.5", 'radius = "0.5"'))
    sc("date for number", BASE.replace("radius = 0.5", "radius = 1979-05-27"))
    sc("vehicles as table", BASE.replace("[[vehicles]]", "[vehicles]"))
    sc("zero quaternion", _vehicle_patch("attitude = [0.0, 0.0, 0.0, 0.0]"))
    sc("non-unit quaternion", _vehicle_patch("attitude = [2.0, 0.0, 0.0, 0.0]"))
    sc("duplicate names", BASE + BASE[BASE.index("[[vehicles]]"):BASE.index("[[obstacles]]")].replace(
        "[-3.0, 0.2, 0.0]", "[-3.0, 3.0, 0.0]"))
    sc("dt > duration", _top_patch("duration = 0.01\ndt = 0.02"))
    sc("dt not dividing", _top_patch("duration = 0.05\ndt = 0.03"))
    sc("substeps 0", _top_patch("duration = 0.05\ndt = 0.01\nsubsteps = 0"))
    sc("record_every 0", _top_patch("duration = 0.05\ndt = 0.01\nrecord_every = 0"))
    sc("record_every negative", _top_patch("duration = 0.05\ndt = 0.01\nrecord_every = -5"))
    sc("controller type unknown", _vehicle_patch('controller = { type = "magic" }'))
    sc("model unknown", BASE.replace('model = "satellite"', 'model = "zeppelin"'))
    sc("shape type unknown", BASE.replace('type = "sphere"', 'type = "torus"'))
    sc("convex 3 points", BASE.replace('type = "sphere"\nradius = 0.5', 'type = "convex"\npoints = [[0,0,0],[1,0,0],[0,1,0]]'))
    sc("convex coplanar", BASE.replace('type = "sphere"\nradius = 0.5',
                                       'type = "convex"\npoints = [[0,0,0],[1,0,0],[0,1,0],[1,1,0]]'), (OK, BAD))
    sc("box negative", BASE.replace('type = "sphere"\nradius = 0.5', 'type = "box"\nsize = [1.0, -1.0, 1.0]'))
    sc("box 1e300", BASE.replace('type = "sphere"\nradius = 0.5', 'type = "box"\nsize = [1.0, 1e300, 1.0]'))
    sc("missing radius", BASE.replace("radius = 0.5\n", ""))
    sc("latching bad", BASE + "[latching]\ncapture_distance = -1.0\n")
    sc("latching unknown key", BASE + "[latching]\nfoo = 1.0\n")
    sc("sensor fov bad", _vehicle_patch("sensor = { fov_deg = 1e300 }"))
    sc("sensor rate nan", _vehicle_patch("sensor = { rate_hz = nan }"))
    sc("guarantee impossible", _vehicle_patch("guarantee = { a_max = 1e-300, speed = 1e300, d_safe = 1.0 }"))
    sc("reference empty", _vehicle_patch('reference = { kind = "waypoints", points = [], times = [] }'))
    sc("both gravity and orbit", BASE + "[environment]\ngravity = [0.0, 0.0, -9.81]\norbit_rate = 0.001\n")
    sc("goal tolerance negative", BASE.replace("attitude = [1.0, 0.0, 0.0, 0.0] }",
                                               "attitude = [1.0, 0.0, 0.0, 0.0], tolerance = -1.0 }"))
    sc("too many obstacles", BASE + "".join(f"[[obstacles]]\ntype = \"sphere\"\nradius = 0.01\nposition = [{i}.0, 50.0, 0.0]\n"
                                            for i in range(20001)))
    sc("quadrotor extreme rotor", BASE.replace('model = "satellite"', 'model = "quadrotor"\nparams = { arm_length = 1e300 }')
       .replace(", attitude = [1.0, 0.0, 0.0, 0.0]", ""), (BAD,))
    sc("diverging satellite", _vehicle_patch("params = { mass = 1e-9, inertia = [1e-9, 1e-9, 1e-9] }\n"
                                             "controller = { k_x = 1e9, k_v = 1e9 }"), (OK, BAD, DIVERGE))

    def dir_setup(root: Path):
        (root / "s.toml").mkdir()
    cases.append(Case("scenario:is a directory", "scenario", ["run", "s.toml", *RUN_OPTS], dir_setup))

    def devzero(root: Path):
        (root / "s.toml").symlink_to("/dev/zero")
    cases.append(Case("scenario:link to /dev/zero", "scenario", ["run", "s.toml", *RUN_OPTS], devzero))
    cases.append(Case("scenario:/dev/zero", "scenario", ["run", "/dev/zero", *RUN_OPTS]))

    def fifo(root: Path):
        os.mkfifo(root / "s.toml")
    cases.append(Case("scenario:fifo", "scenario", ["run", "s.toml", *RUN_OPTS], fifo))
    cases.append(Case("scenario:fifo with --set", "scenario", ["run", "s.toml", *RUN_OPTS, "--set", "dt=0.01"], fifo))
    cases.append(Case("scenario:over the input size", "scenario", ["run", "s.toml", *RUN_OPTS],
                      _write("s.toml", "# " + "x" * 5_000_000 + "\n" + BASE)))
    return cases


def cli_cases() -> list[Case]:
    base = _write("s.toml", BASE)
    fleet = _write("f.toml", FLEET)

    def with_file_out(root: Path):
        base(root)
        (root / "out").write_text("a file")

    def with_foreign_out(root: Path):
        base(root)
        (root / "out").mkdir()
        (root / "out" / "notes.txt").write_text("mine")

    def cwd_views(root: Path):
        base(root)
        for n in ("figure.png", "replay.html", "animation.mp4"):
            (root / n).write_bytes(b"mine")

    c = [
        Case("cli:--out ''", "cli", ["run", "s.toml", "--out", "", "--no-figure", "--no-replay"], cwd_views),
        Case("cli:--out .", "cli", ["run", "s.toml", "--out", ".", "--no-figure", "--no-replay"], cwd_views),
        Case("cli:--out ..", "cli", ["run", "s.toml", "--out", "..", "--no-figure", "--no-replay"], base),
        Case("cli:--out /", "cli", ["run", "s.toml", "--out", "/", "--no-figure", "--no-replay"], base),
        Case("cli:--out is a file", "cli", ["run", "s.toml", *RUN_OPTS], with_file_out),
        Case("cli:--out holds other files", "cli", ["run", "s.toml", *RUN_OPTS], with_foreign_out),
        Case("cli:--set name=X", "cli", ["run", "s.toml", *RUN_OPTS, "--set", "name=renamed"], base, (OK,)),
        Case("cli:--set no =", "cli", ["run", "s.toml", *RUN_OPTS, "--set", "garbage"], base),
        Case("cli:--set empty key", "cli", ["run", "s.toml", *RUN_OPTS, "--set", "=1"], base),
        Case("cli:--set unknown key", "cli", ["run", "s.toml", *RUN_OPTS, "--set", "controller.nope=1"], base),
        Case("cli:--set missing vehicle", "cli", ["run", "s.toml", *RUN_OPTS, "--set", "vehicles[9].position=[0,0,0]"], base),
        Case("cli:--set position on a fleet", "cli", ["run", "f.toml", *RUN_OPTS, "--set", "position=[0,0,1]"], fleet),
        Case("cli:--set controller on a fleet", "cli", ["run", "f.toml", *RUN_OPTS, "--set", "controller.k_g=7.0"], fleet,
             (OK,)),
        Case("cli:--set k_g=nan", "cli", ["run", "s.toml", *RUN_OPTS, "--set", "controller.k_g=nan"], base),
        Case("cli:--set duration=1e300", "cli", ["run", "s.toml", *RUN_OPTS, "--set", "duration=1e300"], base),
        Case("cli:--set dt=-1", "cli", ["run", "s.toml", *RUN_OPTS, "--set", "dt=-1"], base),
        Case("cli:--set deep value", "cli", ["run", "s.toml", *RUN_OPTS, "--set", "dt=" + "[" * 50_000 + "]" * 50_000],
             base),
        Case("cli:--set inside a number", "cli", ["run", "s.toml", *RUN_OPTS, "--set", "dt.x=1"], base),
        Case("cli:--speed -1", "cli", ["run", "s.toml", *RUN_OPTS, "--animate", "--speed", "-1"], base),
        Case("cli:--speed nan", "cli", ["run", "s.toml", *RUN_OPTS, "--speed", "nan"], base),
        Case("cli:--fps inf", "cli", ["run", "s.toml", *RUN_OPTS, "--fps", "inf"], base),
        Case("cli:--fps 1000", "cli", ["run", "s.toml", *RUN_OPTS, "--fps", "1000"], base),
        Case("cli:--fps word", "cli", ["run", "s.toml", *RUN_OPTS, "--fps", "fast"], base),
        Case("cli:unknown scenario", "cli", ["run", "no-such-scenario", *RUN_OPTS]),
        Case("cli:show missing", "cli", ["show", "nowhere"]),
        Case("cli:show a file", "cli", ["show", "s.toml"], base),
        Case("cli:animate a file", "cli", ["animate", "s.toml"], base),
        Case("cli:animate empty dir", "cli", ["animate", "d"], lambda r: (r / "d").mkdir()),
        Case("cli:compare no =", "cli", ["compare", "s.toml", "--vary", "k_g"], base),
        Case("cli:compare no values", "cli", ["compare", "s.toml", "--vary", "controller.k_g="], base),
        Case("cli:compare bad value", "cli", ["compare", "s.toml", "--vary", "controller.k_g=1,nan"], base),
        Case("cli:compare fleet", "cli", ["compare", "f.toml", "--vary", "controller.k_g=0.001,1000"], fleet, (OK,)),
        Case("cli:campaign --workers 0", "cli", ["campaign", "c.toml", "--workers", "0"], _write("c.toml", CAMPAIGN)),
        Case("cli:campaign --workers -3", "cli", ["campaign", "c.toml", "--workers", "-3"], _write("c.toml", CAMPAIGN)),
        Case("cli:campaign --scheduler no scheme", "cli", ["campaign", "c.toml", "--scheduler", "localhost:8786"],
             _write("c.toml", CAMPAIGN)),
        Case("cli:campaign --scheduler closed port", "cli",
             ["campaign", "c.toml", "--scheduler", "tcp://127.0.0.1:1", "--db", "c.sqlite"], _write("c.toml", CAMPAIGN)),
        Case("cli:campaign --scheduler no port", "cli", ["campaign", "c.toml", "--scheduler", "tcp://127.0.0.1"],
             _write("c.toml", CAMPAIGN)),
        Case("cli:campaign --db ''", "cli", ["campaign", "c.toml", "--db", ""], _write("c.toml", CAMPAIGN)),
        Case("cli:campaign no spec", "cli", ["campaign"]),
        Case("cli:report missing", "cli", ["report", "missing.sqlite"]),
        Case("cli:report text file", "cli", ["report", "j.sqlite"], _write("j.sqlite", "not a database")),
        Case("cli:report --out ''", "cli", ["report", "j.sqlite", "--out", ""], _write("j.sqlite", "x")),
        Case("cli:unknown command", "cli", ["frobnicate"]),
        Case("cli:no command", "cli", []),
        Case("cli:run --bogus", "cli", ["run", "s.toml", "--bogus"], base),
        Case("cli:--version", "cli", ["--version"], expect=(OK,)),
        Case("cli:list", "cli", ["list"], expect=(OK,)),
        Case("cli:campaign --list", "cli", ["campaign", "--list"], expect=(OK,)),
        Case("cli:nul byte path", "cli", ["run", "a\0b.toml", *RUN_OPTS]),
        Case("cli:very long path", "cli", ["run", "x" * 5000 + ".toml", *RUN_OPTS]),
    ]
    return c


# ----------------------------------------------------------------------------- run folders

def _run_folder_case(id, tamper, argv=("show", "run", "--no-replay"), expect=(BAD,)):
    def setup(root: Path):
        shutil.copytree(os.environ["CORPUS_BASE_RUN"], root / "run", symlinks=True)
        tamper(root / "run")
    return Case(f"run-folder:{id}", "run-folder", list(argv), setup, expect, outputs=("run",))


def _json_edit(name, fn):
    def tamper(d: Path):
        data = json.loads((d / name).read_text())
        fn(data)
        (d / name).write_text(json.dumps(data))
    return tamper


def _npz_edit(fn):
    def tamper(d: Path):
        with np.load(d / "trajectory.npz", allow_pickle=False) as z:
            arr = {k: z[k] for k in z.files}
        fn(arr)
        np.savez_compressed(d / "trajectory.npz", **arr)
    return tamper


def _set(path, value):
    def fn(data):
        target = data
        for k in path[:-1]:
            target = target[k]
        target[path[-1]] = value
    return fn


def run_folder_cases() -> list[Case]:
    c = []

    def rf(id, tamper, **kw):
        c.append(_run_folder_case(id, tamper, **kw))

    rf("untouched", lambda d: None, expect=(OK,))
    rf("untouched animate gif", lambda d: None, argv=("animate", "run", "--format", "gif", "--fps", "2"), expect=(OK,))
    rf("metrics string for number", _json_edit("metrics.json", _set(["vehicles", 0, "min_clearance_m"], "far")))
    rf("metrics string duration", _json_edit("metrics.json", _set(["duration_s"], "long")))
    rf("metrics collided string", _json_edit("metrics.json", _set(["vehicles", 0, "collided"], "yes")))
    rf("metrics vehicles not a list", _json_edit("metrics.json", _set(["vehicles"], 5)))
    rf("metrics not an object", lambda d: (d / "metrics.json").write_text("[1, 2]"))
    rf("metrics invalid json", lambda d: (d / "metrics.json").write_text("{nope"))
    rf("metrics deep nesting", lambda d: (d / "metrics.json").write_text("[" * 100_000 + "]" * 100_000))
    rf("metrics link to /dev/zero", lambda d: ((d / "metrics.json").unlink(), (d / "metrics.json").symlink_to("/dev/zero")))
    rf("scene NaN attitude", _json_edit("scene.json", _set(["vehicles", 0, "attitude"], [[float("nan")] * 3] * 3)))
    rf("scene zero attitude", _json_edit("scene.json", _set(["vehicles", 0, "attitude"], [[0.0] * 3] * 3)))
    rf("scene deep nesting", lambda d: (d / "scene.json").write_text('{"format": ' + "[" * 100_000 + "]" * 100_000 + "}"))
    rf("scene not an object", lambda d: (d / "scene.json").write_text('"hello"'))
    rf("scene no vehicles", _json_edit("scene.json", _set(["vehicles"], [])))
    rf("scene missing vehicles", _json_edit("scene.json", lambda s: s.pop("vehicles")))
    rf("scene wrong format", _json_edit("scene.json", _set(["format"], "other")))
    rf("scene future version", _json_edit("scene.json", _set(["version"], 99)))
    rf("scene string version", _json_edit("scene.json", _set(["version"], "one")))
    rf("scene radius string", _json_edit("scene.json", _set(["obstacles", 0, "shape", "radius"], "big")))
    rf("scene radius negative", _json_edit("scene.json", _set(["obstacles", 0, "shape", "radius"], -1.0)))
    rf("scene radius 1e300", _json_edit("scene.json", _set(["obstacles", 0, "shape", "radius"], 1e300)))
    rf("scene appears_at 1e300", _json_edit("scene.json", _set(["obstacles", 0, "appears_at"], 1e300)))
    rf("scene appears_at 1e9", _json_edit("scene.json", _set(["obstacles", 0, "appears_at"], 1e9)))
    rf("scene shape unknown", _json_edit("scene.json", _set(["obstacles", 0, "shape", "type"], "torus")))
    rf("scene n_controls huge", _json_edit("scene.json", _set(["vehicles", 0, "n_controls"], 10**9)))
    rf("scene detection_range nan", _json_edit("scene.json", _set(["vehicles", 0, "detection_range"], float("nan"))))
    rf("scene 25000 obstacles", _json_edit("scene.json", lambda s: s.__setitem__("obstacles", s["obstacles"] * 25000)))
    rf("scene over the input size", lambda d: (d / "scene.json").write_text(" " * 5_000_000 + (d / "scene.json").read_text()))
    rf("scene missing", lambda d: (d / "scene.json").unlink())
    rf("trajectory missing", lambda d: (d / "trajectory.npz").unlink())
    rf("trajectory not a zip", lambda d: (d / "trajectory.npz").write_bytes(b"PK\x03\x04garbage"))
    rf("trajectory empty file", lambda d: (d / "trajectory.npz").write_bytes(b""))
    rf("trajectory fifo", lambda d: ((d / "trajectory.npz").unlink(), os.mkfifo(d / "trajectory.npz")))
    rf("trajectory short arrays", _npz_edit(lambda a: a.__setitem__("position", a["position"][:2])))
    rf("trajectory empty arrays", _npz_edit(lambda a: [a.__setitem__(k, a[k][:0]) for k in list(a)
                                                       if k not in ("controls_count", "vehicle_names")]))
    rf("trajectory all NaN", _npz_edit(lambda a: [a.__setitem__(k, np.full_like(a[k], np.nan)) for k in
                                                  ("position", "velocity", "quaternion")]))
    rf("trajectory inf positions", _npz_edit(lambda a: a["position"].__setitem__((0, 0, 0), np.inf)))
    rf("trajectory string arrays", _npz_edit(lambda a: a.__setitem__("position", a["position"].astype(str))))
    rf("trajectory int t", _npz_edit(lambda a: a.__setitem__("t", np.arange(len(a["t"])).astype(np.int64))))
    rf("trajectory complex", _npz_edit(lambda a: a.__setitem__("velocity", a["velocity"].astype(complex))))
    rf("trajectory zero quaternions", _npz_edit(lambda a: a.__setitem__("quaternion", np.zeros_like(a["quaternion"]))))
    rf("trajectory t decreasing", _npz_edit(lambda a: a.__setitem__("t", a["t"][::-1].copy())))
    rf("trajectory two vehicles", _npz_edit(lambda a: [a.__setitem__(k, np.concatenate([a[k], a[k]], axis=1))
                                                       for k in ("position", "velocity", "quaternion",
                                                                 "angular_velocity", "clearance", "controls", "force",
                                                                 "torque", "avoidance_weight", "lyapunov")]))
    rf("trajectory missing array", _npz_edit(lambda a: a.pop("lyapunov")))
    rf("trajectory 2-D controls", _npz_edit(lambda a: a.__setitem__("controls", a["controls"][:, :, 0])))

    def bomb(d: Path):          # a small file that declares a huge array (the header is checked first)
        import zipfile
        with np.load(d / "trajectory.npz", allow_pickle=False) as z:
            arr = {k: z[k] for k in z.files}
        with zipfile.ZipFile(d / "trajectory.npz", "w", zipfile.ZIP_DEFLATED) as zf:
            for k, a in arr.items():
                buf = io.BytesIO()
                if k == "position":
                    np.lib.format.write_array_header_1_0(buf, {"descr": "<f8", "fortran_order": False,
                                                               "shape": (10**9, 1, 3)})
                    buf.write(b"\x00" * 1000)
                else:
                    np.save(buf, a)
                zf.writestr(k + ".npy", buf.getvalue())
    rf("trajectory declares 24 GB", bomb)

    def inflating(d: Path):     # an extra member the loader never reads
        import zipfile
        with zipfile.ZipFile(d / "trajectory.npz", "a", zipfile.ZIP_DEFLATED) as zf:
            with zf.open("padding.npy", "w", force_zip64=True) as fh:
                for _ in range(20):
                    fh.write(b"\x00" * 1_000_000)
            info = zf.getinfo("position.npy")
        del info
    rf("trajectory zip padding (not an array we read)", inflating, expect=(OK,))

    def pickle_npz(d: Path):
        with np.load(d / "trajectory.npz", allow_pickle=False) as z:
            arr = {k: z[k] for k in z.files}
        arr["position"] = np.array([{"evil": 1}], dtype=object)
        np.savez(d / "trajectory.npz", **arr)
    rf("trajectory pickled object array", pickle_npz)

    victim_text = "precious"

    def plant(d: Path):
        (d.parent / "victim.txt").write_text(victim_text)
        for n in ("figure.png", "replay.html", "animation.gif", "gyroavoid-output.json"):
            (d / n).unlink(missing_ok=True)
            (d / n).symlink_to(d.parent / "victim.txt")
    rf("planted links (show)", plant, argv=("show", "run"), expect=(OK,))
    rf("planted links (animate)", plant, argv=("animate", "run", "--format", "gif", "--fps", "2"), expect=(OK,))

    return c


# ----------------------------------------------------------------------------- campaigns

def campaign_cases() -> list[Case]:
    c = []

    def cc(id, text, expect=(BAD,), extra=()):
        c.append(Case(f"campaign:{id}", "campaign", ["campaign", "c.toml", "--db", "c.sqlite", "--no-progress", *extra],
                      _write("c.toml", text), expect, outputs=("campaigns", "c.sqlite", "c.sqlite-wal",
                                                               "c.sqlite-shm")))

    for name in ("../../x", "/abs/x", ".hidden", "a/b", "", "a\\b", "con:"):
        c.append(Case(f"campaign:name {name!r}", "campaign", ["campaign", "c.toml", "--no-progress"],
                      _write("c.toml", CAMPAIGN.replace('name = "c"', f"name = {json.dumps(name)}"))))
    cc("seeds 1e18", CAMPAIGN.replace("seeds = 1", "seeds = 1000000000000000000"))
    cc("seeds 4e6", CAMPAIGN.replace("seeds = 1", "seeds = 4000000"))
    cc("seeds table 4e6", CAMPAIGN.replace("seeds = 1", "seeds = { start = 0, count = 4000000 }"))
    cc("seeds negative", CAMPAIGN.replace("seeds = 1", "seeds = -1"))
    cc("seeds repeated", CAMPAIGN.replace("seeds = 1", "seeds = [1, 1]"))
    for expr in ("9 ** 9 ** 10", "2 ** 100000", "10 ** 400", "1e308 * 10", "(" * 300 + "1" + ")" * 300,
                 "1 + " * 400 + "1", "().__class__", "__import__('os')", "lambda: 1", "params.mass if 1 else 2",
                 "[1] * 10**9", "'a' * 10", "sqrt(-1)", "1 / 0", "seed ** seed ** seed"):
        cc(f"expr {expr[:30]!r}", CAMPAIGN + f"\n[params]\nmass = {{ expr = {json.dumps(expr)} }}\n")
    cc("expr over the length", CAMPAIGN + "\n[params]\nmass = { expr = \"" + "1" * 5000 + "\" }\n")
    cc("huge grid", CAMPAIGN.replace('kind = "trap"', 'kind = "trap"\n[scenes.params]\n'
                                    'mass = { grid = [' + ", ".join(str(10.0 + i) for i in range(1000)) + '] }')
       .replace("seeds = 1", "seeds = 300"))
    cc("run duration 1e9", CAMPAIGN.replace("duration = 1.0", "duration = 1e9"))
    cc("run duration nan", CAMPAIGN.replace("duration = 1.0", "duration = nan"))
    cc("methods empty", CAMPAIGN.replace('methods = ["none"]', "methods = []"))
    cc("method unknown", CAMPAIGN.replace('methods = ["none"]', 'methods = ["magic"]'))
    cc("model unknown", CAMPAIGN.replace('model = "satellite"', 'model = "zeppelin"'))
    cc("scene kind unknown", CAMPAIGN.replace('kind = "trap"', 'kind = "maze"'))
    cc("invalid TOML", "name = [")
    cc("deep TOML", "x = " + "[" * 100_000 + "]" * 100_000)
    cc("binary", bytes(range(256)))

    def corrupt(root: Path):
        _write("c.toml", CAMPAIGN)(root)
        (root / "c.sqlite").write_bytes(b"SQLite format 3\x00" + os.urandom(4000))
    c.append(Case("campaign:corrupt database", "campaign", ["campaign", "c.toml", "--db", "c.sqlite"], corrupt))
    c.append(Case("campaign:report corrupt database", "campaign", ["report", "c.sqlite"], corrupt))

    def truncated(root: Path):
        import sqlite3
        _write("c.toml", CAMPAIGN)(root)
        conn = sqlite3.connect(root / "full.sqlite")
        conn.execute("CREATE TABLE runs (hash TEXT PRIMARY KEY, x TEXT)")
        conn.executemany("INSERT INTO runs VALUES (?, ?)", [(str(i), "y" * 400) for i in range(400)])
        conn.commit()
        conn.close()
        data = (root / "full.sqlite").read_bytes()
        (root / "c.sqlite").write_bytes(data[: len(data) // 3])
        (root / "full.sqlite").unlink()
    c.append(Case("campaign:truncated database", "campaign", ["campaign", "c.toml", "--db", "c.sqlite"], truncated))
    c.append(Case("campaign:report truncated database", "campaign", ["report", "c.sqlite"], truncated))

    def db_dir(root: Path):
        _write("c.toml", CAMPAIGN)(root)
        (root / "c.sqlite").mkdir()
    c.append(Case("campaign:database is a folder", "campaign", ["campaign", "c.toml", "--db", "c.sqlite"], db_dir))
    c.append(Case("campaign:report a folder", "campaign", ["report", "c.sqlite"], db_dir))

    def fifo(root: Path):
        os.mkfifo(root / "c.toml")
    c.append(Case("campaign:spec is a fifo", "campaign", ["campaign", "c.toml"], fifo))
    c.append(Case("campaign:spec /dev/zero", "campaign", ["campaign", "/dev/zero"]))
    return c


def all_cases() -> list[Case]:
    return scenario_cases() + cli_cases() + run_folder_cases() + campaign_cases()


# ----------------------------------------------------------------------------- the runner

def _snapshot(root: Path, skip: tuple[str, ...]) -> dict:
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        rel_dir = Path(dirpath).relative_to(root)
        if rel_dir.parts and (rel_dir.parts[0] in skip or rel_dir.parts[0].endswith("-report")
                              or rel_dir.parts[0].startswith(".")):
            dirnames[:] = []
            continue
        for n in dirnames + filenames:
            rel = rel_dir / n
            if rel.parts[0] in skip or rel.parts[0].endswith("-report") or rel.parts[0].startswith("."):
                continue
            p = root / rel
            if p.is_symlink():
                out[str(rel)] = ("link", os.readlink(p))
            elif p.is_file():
                out[str(rel)] = ("file", p.read_bytes())
            elif p.is_dir():
                out[str(rel)] = ("dir", None)
            else:
                out[str(rel)] = ("special", None)
    return out


class _Hung(Exception):
    pass


def run_case(case: Case, root: Path) -> dict:
    from gyroavoid.cli import main
    root.mkdir(parents=True)
    if case.setup:
        case.setup(root)
    before = _snapshot(root, case.outputs)
    leftovers_before = {p.name for p in root.iterdir() if p.name.startswith(".")}
    old_cwd = os.getcwd()
    os.chdir(root)
    out, err = io.StringIO(), io.StringIO()
    old_env = {k: os.environ.get(k) for k in case.env}
    os.environ.update(case.env)

    def alarm(signum, frame):
        raise _Hung()
    signal.signal(signal.SIGALRM, alarm)
    signal.alarm(WATCHDOG_S)
    try:
        with redirect_stdout(out), redirect_stderr(err):
            code = main(list(case.argv))
    except _Hung:
        code = "hung"
    except BaseException as exc:     # anything escaping main is a failure of the case
        code = f"raised {type(exc).__name__}"
        err.write(traceback.format_exc())
    finally:
        signal.alarm(0)
        os.chdir(old_cwd)
        for k, v in old_env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    after = _snapshot(root, case.outputs)
    changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
    leftovers = sorted({p.name for p in root.iterdir() if p.name.startswith(".")} - leftovers_before)
    return {"id": case.id, "kind": case.kind, "code": code, "expect": list(case.expect), "stderr": err.getvalue()[:6000],
            "stdout": out.getvalue()[-1000:], "changed": changed, "leftovers": leftovers}


def main(out_json: str, workdir: str) -> None:
    os.environ.update(ENV)
    work = Path(workdir)
    base_dir = work / "_base"
    base_dir.mkdir(parents=True)
    (base_dir / "s.toml").write_text(BASE.replace("duration = 0.05", "duration = 0.3"))
    from gyroavoid.cli import main as cli_main
    with redirect_stdout(io.StringIO()):
        assert cli_main(["run", str(base_dir / "s.toml"), "--out", str(base_dir / "run"), "--no-replay"]) == 0
    os.environ["CORPUS_BASE_RUN"] = str(base_dir / "run")
    results = []
    for i, case in enumerate(all_cases()):
        results.append(run_case(case, work / f"case{i:03d}"))
    import resource
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    Path(out_json).write_text(json.dumps({"results": results, "peak_rss_bytes": peak}))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
