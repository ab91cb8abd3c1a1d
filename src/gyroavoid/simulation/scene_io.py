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
                    "appears_at", "group" (only for the convex pieces of a mesh: its name)}, ...],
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

from ..geometry.shape_registry import shape_from_dict, shape_to_dict
from ..geometry.shapes import Shape
from ..outputs import private_file
from ..vehicles.model import VehicleParams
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
    group: str = ""                      # the mesh this is a convex piece of ("" for a lone shape)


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


def _control_info(params: VehicleParams) -> dict:
    """Actuator count, name, unit and limits of a vehicle parameter set (vehicles/model.py)."""
    if params.fully_actuated:
        n = int(np.asarray(params.allocation_matrix()).shape[1])
        bounds = params.thrust_bounds()
        # per-thruster bounds: the widest range (the plot's axis limits)
        limits = (float(np.min(bounds[0])), float(np.max(bounds[1]))) if bounds is not None else None
        return dict(fully_actuated=True, n_controls=n, control_name="thrust", control_unit="N",
                    control_limits=limits)
    return dict(fully_actuated=False, n_controls=int(params.n_rotors), control_name="rotor speed", control_unit="rad/s",
                control_limits=(float(params.rotor_speed_min), float(params.rotor_speed_max)))


def plus_rotor_layout(arm: float) -> np.ndarray:
    a = float(arm)   # rotor 1 on body +x, 2 on -y, 3 on -x, 4 on +y (dynamics/rotor_mixer.py)
    return np.array([[a, 0.0, 0.0], [0.0, -a, 0.0], [-a, 0.0, 0.0], [0.0, a, 0.0]])


def _rotor_info(params: VehicleParams) -> dict:
    """Rotor positions (n, 3) m and radius m of a multirotor parameter set; {} for other models."""
    if params.fully_actuated:
        return {}
    return dict(rotor_positions=np.asarray(params.layout()[0], float).reshape(-1, 3),
                rotor_radius=float(params.rotor_radius))


def describe_scenario(scenario) -> Scene:
    """The drawing description of a live :class:`~gyroavoid.simulation.Scenario`."""
    vehicles = []
    for v in scenario.vehicles:
        vehicles.append(SceneVehicle(
            name=v.name, model=str(v.params.model_name), shape=v.shape,
            position=np.asarray(v.position, float), attitude=np.asarray(v.attitude, float),
            goal=SceneGoal(np.asarray(v.goal.position, float),
                           None if v.goal.attitude is None else np.asarray(v.goal.attitude, float),
                           float(v.goal.tolerance)),
            detection_range=float(v.controller.detection_range), **_control_info(v.params),
            **_rotor_info(v.params)))
    obstacles = [SceneObstacle(o.shape, np.asarray(o.position, float), np.asarray(o.attitude, float),
                               float(o.appears_at), o.name, getattr(o, "group", "")) for o in scenario.obstacles]
    return Scene(scenario.name, tuple(vehicles), tuple(obstacles), getattr(scenario, "description", "") or "",
                 float(scenario.duration), float(scenario.dt))


def as_scene(scenario) -> Scene:
    """``scenario`` if it is already a :class:`Scene`, else :func:`describe_scenario` of it."""
    return scenario if isinstance(scenario, Scene) else describe_scenario(scenario)


# ----------------------------------------------------------------------------- JSON


def _shape_to_dict(shape: Shape) -> dict:
    """The shape as scene.json holds it: its own ``to_dict()`` (geometry/shape_registry.py)."""
    return shape_to_dict(shape)


def _shape_from_dict(d: dict) -> Shape:
    """The shape a scene.json entry describes, through the registry of shape types; every
    number within the range scenario files accept."""
    if not isinstance(d, dict):
        raise ValueError("a shape must be an object")
    for k, v in d.items():
        if k != "type" and not isinstance(v, list):
            _bounded(v, f"shape.{k}")
    return shape_from_dict(d)


def _m(a) -> list:
    return np.asarray(a, float).tolist()


def scene_to_dict(scene) -> dict:
    """The JSON-ready dictionary of a Scene (or of a live Scenario)."""
    sc = as_scene(scene)
    return {
        "format": SCENE_FORMAT, "version": SCENE_VERSION, "name": sc.name, "description": sc.description,
        "duration": sc.duration, "dt": sc.dt,
        "obstacles": [{"name": o.name, "shape": _shape_to_dict(o.shape), "position": _m(o.position),
                       "attitude": _m(o.attitude), "appears_at": o.appears_at,
                       **({"group": o.group} if o.group else {})} for o in sc.obstacles],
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


_MAGNITUDE = 1e9    # the range scenario files accept (gyroavoid.limits.MAX_MAGNITUDE)


def _vec(x, n=3) -> np.ndarray:
    a = np.asarray(x, float).reshape(n)
    if not np.all(np.isfinite(a)) or np.abs(a).max() > _MAGNITUDE:
        raise ValueError(f"a vector must hold finite numbers within ±{_MAGNITUDE:g}, got {a.tolist()}")
    return a


def _bounded(x, what: str) -> float:
    v = float(x)
    if not (np.isfinite(v) and abs(v) <= _MAGNITUDE):
        raise ValueError(f"{what}: must be a finite number within ±{_MAGNITUDE:g}, got {v!r}")
    return v


def _rot(x) -> np.ndarray:
    a = np.asarray(x, float).reshape(3, 3)
    if not np.all(np.isfinite(a)):
        raise ValueError("non-finite number in an attitude")
    if np.abs(a @ a.T - np.eye(3)).max() > 1e-3:
        raise ValueError("an attitude is not a rotation matrix (R Rᵀ differs from I by more than 1e-3)")
    return a


def scene_from_dict(d: dict) -> Scene:
    """Inverse of :func:`scene_to_dict`. Raises ValueError / KeyError / TypeError on bad input."""
    if d.get("format") != SCENE_FORMAT:
        raise ValueError(f"not a {SCENE_FORMAT} file")
    if int(d.get("version", 0)) > SCENE_VERSION:
        raise ValueError(f"version {d.get('version')} is newer than this gyroavoid reads ({SCENE_VERSION})")
    obstacles = tuple(SceneObstacle(_shape_from_dict(o["shape"]), _vec(o["position"]), _rot(o["attitude"]),
                                    _bounded(o.get("appears_at", 0.0), "appears_at"), str(o.get("name", "")),
                                    str(o.get("group", "")))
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
    num = lambda x: None if x is None else _bounded(x, "duration")  # noqa: E731
    duration = num(d.get("duration"))
    late = [o.appears_at for o in obstacles if duration is not None and o.appears_at > duration]
    if late:
        raise ValueError(f"appears_at: {late[0]!r} s is after the end of the run ({duration!r} s)")
    return Scene(str(d.get("name", "")), tuple(vehicles), obstacles, str(d.get("description", "")),
                 num(d.get("duration")), num(d.get("dt")))


def write_scene(scene, out_dir) -> Path:
    """Write ``out_dir/scene.json`` (atomically) for a Scene or a live Scenario; return its path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / SCENE_FILE
    text = json.dumps(scene_to_dict(scene), indent=1) + "\n"
    fd, tmp = private_file(out, ".scene-")   # O_EXCL: never a planted link
    with os.fdopen(fd, "w", encoding="utf-8") as fh:
        fh.write(text)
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


def _read_json(path: Path):
    from ..limits import LimitError, read_input
    try:
        return json.loads(read_input(path, path.name).decode("utf-8"))
    except LimitError as err:
        raise RunLoadError(str(err)) from None
    except RecursionError:
        raise RunLoadError(f"{path}: malformed JSON (nested too deeply)") from None
    except (ValueError, UnicodeDecodeError) as err:
        raise RunLoadError(f"{path}: malformed JSON ({' '.join(str(err).split())})") from None
    except OSError as err:
        raise RunLoadError(f"{path}: cannot read ({err.strerror or err})") from None


def _read_scene(path: Path) -> Scene:
    from ..limits import limit
    data = _read_json(path)
    if not isinstance(data, dict):
        raise RunLoadError(f"{path}: malformed (not a JSON object)")
    n_obs = len(data.get("obstacles") or ()) if isinstance(data.get("obstacles"), list) else 0
    if n_obs > limit("obstacles"):
        raise RunLoadError(f"{path}: {n_obs} obstacles, limit {limit('obstacles'):.0f} "
                           "(raise it with GYROAVOID_MAX_OBSTACLES=...)")
    try:
        return scene_from_dict(data)
    except RecursionError:
        raise RunLoadError(f"{path}: malformed (nested too deeply)") from None
    except (ValueError, KeyError, TypeError, IndexError, AttributeError, OverflowError) as err:
        raise RunLoadError(f"{path}: malformed ({' '.join(str(err).split()) or type(err).__name__})") from None


#: metrics.json fields the renderers read: number (or null), except ``collided`` (true/false)
_METRIC_NUMBERS = ("min_clearance_m", "final_position_error_m", "final_attitude_error_deg", "time_to_goal_s",
                   "avoidance_active_fraction", "first_collision_time_s", "min_clearance_before_latching_m")


def _is_number(x) -> bool:
    import math
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _read_metrics(path: Path) -> dict:
    m = _read_json(path)
    if not isinstance(m, dict):
        raise RunLoadError(f"{path}: malformed (not a JSON object)")
    if "duration_s" in m and not _is_number(m["duration_s"]):
        raise RunLoadError(f"{path}: duration_s: must be a finite number, got {m['duration_s']!r:.40}")
    vs = m.get("vehicles", [])
    if not isinstance(vs, list) or not all(isinstance(v, dict) for v in vs):
        raise RunLoadError(f"{path}: vehicles: must be an array of objects")
    for i, v in enumerate(vs):
        for k in _METRIC_NUMBERS:
            if v.get(k) is not None and not _is_number(v[k]):
                raise RunLoadError(f"{path}: vehicles[{i}].{k}: must be a finite number or null, got {v[k]!r:.40}")
        if "collided" in v and not isinstance(v["collided"], bool):
            raise RunLoadError(f"{path}: vehicles[{i}].collided: must be true or false, got {v['collided']!r:.40}")
    return m


#: trailing shape of each saved array after (T, N); None: the array is (T,); "C": (C,), the controls saved
_SHAPES: dict[str, tuple[int, ...] | str | None] = {
    "t": None, "position": (3,), "velocity": (3,), "quaternion": (4,), "angular_velocity": (3,), "clearance": (),
    "force": (3,), "torque": (3,), "avoidance_weight": (), "lyapunov": (), "controls": "C"}
_MAY_BE_INFINITE = ("clearance", "lyapunov")   # +inf clearance: nothing measured; never NaN


def _read_trajectory(traj: Path, n_vehicles: int) -> dict:
    """The arrays of trajectory.npz, checked (dtype, shape, size before loading; finiteness)."""
    import stat
    import zipfile

    from ..limits import limit
    try:
        st = os.stat(traj)
    except OSError as err:
        raise RunLoadError(f"{traj}: cannot read ({err.strerror or err})") from None
    if not stat.S_ISREG(st.st_mode):
        raise RunLoadError(f"{traj}: not a regular file")
    budget = limit("record_bytes")
    try:
        with zipfile.ZipFile(traj) as zf:
            infos = {i.filename[:-4]: i for i in zf.infolist() if i.filename.endswith(".npy")}
            missing = [k for k in _ARRAYS if k not in infos]
            if missing:
                raise RunLoadError(f"{traj}: missing arrays {', '.join(missing)}")
            total = sum(infos[k].file_size for k in _ARRAYS)
            if total > budget:
                raise RunLoadError(f"{traj}: {total:.3g} bytes uncompressed, limit {budget:.3g} "
                                   "(raise it with GYROAVOID_MAX_RECORD=...)")
            headers = {}
            for k in _ARRAYS:
                with zf.open(infos[k]) as fh:
                    version = np.lib.format.read_magic(fh)
                    shape, _, dtype = (np.lib.format.read_array_header_1_0(fh) if version == (1, 0)
                                       else np.lib.format.read_array_header_2_0(fh))
                headers[k] = (tuple(shape), np.dtype(dtype))
            for k, (shape, dtype) in headers.items():
                if dtype.kind != "f" or dtype.hasobject:
                    raise RunLoadError(f"{traj}: {k}: must be a floating-point array, got dtype {dtype}")
                if int(np.prod(shape, dtype=np.float64)) * dtype.itemsize > budget:
                    raise RunLoadError(f"{traj}: {k}: shape {shape} is over the size limit")
            tshape = headers["t"][0]
            if len(tshape) != 1 or tshape[0] < 1:
                raise RunLoadError(f"{traj}: t: must be a non-empty (T,) array, got shape {tshape}")
            T = tshape[0]
            for k, tail in _SHAPES.items():
                shape = headers[k][0]
                if tail is None:
                    continue
                rest: tuple[int | str, ...] = tail if not isinstance(tail, str) else (
                    (shape[2],) if len(shape) == 3 else ("C",))
                want = (T, n_vehicles) + rest
                if shape != want:
                    raise RunLoadError(f"{traj}: {k}: shape {shape}, expected {want} "
                                       f"({T} samples of {n_vehicles} vehicles)")
        with np.load(traj, allow_pickle=False) as z:
            arr = {k: np.asarray(z[k], dtype=float) for k in _ARRAYS}
    except RunLoadError:
        raise
    except Exception as err:  # zipfile.BadZipFile, ValueError, OSError, EOFError ...
        raise RunLoadError(f"{traj}: cannot read ({type(err).__name__}: {' '.join(str(err).split())})") from None
    for k, a in arr.items():
        ok = ~np.isnan(a) if k in _MAY_BE_INFINITE else np.isfinite(a)
        if not ok.all():
            raise RunLoadError(f"{traj}: {k}: holds {int((~ok).sum())} non-finite values")
    if np.any(np.diff(arr["t"]) < 0):
        raise RunLoadError(f"{traj}: t: must not decrease")
    qn = np.linalg.norm(arr["quaternion"], axis=-1)
    if np.any(np.abs(qn - 1.0) > 1e-3):
        raise RunLoadError(f"{traj}: quaternion: {int((np.abs(qn - 1.0) > 1e-3).sum())} are not unit quaternions")
    return arr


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
    scene = _read_scene(scene_path)
    metrics: dict[str, Any] = {}
    mpath = d / "metrics.json"
    if mpath.is_file() or mpath.is_symlink():
        metrics = _read_metrics(mpath)
    arr = _read_trajectory(traj, len(scene.vehicles))
    T, N = arr["position"].shape[:2]
    C = arr["controls"].shape[2]
    for i, v in enumerate(scene.vehicles):
        if not 1 <= v.n_controls <= C:
            raise RunLoadError(f"{scene_path}: vehicles[{i}].n_controls: must be 1 … {C} (the controls saved), "
                               f"got {v.n_controls}")
        if not (np.isfinite(v.detection_range) and v.detection_range > 0):
            raise RunLoadError(f"{scene_path}: vehicles[{i}].detection_range: must be a finite number > 0")
    q = arr["quaternion"].astype(float)
    flat = q.reshape(-1, 4)
    good = np.all(np.isfinite(flat), axis=1) & (np.linalg.norm(np.nan_to_num(flat), axis=1) > 1e-12)
    rows = np.full((len(flat), 3, 3), np.nan)
    if good.any():
        rows[good] = quat_to_matrix(flat[good])
    rot = rows.reshape(T, N, 3, 3)
    return SavedRun(scenario=scene, t=arr["t"], position=arr["position"], velocity=arr["velocity"], rotation=rot,
                    angular_velocity=arr["angular_velocity"], clearance=arr["clearance"], controls=arr["controls"],
                    force=arr["force"], torque=arr["torque"], avoidance_weight=arr["avoidance_weight"],
                    lyapunov=arr["lyapunov"], metrics=metrics, quaternion=q, directory=d)
