"""What a saved run needs to be drawn again: ``scene.json`` and :func:`load_run`.

A run directory holds ``trajectory.npz`` and ``metrics.json`` (:meth:`SimulationResult.save`)
and ``scene.json``, written here: the scenario's name and description, its obstacles (shape
type and parameters, pose, ``appears_at``, name) and vehicles (name, model, shape, start,
goal, detection range, actuator count, unit and limits). :func:`load_run` reads the three
files back into a :class:`SavedRun` with the attributes the renderers use, so the figure,
the animation and the replay page can be made again without simulating (``gyroavoid show``).

:func:`describe_scenario` turns a live :class:`~gyroavoid.simulation.Scenario` into the same
lightweight :class:`Scene`; renderers call :func:`as_scene` and accept either.

``scene.json`` layout (version 1; lengths m, times s, rotations as 3 × 3 row-major lists)::

    {"format": "gyroavoid-scene", "version": 1, "name": ..., "description": ...,
     "duration": ..., "dt": ...,
     "obstacles": [{"name", "shape": {"type": "sphere", "radius": ...}, "position", "attitude",
                    "appears_at"}, ...],
     "vehicles": [{"name", "model", "shape", "position", "attitude",
                   "goal": {"position", "attitude" (or null), "tolerance"},
                   "detection_range", "fully_actuated", "n_controls",
                   "control_name", "control_unit", "control_limits" ([lo, hi] or null),
                   "rotor_positions" ((n, 3) body frame, m, or absent), "rotor_radius" (m, or absent)}, ...]}

A multirotor's rotor positions come from its parameters (``params.rotor_positions`` when the
model has it, else the "+" layout of eq. (15) at ``params.arm``); a file without them that
describes a ``quadrotor`` gets the "+" layout sized from its bounding sphere (arm 0.63 r,
rotor radius 0.37 r: the default parameters' proportions).
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from ..geometry.shapes import Box, Capsule, ConvexHull, Cylinder, Ellipsoid, Shape, Sphere
from .display import RichDisplay

__all__ = ["Scene", "SceneVehicle", "SceneObstacle", "SceneGoal", "SavedRun", "RunLoadError",
           "describe_scenario", "as_scene", "scene_to_dict", "scene_from_dict", "write_scene", "load_run",
           "SCENE_FILE", "SCENE_FORMAT", "SCENE_VERSION", "plus_rotor_layout"]

SCENE_FILE = "scene.json"
SCENE_FORMAT = "gyroavoid-scene"
SCENE_VERSION = 1


class RunLoadError(ValueError):
    """A run directory that cannot be read (missing or malformed files); the message says which."""


# ----------------------------------------------------------------------------- the scene


@dataclass(frozen=True, eq=False)
class SceneGoal:
    position: np.ndarray                 # (3,) m
    attitude: np.ndarray | None = None   # (3, 3) or None
    tolerance: float = 0.05              # m


@dataclass(frozen=True, eq=False)
class SceneObstacle:
    shape: Shape
    position: np.ndarray                 # (3,) m
    attitude: np.ndarray                 # (3, 3), local → world
    appears_at: float = 0.0              # s
    name: str = ""


@dataclass(frozen=True, eq=False)
class SceneVehicle:
    """What drawing a vehicle needs. ``controller.detection_range`` mirrors VehicleSpec's."""

    name: str
    model: str
    shape: Shape
    position: np.ndarray                 # initial position (3,), m
    attitude: np.ndarray                 # initial attitude (3, 3)
    goal: SceneGoal
    detection_range: float               # m
    fully_actuated: bool
    n_controls: int
    control_name: str                    # "thrust", "rotor speed", ...
    control_unit: str                    # "N", "rad/s", ...
    control_limits: tuple[float, float] | None = None
    rotor_positions: np.ndarray | None = None   # (n, 3) body frame, m; None: not a multirotor
    rotor_radius: float | None = None           # m

    @property
    def controller(self):
        return SimpleNamespace(detection_range=self.detection_range)


@dataclass(frozen=True, eq=False)
class Scene:
    name: str
    vehicles: tuple[SceneVehicle, ...]
    obstacles: tuple[SceneObstacle, ...] = ()
    description: str = ""
    duration: float | None = None        # s
    dt: float | None = None              # s


def _control_info(params) -> dict:
    """Actuator count, name, unit and limits of a vehicle parameter set."""
    if getattr(params, "fully_actuated", True):
        n = int(np.asarray(params.allocation_matrix()).shape[1])
        bounds = params.thrust_bounds() if hasattr(params, "thrust_bounds") else None
        # per-thruster bounds: the widest range (the plot's axis limits)
        limits = (float(np.min(bounds[0])), float(np.max(bounds[1]))) if bounds is not None else None
        return dict(fully_actuated=True, n_controls=n, control_name="thrust", control_unit="N",
                    control_limits=limits)
    lo, hi = getattr(params, "rotor_speed_min", None), getattr(params, "rotor_speed_max", None)
    return dict(fully_actuated=False, n_controls=4, control_name="rotor speed", control_unit="rad/s",
                control_limits=(float(lo), float(hi)) if lo is not None and hi is not None else None)


def plus_rotor_layout(arm: float) -> np.ndarray:
    a = float(arm)   # rotor 1 on body +x, 2 on -y, 3 on -x, 4 on +y (dynamics/rotor_mixer.py)
    return np.array([[a, 0.0, 0.0], [0.0, -a, 0.0], [-a, 0.0, 0.0], [0.0, a, 0.0]])


def _rotor_info(params) -> dict:
    """Rotor positions (n, 3) m and radius m of a multirotor parameter set; {} for other models."""
    pos = getattr(params, "rotor_positions", None)
    if pos is None and getattr(params, "fully_actuated", True) is False and hasattr(params, "arm"):
        pos = plus_rotor_layout(params.arm)
    if pos is None:
        return {}
    rr = getattr(params, "rotor_radius", None)
    return dict(rotor_positions=np.asarray(pos, float).reshape(-1, 3), rotor_radius=None if rr is None else float(rr))


def describe_scenario(scenario) -> Scene:
    """The drawing description of a live :class:`~gyroavoid.simulation.Scenario`."""
    vehicles = []
    for v in scenario.vehicles:
        vehicles.append(SceneVehicle(
            name=v.name, model=str(getattr(v.params, "model_name", type(v.params).__name__)), shape=v.shape,
            position=np.asarray(v.position, float), attitude=np.asarray(v.attitude, float),
            goal=SceneGoal(np.asarray(v.goal.position, float),
                           None if v.goal.attitude is None else np.asarray(v.goal.attitude, float),
                           float(v.goal.tolerance)),
            detection_range=float(v.controller.detection_range), **_control_info(v.params),
            **_rotor_info(v.params)))
    obstacles = [SceneObstacle(o.shape, np.asarray(o.position, float), np.asarray(o.attitude, float),
                               float(o.appears_at), o.name) for o in scenario.obstacles]
    return Scene(scenario.name, tuple(vehicles), tuple(obstacles), getattr(scenario, "description", "") or "",
                 float(scenario.duration), float(scenario.dt))


def as_scene(scenario) -> Scene:
    """``scenario`` if it is already a :class:`Scene`, else :func:`describe_scenario` of it."""
    return scenario if isinstance(scenario, Scene) else describe_scenario(scenario)


# ----------------------------------------------------------------------------- JSON


def _shape_to_dict(shape: Shape) -> dict:
    if isinstance(shape, Sphere):
        return {"type": "sphere", "radius": shape.radius}
    if isinstance(shape, Box):
        return {"type": "box", "size": list(shape.size)}
    if isinstance(shape, Cylinder):
        return {"type": "cylinder", "radius": shape.radius, "length": shape.length}
    if isinstance(shape, Capsule):
        return {"type": "capsule", "radius": shape.radius, "length": shape.length}
    if isinstance(shape, Ellipsoid):
        return {"type": "ellipsoid", "radii": list(shape.radii)}
    if isinstance(shape, ConvexHull):
        return {"type": "convex", "points": np.asarray(shape.points, float).tolist()}
    raise TypeError(f"scene.json: cannot describe shape {type(shape).__name__}")


def _shape_from_dict(d: dict) -> Shape:
    t = d["type"]
    if t == "sphere":
        return Sphere(float(d["radius"]))
    if t == "box":
        return Box(tuple(float(x) for x in d["size"]))
    if t == "cylinder":
        return Cylinder(float(d["radius"]), float(d["length"]))
    if t == "capsule":
        return Capsule(float(d["radius"]), float(d["length"]))
    if t == "ellipsoid":
        return Ellipsoid(tuple(float(x) for x in d["radii"]))
    if t == "convex":
        return ConvexHull(np.asarray(d["points"], float))
    raise ValueError(f"unknown shape type {t!r}")


def _m(a) -> list:
    return np.asarray(a, float).tolist()


def scene_to_dict(scene) -> dict:
    """The JSON-ready dictionary of a Scene (or of a live Scenario)."""
    sc = as_scene(scene)
    return {
        "format": SCENE_FORMAT, "version": SCENE_VERSION, "name": sc.name, "description": sc.description,
        "duration": sc.duration, "dt": sc.dt,
        "obstacles": [{"name": o.name, "shape": _shape_to_dict(o.shape), "position": _m(o.position),
                       "attitude": _m(o.attitude), "appears_at": o.appears_at} for o in sc.obstacles],
        "vehicles": [{
            "name": v.name, "model": v.model, "shape": _shape_to_dict(v.shape), "position": _m(v.position),
            "attitude": _m(v.attitude),
            "goal": {"position": _m(v.goal.position),
                     "attitude": None if v.goal.attitude is None else _m(v.goal.attitude),
                     "tolerance": v.goal.tolerance},
            "detection_range": v.detection_range, "fully_actuated": v.fully_actuated,
            "n_controls": v.n_controls, "control_name": v.control_name, "control_unit": v.control_unit,
            "control_limits": None if v.control_limits is None else list(v.control_limits),
            **({} if v.rotor_positions is None else {"rotor_positions": _m(v.rotor_positions),
                                                     "rotor_radius": v.rotor_radius}),
        } for v in sc.vehicles],
    }


def _vec(x, n=3) -> np.ndarray:
    a = np.asarray(x, float).reshape(n)
    if not np.all(np.isfinite(a)):
        raise ValueError("non-finite number")
    return a


def _rot(x) -> np.ndarray:
    return np.asarray(x, float).reshape(3, 3)


def scene_from_dict(d: dict) -> Scene:
    """Inverse of :func:`scene_to_dict`. Raises ValueError / KeyError / TypeError on bad input."""
    if d.get("format") != SCENE_FORMAT:
        raise ValueError(f"not a {SCENE_FORMAT} file")
    if int(d.get("version", 0)) > SCENE_VERSION:
        raise ValueError(f"version {d.get('version')} is newer than this gyroavoid reads ({SCENE_VERSION})")
    obstacles = tuple(SceneObstacle(_shape_from_dict(o["shape"]), _vec(o["position"]), _rot(o["attitude"]),
                                    float(o.get("appears_at", 0.0)), str(o.get("name", "")))
                      for o in d.get("obstacles", []))
    vehicles = []
    for v in d["vehicles"]:
        g = v["goal"]
        lim = v.get("control_limits")
        shape = _shape_from_dict(v["shape"])
        rotors, rr = v.get("rotor_positions"), v.get("rotor_radius")
        if rotors is not None:
            rotors = np.asarray(rotors, float).reshape(-1, 3)
            if not np.all(np.isfinite(rotors)) or len(rotors) > 64:
                raise ValueError("rotor_positions: at most 64 finite (x, y, z) rows")
        elif str(v.get("model", "")) == "quadrotor":
            rotors, rr = plus_rotor_layout(0.63 * shape.bounding_radius), 0.37 * shape.bounding_radius
        rr = None if rr is None else float(rr)
        vehicles.append(SceneVehicle(
            name=str(v["name"]), model=str(v.get("model", "")), shape=shape,
            position=_vec(v["position"]), attitude=_rot(v["attitude"]),
            goal=SceneGoal(_vec(g["position"]), None if g.get("attitude") is None else _rot(g["attitude"]),
                           float(g.get("tolerance", 0.05))),
            detection_range=float(v["detection_range"]), fully_actuated=bool(v["fully_actuated"]),
            n_controls=int(v["n_controls"]), control_name=str(v.get("control_name", "control")),
            control_unit=str(v.get("control_unit", "")),
            control_limits=None if lim is None else (float(lim[0]), float(lim[1])),
            rotor_positions=rotors, rotor_radius=rr))
    if not vehicles:
        raise ValueError("no vehicles")
    num = lambda x: None if x is None else float(x)  # noqa: E731
    return Scene(str(d.get("name", "")), tuple(vehicles), obstacles, str(d.get("description", "")),
                 num(d.get("duration")), num(d.get("dt")))


def write_scene(scene, out_dir) -> Path:
    """Write ``out_dir/scene.json`` (atomically) for a Scene or a live Scenario; return its path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / SCENE_FILE
    tmp = out / (SCENE_FILE + ".tmp")
    tmp.write_text(json.dumps(scene_to_dict(scene), indent=1) + "\n")
    os.replace(tmp, path)
    return path


# ----------------------------------------------------------------------------- saved runs


@dataclass(eq=False, repr=False)
class SavedRun(RichDisplay):
    """A run read back from its directory; the same array attributes as SimulationResult
    (``rotation`` rebuilt from the saved quaternions) and ``scenario`` a :class:`Scene`."""

    scenario: Scene
    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    rotation: np.ndarray
    angular_velocity: np.ndarray
    clearance: np.ndarray
    controls: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    avoidance_weight: np.ndarray
    lyapunov: np.ndarray
    metrics: dict = field(default_factory=dict)
    quaternion: np.ndarray | None = None
    directory: Path | None = None

    @property
    def vehicle_names(self) -> list[str]:
        return [v.name for v in self.scenario.vehicles]

    def __repr__(self) -> str:
        T, N = self.position.shape[:2] if np.ndim(self.position) == 3 else (0, 0)
        return f"<SavedRun {self.scenario.name!r} from {self.directory}: {N} vehicle(s), {T} samples>"


_ARRAYS = ("t", "position", "velocity", "quaternion", "angular_velocity", "clearance", "controls", "force",
           "torque", "avoidance_weight", "lyapunov")


def load_run(run_dir) -> SavedRun:
    """Read ``trajectory.npz``, ``metrics.json`` and ``scene.json`` from ``run_dir``.

    Raises :class:`RunLoadError` with a one-line reason when the directory is not a
    readable saved run.
    """
    from ..geometry.so3 import quat_to_matrix

    d = Path(run_dir)
    if not d.exists():
        raise RunLoadError(f"{d}: no such directory")
    if not d.is_dir():
        raise RunLoadError(f"{d}: is not a directory")
    traj = d / "trajectory.npz"
    if not traj.is_file():
        raise RunLoadError(f"{d}: no trajectory.npz here; is it a run directory (gyroavoid run ... --out DIR)?")
    scene_path = d / SCENE_FILE
    if not scene_path.is_file():
        raise RunLoadError(f"{d}: no {SCENE_FILE} here (saved by an older gyroavoid?); run the scenario again")
    try:
        scene = scene_from_dict(json.loads(scene_path.read_text()))
    except (ValueError, KeyError, TypeError, IndexError, AttributeError) as err:
        raise RunLoadError(f"{scene_path}: malformed ({' '.join(str(err).split()) or type(err).__name__})") from err
    metrics: dict[str, Any] = {}
    mpath = d / "metrics.json"
    if mpath.is_file():
        try:
            metrics = json.loads(mpath.read_text())
        except ValueError as err:
            raise RunLoadError(f"{mpath}: malformed JSON ({err})") from err
    try:
        with np.load(traj, allow_pickle=False) as z:
            missing = [k for k in _ARRAYS if k not in z.files]
            if missing:
                raise RunLoadError(f"{traj}: missing arrays {', '.join(missing)}")
            arr = {k: np.asarray(z[k]) for k in _ARRAYS}
    except RunLoadError:
        raise
    except Exception as err:  # zipfile.BadZipFile, ValueError, OSError, EOFError ...
        raise RunLoadError(f"{traj}: cannot read ({type(err).__name__}: {' '.join(str(err).split())})") from err
    T, N = arr["position"].shape[:2] if arr["position"].ndim == 3 else (-1, -1)
    if arr["position"].ndim != 3 or arr["t"].shape != (T,) or arr["quaternion"].shape != (T, N, 4):
        raise RunLoadError(f"{traj}: arrays have inconsistent shapes")
    if N != len(scene.vehicles):
        raise RunLoadError(f"{traj}: {N} vehicles, but {scene_path.name} describes {len(scene.vehicles)}")
    q = arr["quaternion"].astype(float)
    flat = q.reshape(-1, 4)
    good = np.all(np.isfinite(flat), axis=1) & (np.linalg.norm(np.nan_to_num(flat), axis=1) > 1e-12)
    rot = np.full((len(flat), 3, 3), np.nan)
    if good.any():
        rot[good] = quat_to_matrix(flat[good])
    rot = rot.reshape(T, N, 3, 3)
    return SavedRun(scenario=scene, t=arr["t"], position=arr["position"], velocity=arr["velocity"], rotation=rot,
                    angular_velocity=arr["angular_velocity"], clearance=arr["clearance"], controls=arr["controls"],
                    force=arr["force"], torque=arr["torque"], avoidance_weight=arr["avoidance_weight"],
                    lyapunov=arr["lyapunov"], metrics=metrics, quaternion=q, directory=d)
