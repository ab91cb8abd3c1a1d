"""Packing a :class:`Scenario` into the flat arrays the compiled kernels advance.

One record per vehicle (:data:`VEHICLE_DTYPE`: model, inertia, shape, actuators, gains,
goal, latching settings) and per obstacle (:data:`OBSTACLE_DTYPE`), and the proximity
bookkeeping the compiled loop fills every controller period:

- vehicle–obstacle pairs, dense: pair ``i * M + j`` for vehicle i and obstacle j, each
  flagged compiled (measured in the kernel: a closed form or GJK/EPA) or coal (measured
  from Python; no built-in shape needs it);
- the vertex table of the convex hulls (``verts``), which GJK reads in the kernel;
- vehicle–vehicle pairs, found anew each period by the broad phase
  (:mod:`gyroavoid.simulation.broadphase`) into arrays of growing capacity, with a CSR
  index (``vv_ptr``/``vv_idx``/``vv_sign``) listing each vehicle's pairs in the order of
  the other vehicle's index;
- the slot adjacency of latching fleets (``adj_ptr``/``adj_idx``, see
  :mod:`gyroavoid.simulation.latching`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .._jit import records
from ..control.activation import ACTIVATION_ON_OFF, ACTIVATION_SMOOTH, ACTIVATION_TANGENT
from ..control.gyroscopic import VD_BRAKE, VD_PROJECT
from ..control.moving import AXIS_RELATIVE
from ..dynamics.actuators import MAX_ACTUATORS, allocation_pseudo_inverse
from ..dynamics.bounded_allocation import force_priority_weights
from ..dynamics.external import ENV_GRAVITY, ENV_NONE, ENV_ORBIT
from ..errors import ScenarioError
from ..geometry.gjk import is_compiled_pair
from ..geometry.shapes import SHAPE_CONVEX, Shape
from .broadphase import BROAD_GRID
from .latching import Latching, slot_adjacency, staging
from .reference import MAX_WAYPOINTS, pack_reference
from .sensing import MEM_SIZE, SENSOR_LIDAR, SENSOR_MODEL, SENSOR_NONE, SP_RANGE, SP_SIZE, SensorConfig

if TYPE_CHECKING:   # world packs what spec describes; spec's Reference.evaluate imports world
    from .spec import Scenario

__all__ = [
    "MODEL_FULLY_ACTUATED", "MODEL_UNDERACTUATED", "CTRL_NONE", "CTRL_GYROSCOPIC", "CTRL_APF", "CTRL_CBF",
    "CTRL_REGISTERED", "controller_code",
    "CONTROLLER_CODES", "VEHICLE_DTYPE", "OBSTACLE_DTYPE", "World", "pack_world", "vertex_table", "CSTATE_SIZE",
    "sensor_rows",
]

MODEL_FULLY_ACTUATED = 0
MODEL_UNDERACTUATED = 1
CTRL_NONE = 0
CTRL_GYROSCOPIC = 1
CTRL_APF = 2       # baseline: artificial potential field (control/apf.py)
CTRL_CBF = 3       # baseline: control barrier function safety filter (control/cbf.py)
CTRL_REGISTERED = 4  # a registered method (control/methods.py): its force is computed in Python each period
CSTATE_SIZE = 54   # per-vehicle controller memory (Algorithm 2: f_d, c, u, u̇, ...; 16: CBF infeasible flag;
                   # 17: thrust clamped to the envelope; 18–21 and 48–49: boundary following, control/boundary_follow.py;
                   # 22–33 the lag compensation's previous desired rotor speeds, 34 its flag;
                   # 35–46 the simulated motors' rotor speeds, 47 their flag; 50–53 a registered
                   # method's force and weight (kernel.CS_*))
#: the built-in ControllerConfig.type → the record's ``controller`` code (every registered method: CTRL_REGISTERED)
CONTROLLER_CODES = {"none": CTRL_NONE, "gyroscopic": CTRL_GYROSCOPIC, "apf": CTRL_APF, "cbf": CTRL_CBF}


def controller_code(kind: str) -> int:
    """The record's ``controller`` code of ``ControllerConfig.type``: its own for a built-in
    method, CTRL_REGISTERED for a registered one."""
    from ..control.methods import is_builtin
    if kind in CONTROLLER_CODES:
        return CONTROLLER_CODES[kind]
    if is_builtin(kind):   # declared in control/methods.py but given no kernel code here
        raise ValueError(f"controller.type: the built-in method {kind!r} has no code in the simulation kernel")
    return CTRL_REGISTERED
VV_ANALYTIC = 1    # vv_flag bit: the kernel measures the pair (closed form or GJK/EPA), not coal
VV_ADJACENT = 2    # vv_flag bit: the two vehicles' slots are adjacent (they may latch together)

_U = MAX_ACTUATORS
VEHICLE_DTYPE = np.dtype([
    ("model", np.int64), ("controller", np.int64),
    ("mass", np.float64), ("J", np.float64, 3),
    ("shape_kind", np.int64), ("shape_prm", np.float64, 4), ("bound_r", np.float64),
    ("n_act", np.int64), ("B", np.float64, (6, _U)), ("B_pinv", np.float64, (_U, 6)),
    ("k_x", np.float64), ("k_v", np.float64), ("K_R", np.float64, 3), ("K_w", np.float64, 3),
    ("k_eta", np.float64), ("k_zeta", np.float64),
    ("k_g", np.float64), ("v_max", np.float64), ("detection_range", np.float64), ("gyro_force_limit", np.float64),
    ("activation", np.int64), ("distance_band", np.float64), ("heading_band", np.float64),
    # safe profile (control/config.py): head-on bias of the turn axis (0: the paper's axis) and
    # boundary following (follow = 0: off; control/boundary_follow.py)
    ("head_on_band", np.float64), ("follow", np.int64), ("follow_band", np.float64), ("follow_speed", np.float64),
    # goal release (release = 0: off; control/goal_release.py): margin m, r_v − r_in m
    ("release", np.int64), ("release_margin", np.float64), ("release_slack", np.float64),
    ("apf_gain", np.float64), ("apf_range", np.float64), ("apf_band", np.float64),
    ("cbf_alpha0", np.float64), ("cbf_alpha1", np.float64),
    ("cbf_margin", np.float64), ("cbf_force_limit", np.float64),
    ("vd_rule", np.int64), ("derivatives", np.int64),
    ("goal_pos", np.float64, 3), ("goal_R", np.float64, (3, 3)), ("has_goal_att", np.int64),
    ("goal_tol", np.float64),
    # under-actuated (quadrotor) fields
    ("arm", np.float64), ("k_t", np.float64), ("k_m", np.float64),
    ("rotor_min", np.float64), ("rotor_max", np.float64), ("e", np.float64, 3),
    ("k_yaw", np.float64), ("u_floor", np.float64),
    # multirotor as data (vehicles/quadrotor.py): mixer 0 = closed form of eq. (15) ("+" quad), 1 = N rotors
    # through B (rows [τ; f] per unit ω²/ω_max², box [u_lo, u_hi]); motor_tau: the plant's first-order motor
    # lag τ_m s (0: instant); motor_lead: the controller's lag compensation time constant s (0: none)
    ("mixer", np.int64), ("motor_tau", np.float64), ("motor_lead", np.float64),
    ("chain_c", np.float64),
    # aerodynamics of the plant (dynamics/aero.py; aero = 0: none): rotor hubs (body, m), parasitic drag
    # c_D (3,), rotor drag k_d, induced inflow k_z, translational lift k_h, flapping k_flap
    ("aero", np.int64), ("rotor_pos", np.float64, (_U, 3)), ("c_drag", np.float64, 3),
    # (the next field: k_c of Algorithm 2's V₂ weighting, control/underactuated.py; 0 read as 1)
    ("k_d", np.float64), ("k_z", np.float64), ("k_h", np.float64), ("k_flap", np.float64),
    # reference trajectory (see simulation/reference.py)
    ("ref_kind", np.int64), ("ref_prm", np.float64, 16), ("lookahead", np.float64), ("ref_guard", np.int64),
    ("ref_n", np.int64),
    # latching (see simulation/latching.py); latch = 0: never latches
    ("latch", np.int64), ("cap_dist", np.float64), ("cap_ang", np.float64),
    ("latch_tol", np.float64), ("latch_ang", np.float64), ("app_speed", np.float64), ("cruise_speed", np.float64),
    ("stage_pos", np.float64, 3),
    # control bounds (docs/control-bounds.md): bounded allocation (bounded_alloc = 0: B⁺ of eq. 13),
    # thrust box [u_lo, u_hi] N and wrench weights (6,); F_x, F_v: bounded goal force (0: linear,
    # the paper); torque_reserve N m and the thrust envelope [env_lo, env_hi] N of the quadrotor chain
    ("bounded_alloc", np.int64), ("u_lo", np.float64, _U), ("u_hi", np.float64, _U), ("alloc_w", np.float64, 6),
    ("F_x", np.float64), ("F_v", np.float64), ("torque_reserve", np.float64),
    ("env_lo", np.float64), ("env_hi", np.float64),
    # sensing (simulation/sensing.py): has_sensor = SENSOR_NONE (0): perfect sensing within detection_range,
    # SENSOR_MODEL (1): the sensor model ``sensor``, SENSOR_LIDAR (2): the lidar's groups (simulation/lidar.py)
    ("has_sensor", np.int64), ("sensor", np.float64, SP_SIZE), ("index", np.int64),
    # the waypoint spline of a reference trajectory (ref_kind REF_SPLINE; simulation/reference.py): knot
    # times and quintic coefficients, 4.9 of the record's 7.6 kB, last so that the fields every period
    # reads sit together (its effect on the Gymnasium step was not measured on its own)
    ("ref_t", np.float64, MAX_WAYPOINTS), ("ref_c", np.float64, (MAX_WAYPOINTS - 1, 6, 3)),
], align=True)

OBSTACLE_DTYPE = np.dtype([
    ("kind", np.int64), ("prm", np.float64, 4), ("pos", np.float64, 3), ("R", np.float64, (3, 3)),
    ("appears_at", np.float64), ("bound_r", np.float64),
], align=True)

_DEFAULT_SENSOR = SensorConfig().packed(1.0, 1.0)   # range set per vehicle; rate: every period
INITIAL_PAIR_CAPACITY = 64   # vehicle–vehicle candidate pairs; grown on demand


@dataclass
class World:
    """Flat arrays of one scenario (N vehicles, M obstacles, C vehicle-pair capacity)."""

    veh: np.ndarray            # (N,) VEHICLE_DTYPE
    obs: np.ndarray            # (max(M, 1),) OBSTACLE_DTYPE (a dummy row when M = 0, see n_obs)
    n_obs: int
    pos: np.ndarray            # (N, 3) m
    vel: np.ndarray            # (N, 3) m/s
    rot: np.ndarray            # (N, 3, 3)
    omg: np.ndarray            # (N, 3) rad/s, body
    cstate: np.ndarray         # (N, CSTATE_SIZE)
    radii: np.ndarray          # (N,) bounding radius of each vehicle's shape, m
    verts: np.ndarray          # (V, 3) points of the convex hulls, each in its shape's frame, m (vertex_table)
    margin: float              # broad-phase margin R_b = largest detection range, m
    broad: int                 # BROAD_GRID or BROAD_ALL
    axis: int                  # AXIS_OWN or AXIS_RELATIVE (control/moving.py)
    # vehicle–obstacle pairs (N * M, dense)
    ob_analytic: np.ndarray    # (N M,) 1: measured in the kernel (closed form or GJK/EPA); 0: coal
    ob_dist: np.ndarray        # (N M,) signed distance, m
    ob_normal: np.ndarray      # (N M, 3) unit normal from the vehicle towards the obstacle
    ob_meas: np.ndarray        # (N M,) 1 when measured this period (present, and closed form or within R_b)
    # vehicle–vehicle candidate pairs (capacity C; counts[0] in use)
    vv_a: np.ndarray           # (C,) side A (the smaller index)
    vv_b: np.ndarray           # (C,) side B
    vv_flag: np.ndarray        # (C,) VV_ANALYTIC | VV_ADJACENT bits
    vv_dist: np.ndarray        # (C,) signed distance, m
    vv_normal: np.ndarray      # (C, 3) unit normal from A towards B
    vv_ptr: np.ndarray         # (N + 1,) CSR rows: each vehicle's pairs
    vv_idx: np.ndarray         # (2C,) pair index
    vv_sign: np.ndarray        # (2C,) +1 if the vehicle is side A, −1 if side B
    coal_ob: np.ndarray        # (N M,) vehicle–obstacle pairs coal must measure (counts[1] in use)
    coal_vv: np.ndarray        # (C,) vehicle–vehicle pairs coal must measure (counts[2] in use)
    counts: np.ndarray         # (4,) int64: pairs, coal obstacle pairs, coal vehicle pairs, pairs needed
    adj_ptr: np.ndarray        # (N + 1,) CSR rows of the slot adjacency
    adj_idx: np.ndarray        # adjacent vehicles
    adj_inner: np.ndarray      # (E,) 1 when the adjacent slot is inner (latches first; latching.staging)
    adj_n: np.ndarray          # (E, 3) unit normal of each adjacent pair's slot contact, towards the neighbour
    phase: np.ndarray          # (N,) latching phase (latching.PHASE_*)
    sense_mem: np.ndarray      # (N S, MEM_SIZE) sensor memories or lidar groups (sensor_rows), vehicle-major
    env_kind: int
    gravity: np.ndarray        # (3,)
    orbit_rate: float
    vehicle_shapes: list[Shape]
    obstacle_shapes: list[Shape]
    latching: Latching | None = None
    needs_coal: bool = False   # some pair of shapes cannot be measured in the kernel

    @property
    def n_vehicles(self) -> int:
        return self.veh.shape[0]

    @property
    def capacity(self) -> int:
        return self.vv_a.shape[0]

    def grow(self, needed: int) -> None:
        """Make room for at least ``needed`` vehicle–vehicle candidate pairs."""
        cap = max(int(needed), 2 * self.capacity)
        self.vv_a = np.zeros(cap, np.int64)
        self.vv_b = np.zeros(cap, np.int64)
        self.vv_flag = np.zeros(cap, np.int64)
        self.vv_dist = np.zeros(cap)
        self.vv_normal = np.zeros((cap, 3))
        self.vv_idx = np.zeros(2 * cap, np.int64)
        self.vv_sign = np.zeros(2 * cap)
        self.coal_vv = np.zeros(cap, np.int64)


def _pack_vehicle(rec, spec, dt: float, index: int, *, registered: bool = False) -> None:
    """Fill one VEHICLE_DTYPE record from a VehicleSpec.

    ``registered``: the caller computes registered methods' forces (:func:`simulate` does;
    the batch, the embeddable controller and the Gymnasium environments do not, and refuse a
    registered ``controller.type`` here in one line).

    ``dt``: the controller period (s; the sensor's update interval is a whole number of
    them); ``index``: the vehicle's index in its scenario (it seeds the sensor noise, so it
    must be the same in the single-run and batch paths). Control bounds
    (docs/control-bounds.md): ``bounded_alloc`` = 1 iff the satellite has ``thrust_max``,
    ``u_lo``/``u_hi`` its thrust box (first n_act entries), ``alloc_w`` the wrench weights;
    ``F_x``, ``F_v``, ``torque_reserve`` from the controller (0: unbounded); the quadrotor's
    thrust envelope ``env_lo``/``env_hi`` (N, env_lo ≥ u_floor); ``has_sensor`` ≠ SENSOR_MODEL
    (perfect sensing, or a lidar) leaves ``sensor`` holding the pass-through defaults.
    """
    p = spec.params
    c = spec.controller
    rec["mass"] = p.mass
    rec["J"] = p.inertia
    rec["shape_kind"] = spec.shape.kind
    rec["shape_prm"] = spec.shape.params()
    rec["bound_r"] = spec.shape.bounding_radius
    if p.fully_actuated:
        rec["model"] = MODEL_FULLY_ACTUATED
        B = p.allocation_matrix()
        Bp = allocation_pseudo_inverse(B, name=f"vehicles[{spec.name}].params.allocation")
        rec["n_act"] = B.shape[1]
        rec["B"][:, : B.shape[1]] = B
        rec["B_pinv"][: B.shape[1], :] = Bp
        bounds = p.thrust_bounds()
        rec["bounded_alloc"] = 0 if bounds is None else 1
        rec["u_lo"][:] = 0.0
        rec["u_hi"][:] = 0.0
        if bounds is not None:
            rec["u_lo"][: B.shape[1]] = bounds[0]
            rec["u_hi"][: B.shape[1]] = bounds[1]
        rec["alloc_w"] = p.allocation_weight_vector()
        rec["env_lo"], rec["env_hi"] = 0.0, 0.0
    else:
        rec["model"] = MODEL_UNDERACTUATED
        p.pack(rec)           # n_act, mixer, B and the box [u_lo, u_hi] of the squared speeds, motor_tau, ...
        rec["bounded_alloc"] = 0
        rec["alloc_w"] = force_priority_weights(0.01)
        rec["motor_lead"] = p.motor_time_constant if c.motor_compensation else 0.0
        rec["chain_c"] = c.chain_coupling
        try:
            rec["env_lo"], rec["env_hi"] = p.thrust_envelope(c.torque_reserve)
        except ValueError as err:
            raise ValueError(f"vehicles[{index}] ({spec.name!r}): {err}") from None
    rec["controller"] = controller_code(c.type)
    if rec["controller"] == CTRL_REGISTERED and not registered:
        raise ScenarioError(f"the registered method {c.type!r} runs in simulate() only (its force is computed in "
                            "Python between periods); here only the built-in methods run", "controller.type")
    rec["apf_gain"], rec["apf_range"], rec["apf_band"] = c.apf_gain, c.apf_range, c.apf_band
    rec["cbf_alpha0"], rec["cbf_alpha1"] = c.cbf_alpha0, c.cbf_alpha1
    rec["cbf_margin"], rec["cbf_force_limit"] = c.cbf_margin, c.cbf_force_limit
    rec["k_x"], rec["k_v"] = c.k_x, c.k_v
    rec["K_R"], rec["K_w"] = c.K_R, c.K_omega
    rec["k_eta"], rec["k_zeta"] = c.k_eta, c.k_zeta
    rec["k_g"], rec["v_max"], rec["detection_range"] = c.k_g, c.v_max, c.detection_range
    rec["gyro_force_limit"] = c.gyro_force_limit
    rec["F_x"], rec["F_v"] = c.goal_force_limits()
    rec["torque_reserve"] = c.torque_reserve
    sensor = getattr(spec, "sensor", None)
    lidar = getattr(spec, "lidar", None)
    rec["has_sensor"] = SENSOR_MODEL if sensor is not None else SENSOR_LIDAR if lidar is not None else SENSOR_NONE
    if sensor is not None:
        rec["sensor"] = sensor.packed(dt, c.detection_range)
    else:   # the pass-through defaults (never read by the loop unless has_sensor = SENSOR_MODEL)
        rec["sensor"] = _DEFAULT_SENSOR
        rec["sensor"][SP_RANGE] = c.detection_range
    rec["index"] = int(index)
    if c.activation == "smooth":
        rec["activation"] = ACTIVATION_TANGENT if c.safe else ACTIVATION_SMOOTH
    else:
        rec["activation"] = ACTIVATION_ON_OFF
    rec["head_on_band"] = c.head_on_band if c.safe else 0.0
    rec["follow"] = 1 if c.safe and c.boundary_follow else 0
    rec["follow_band"] = c.follow_band
    rec["follow_speed"] = c.cruise_speed if c.cruise_speed > 0.0 else c.v_max   # v_c of the stall latch
    rec["release"] = 1 if c.safe and c.goal_release else 0
    rec["release_margin"] = c.release_margin * c.detection_range
    rec["release_slack"] = max(spec.shape.bounding_radius - spec.shape.inner_radius, 0.0)
    rec["distance_band"], rec["heading_band"] = c.distance_band, c.heading_band
    rec["vd_rule"] = VD_PROJECT if c.desired_velocity == "project" else VD_BRAKE
    rec["derivatives"] = 1 if c.derivatives == "exact" else 0
    rec["goal_pos"] = spec.goal.position
    rec["goal_tol"] = spec.goal.tolerance
    pack_reference(rec, spec.reference)
    rec["ref_guard"] = 1 if c.safe else 0   # safe: no reference velocity into an obstacle in range
    if spec.goal.attitude is not None:
        rec["has_goal_att"] = 1
        rec["goal_R"] = spec.goal.attitude
    else:
        rec["has_goal_att"] = 0
        rec["goal_R"] = np.eye(3)


def _pack_latching(rec, latching: Latching | None) -> None:
    if latching is None:
        rec["latch"] = 0
        return
    rec["latch"] = 1
    rec["cap_dist"] = latching.capture_distance
    rec["cap_ang"] = math.radians(latching.capture_angle_deg)
    rec["latch_tol"] = latching.tolerance
    rec["latch_ang"] = math.radians(latching.tolerance_deg)
    rec["app_speed"] = latching.approach_speed
    rec["cruise_speed"] = latching.cruise_speed


def pack_obstacles(obs, obstacles) -> None:
    """Fill OBSTACLE_DTYPE records ``obs`` (≥ len(obstacles),) from ObstacleSpecs."""
    for j, o in enumerate(obstacles):
        r = obs[j]
        r["kind"] = o.shape.kind
        r["prm"] = o.shape.params()
        r["pos"] = o.position
        r["R"] = o.attitude
        r["appears_at"] = o.appears_at
        r["bound_r"] = o.shape.bounding_radius


def vertex_table(shapes, prms) -> np.ndarray:
    """The vertex table of the convex hulls among ``shapes``: (V, 3) float, m (one zero row
    when there is none). Equal hulls share their rows; each hull's record parameters
    ``prms[k]`` (a (4,) view per shape) get (first row, number of rows) — the kernel's
    ``prm`` of SHAPE_CONVEX (geometry/gjk.py)."""
    rows: list[np.ndarray] = []
    at: dict = {}
    n = 0
    for shape, prm in zip(shapes, prms):
        if shape.kind != SHAPE_CONVEX:
            continue
        if shape not in at:
            pts = np.asarray(shape.points, float)
            at[shape] = (n, pts.shape[0])
            rows.append(pts)
            n += pts.shape[0]
        prm[0], prm[1] = at[shape]
        prm[2] = prm[3] = 0.0
    return np.ascontiguousarray(np.vstack(rows)) if rows else np.zeros((1, 3))


_ANALYTIC: dict[tuple[int, int], bool] = {}


def _analytic(kind_a: int, kind_b: int) -> bool:
    """is_compiled_pair from Python, memoised (a compiled call from Python costs ~1 µs)."""
    key = (int(kind_a), int(kind_b))
    if key not in _ANALYTIC:
        _ANALYTIC[key] = bool(is_compiled_pair(*key))
    return _ANALYTIC[key]


def analytic_flags(vehicles, obstacles) -> np.ndarray:
    """(N M,) int64: 1 where the kernel measures the vehicle–obstacle pair (closed form or
    GJK/EPA), 0 where coal must (pair i M + j)."""
    return np.array([1 if _analytic(v.shape.kind, o.shape.kind) else 0 for v in vehicles for o in obstacles],
                    dtype=np.int64).reshape(len(vehicles) * len(obstacles))


def environment_arrays(env) -> tuple[int, np.ndarray, float]:
    """(ENV_* kind, gravity (3,) m/s², orbit rate rad/s) of an Environment."""
    if env.gravity is not None:
        return ENV_GRAVITY, np.array(env.gravity, float), 0.0
    if env.orbit_rate is not None:
        return ENV_ORBIT, np.zeros(3), float(env.orbit_rate)
    return ENV_NONE, np.zeros(3), 0.0


def broad_phase_margin(vehicles) -> float:
    """R_b: the largest detection (or sensor) range of the vehicles, m."""
    return max(max(float(v.controller.detection_range), v.sensing_range) for v in vehicles)


def sensor_rows(vehicles, n_obstacles: int) -> int:
    """S: the rows of ``World.sense_mem`` per vehicle — one per obstacle (a sensor model's
    memories), or 2 × ``groups`` of the largest lidar when more (what a lidar vehicle knows:
    a blend holds a scan's groups and the previous scan's going out, simulation/lidar.py)."""
    lidars = [v.lidar for v in vehicles if getattr(v, "lidar", None) is not None]
    return max([n_obstacles] + [2 * int(lid.groups) for lid in lidars])


def _check_registered(spec, index: int, n_vehicles: int) -> None:
    """A registered method (control/methods.py) knows the true static obstacles only: refuse a
    sensor, a lidar or other vehicles with it, in one line naming the field."""
    kind = spec.controller.type
    if controller_code(kind) != CTRL_REGISTERED:
        return
    for field in ("sensor", "lidar"):
        if getattr(spec, field, None) is not None:
            raise ScenarioError(f"the registered method {kind!r} sees the true static obstacles only: no {field}",
                                f"vehicles[{index}].{field}")
    if n_vehicles > 1:
        raise ScenarioError(f"the registered method {kind!r} of vehicle {spec.name!r} flies alone: it knows no "
                            f"other vehicles ({n_vehicles} in the scenario)", "controller.type")


def pack_world(scenario: Scenario, broad: int = BROAD_GRID, axis: int = AXIS_RELATIVE) -> World:
    """Arrays for the kernels; validates allocation matrices (rank 6).

    ``broad``: broad phase (BROAD_GRID, or BROAD_ALL to test every vehicle pair);
    ``axis``: rotation axis of the gyroscopic term for moving obstacles (control/moving.py).
    """
    vs = scenario.vehicles
    N = len(vs)
    latching = getattr(scenario, "latching", None)
    veh = np.zeros(N, VEHICLE_DTYPE)
    for i, spec in enumerate(vs):
        _check_registered(spec, i, N)
        _pack_vehicle(veh[i], spec, scenario.dt, i, registered=True)
        _pack_latching(veh[i], latching)
    M = len(scenario.obstacles)
    obs = np.zeros(max(M, 1), OBSTACLE_DTYPE)
    pack_obstacles(obs, scenario.obstacles)
    ob_analytic = analytic_flags(vs, scenario.obstacles)
    verts = vertex_table([v.shape for v in vs] + [o.shape for o in scenario.obstacles],
                         [veh["shape_prm"][i] for i in range(N)] + [obs["prm"][j] for j in range(M)])
    kinds = sorted({v.shape.kind for v in vs})
    vehicle_coal = N > 1 and any(not _analytic(a, b) for a in kinds for b in kinds)
    if latching is not None:
        adj, adj_nrm = slot_adjacency(vs, latching.adjacency_gap)
    else:
        adj, adj_nrm = [[] for _ in range(N)], [[] for _ in range(N)]
    adj_ptr = np.zeros(N + 1, np.int64)
    adj_ptr[1:] = np.cumsum([len(r) for r in adj])
    adj_idx = np.array([j for r in adj for j in r], dtype=np.int64)
    adj_n = np.array([n for r in adj_nrm for n in r], dtype=float).reshape(-1, 3)
    inner, stage = staging(vs, adj, latching.staging_distance if latching is not None else 0.0)
    adj_inner = np.array([f for r in inner for f in r], dtype=np.int64)
    for i in range(N):
        veh[i]["stage_pos"] = stage[i]
    env_kind, gravity, rate = environment_arrays(scenario.environment)
    cap = INITIAL_PAIR_CAPACITY
    w = World(
        veh=records(veh), obs=records(obs), n_obs=M,
        pos=np.array([v.position for v in vs], float).reshape(N, 3),
        vel=np.array([v.velocity for v in vs], float).reshape(N, 3),
        rot=np.array([v.attitude for v in vs], float).reshape(N, 3, 3),
        omg=np.array([v.angular_velocity for v in vs], float).reshape(N, 3),
        cstate=np.zeros((N, CSTATE_SIZE)),
        radii=np.array([v.shape.bounding_radius for v in vs], float).reshape(N),
        verts=verts, margin=broad_phase_margin(vs),
        broad=int(broad), axis=int(axis),
        ob_analytic=ob_analytic, ob_dist=np.zeros(N * M), ob_normal=np.zeros((N * M, 3)),
        ob_meas=np.zeros(N * M, np.int64),
        vv_a=np.zeros(cap, np.int64), vv_b=np.zeros(cap, np.int64), vv_flag=np.zeros(cap, np.int64),
        vv_dist=np.zeros(cap), vv_normal=np.zeros((cap, 3)), vv_ptr=np.zeros(N + 1, np.int64),
        vv_idx=np.zeros(2 * cap, np.int64), vv_sign=np.zeros(2 * cap),
        coal_ob=np.zeros(max(N * M, 1), np.int64), coal_vv=np.zeros(cap, np.int64),
        counts=np.zeros(4, np.int64), adj_ptr=adj_ptr, adj_idx=adj_idx, adj_n=adj_n, adj_inner=adj_inner,
        phase=np.zeros(N, np.int64),
        sense_mem=np.zeros((N * sensor_rows(vs, M), MEM_SIZE)),
        env_kind=env_kind, gravity=gravity, orbit_rate=rate,
        vehicle_shapes=[v.shape for v in vs], obstacle_shapes=[o.shape for o in scenario.obstacles],
        latching=latching, needs_coal=bool(vehicle_coal or (ob_analytic == 0).any()),
    )
    return w
