"""Packing a :class:`Scenario` into the flat arrays the compiled kernels advance.

One record per vehicle (:data:`VEHICLE_DTYPE`: model, inertia, shape, actuators, gains,
goal) and per obstacle (:data:`OBSTACLE_DTYPE`); the proximity pairs (vehicle–obstacle and
vehicle–vehicle) with, for each, whether the closed-form kernel handles it or coal must.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..control.activation import ACTIVATION_ON_OFF, ACTIVATION_SMOOTH
from ..control.gyroscopic import VD_BRAKE, VD_PROJECT
from ..dynamics.actuators import MAX_ACTUATORS, allocation_pseudo_inverse
from ..dynamics.external import ENV_GRAVITY, ENV_NONE, ENV_ORBIT
from ..geometry.distance_kernels import is_analytic_pair
from ..geometry.shapes import Shape
from .reference import pack_reference
from .spec import MAX_WAYPOINTS, Scenario

__all__ = [
    "MODEL_FULLY_ACTUATED", "MODEL_UNDERACTUATED", "CTRL_NONE", "CTRL_GYROSCOPIC",
    "VEHICLE_DTYPE", "OBSTACLE_DTYPE", "World", "pack_world", "CSTATE_SIZE",
]

MODEL_FULLY_ACTUATED = 0
MODEL_UNDERACTUATED = 1
CTRL_NONE = 0
CTRL_GYROSCOPIC = 1
CSTATE_SIZE = 16   # per-vehicle controller memory (Algorithm 2: f_d, c, u, u̇, ...)

_U = MAX_ACTUATORS
VEHICLE_DTYPE = np.dtype([
    ("model", np.int64), ("controller", np.int64),
    ("mass", np.float64), ("J", np.float64, 3),
    ("shape_kind", np.int64), ("shape_prm", np.float64, 4),
    ("n_act", np.int64), ("B", np.float64, (6, _U)), ("B_pinv", np.float64, (_U, 6)),
    ("k_x", np.float64), ("k_v", np.float64), ("K_R", np.float64, 3), ("K_w", np.float64, 3),
    ("k_eta", np.float64), ("k_zeta", np.float64),
    ("k_g", np.float64), ("v_max", np.float64), ("detection_range", np.float64), ("gyro_force_limit", np.float64),
    ("activation", np.int64), ("distance_band", np.float64), ("heading_band", np.float64),
    ("vd_rule", np.int64), ("derivatives", np.int64),
    ("goal_pos", np.float64, 3), ("goal_R", np.float64, (3, 3)), ("has_goal_att", np.int64),
    ("goal_tol", np.float64),
    # under-actuated (quadrotor) fields
    ("arm", np.float64), ("k_t", np.float64), ("k_m", np.float64),
    ("rotor_min", np.float64), ("rotor_max", np.float64), ("e", np.float64, 3),
    ("k_yaw", np.float64), ("u_floor", np.float64),
    # reference trajectory (see simulation/reference.py)
    ("ref_kind", np.int64), ("ref_prm", np.float64, 16), ("lookahead", np.float64),
    ("ref_n", np.int64), ("ref_t", np.float64, MAX_WAYPOINTS), ("ref_c", np.float64, (MAX_WAYPOINTS - 1, 6, 3)),
], align=True)

OBSTACLE_DTYPE = np.dtype([
    ("kind", np.int64), ("prm", np.float64, 4), ("pos", np.float64, 3), ("R", np.float64, (3, 3)),
    ("appears_at", np.float64),
], align=True)


@dataclass
class World:
    """Flat arrays of one scenario (N vehicles, M obstacles, P proximity pairs)."""

    veh: np.ndarray            # (N,) VEHICLE_DTYPE
    obs: np.ndarray            # (M,) OBSTACLE_DTYPE (at least one dummy row, see n_obs)
    n_obs: int
    pos: np.ndarray            # (N, 3) m
    vel: np.ndarray            # (N, 3) m/s
    rot: np.ndarray            # (N, 3, 3)
    omg: np.ndarray            # (N, 3) rad/s, body
    cstate: np.ndarray         # (N, CSTATE_SIZE)
    pair_a: np.ndarray         # (P,) vehicle index of side A
    pair_b: np.ndarray         # (P,) obstacle index, or vehicle index when pair_bveh
    pair_bveh: np.ndarray      # (P,) 1 when side B is a vehicle
    pair_analytic: np.ndarray  # (P,) 1 when the closed-form kernel handles the pair
    pair_dist: np.ndarray      # (P,) signed distance, m
    pair_normal: np.ndarray    # (P, 3) unit normal from A to B
    vp_ptr: np.ndarray         # (N + 1,) CSR rows: the pairs of each vehicle
    vp_idx: np.ndarray         # pair index
    vp_sign: np.ndarray        # +1 if the vehicle is side A of the pair, −1 if side B
    env_kind: int
    gravity: np.ndarray        # (3,)
    orbit_rate: float
    vehicle_shapes: list[Shape]
    obstacle_shapes: list[Shape]

    @property
    def n_vehicles(self) -> int:
        return self.veh.shape[0]

    @property
    def coal_pairs(self) -> np.ndarray:
        return np.flatnonzero(self.pair_analytic == 0)

    @property
    def max_pairs_per_vehicle(self) -> int:
        return int(np.max(np.diff(self.vp_ptr))) if self.vp_ptr.size > 1 else 0


def _pack_vehicle(rec, spec) -> None:
    p = spec.params
    c = spec.controller
    rec["mass"] = p.mass
    rec["J"] = p.inertia
    rec["shape_kind"] = spec.shape.kind
    rec["shape_prm"] = spec.shape.params()
    if p.fully_actuated:
        rec["model"] = MODEL_FULLY_ACTUATED
        B = p.allocation_matrix()
        Bp = allocation_pseudo_inverse(B, name=f"vehicles[{spec.name}].params.allocation")
        rec["n_act"] = B.shape[1]
        rec["B"][:, : B.shape[1]] = B
        rec["B_pinv"][: B.shape[1], :] = Bp
    else:
        rec["model"] = MODEL_UNDERACTUATED
        p.pack(rec)
    rec["controller"] = CTRL_GYROSCOPIC if c.type == "gyroscopic" else CTRL_NONE
    rec["k_x"], rec["k_v"] = c.k_x, c.k_v
    rec["K_R"], rec["K_w"] = c.K_R, c.K_omega
    rec["k_eta"], rec["k_zeta"] = c.k_eta, c.k_zeta
    rec["k_g"], rec["v_max"], rec["detection_range"] = c.k_g, c.v_max, c.detection_range
    rec["gyro_force_limit"] = c.gyro_force_limit
    rec["activation"] = ACTIVATION_SMOOTH if c.activation == "smooth" else ACTIVATION_ON_OFF
    rec["distance_band"], rec["heading_band"] = c.distance_band, c.heading_band
    rec["vd_rule"] = VD_PROJECT if c.desired_velocity == "project" else VD_BRAKE
    rec["derivatives"] = 1 if c.derivatives == "exact" else 0
    rec["goal_pos"] = spec.goal.position
    rec["goal_tol"] = spec.goal.tolerance
    pack_reference(rec, spec.reference)
    if spec.goal.attitude is not None:
        rec["has_goal_att"] = 1
        rec["goal_R"] = spec.goal.attitude
    else:
        rec["has_goal_att"] = 0
        rec["goal_R"] = np.eye(3)


def pack_world(scenario: Scenario) -> World:
    """Arrays for the kernels; validates allocation matrices (rank 6)."""
    vs = scenario.vehicles
    N = len(vs)
    veh = np.zeros(N, VEHICLE_DTYPE)
    for i, spec in enumerate(vs):
        _pack_vehicle(veh[i], spec)
    M = len(scenario.obstacles)
    obs = np.zeros(max(M, 1), OBSTACLE_DTYPE)
    for j, o in enumerate(scenario.obstacles):
        obs[j]["kind"] = o.shape.kind
        obs[j]["prm"] = o.shape.params()
        obs[j]["pos"] = o.position
        obs[j]["R"] = o.attitude
        obs[j]["appears_at"] = o.appears_at
    pa, pb, pbv, pan = [], [], [], []
    for i, spec in enumerate(vs):
        for j, o in enumerate(scenario.obstacles):
            pa.append(i), pb.append(j), pbv.append(0)
            pan.append(1 if is_analytic_pair(spec.shape.kind, o.shape.kind) else 0)
    for i in range(N):
        for k in range(i + 1, N):
            pa.append(i), pb.append(k), pbv.append(1)
            pan.append(1 if is_analytic_pair(vs[i].shape.kind, vs[k].shape.kind) else 0)
    P = len(pa)
    rows: list[list[tuple[int, int]]] = [[] for _ in range(N)]
    for p in range(P):
        rows[pa[p]].append((p, 1))
        if pbv[p]:
            rows[pb[p]].append((p, -1))
    vp_ptr = np.zeros(N + 1, np.int64)
    vp_ptr[1:] = np.cumsum([len(r) for r in rows])
    flat = [e for r in rows for e in r]
    env = scenario.environment
    if env.gravity is not None:
        env_kind, gravity, rate = ENV_GRAVITY, np.array(env.gravity, float), 0.0
    elif env.orbit_rate is not None:
        env_kind, gravity, rate = ENV_ORBIT, np.zeros(3), float(env.orbit_rate)
    else:
        env_kind, gravity, rate = ENV_NONE, np.zeros(3), 0.0
    return World(
        veh=veh, obs=obs, n_obs=M,
        pos=np.array([v.position for v in vs], float).reshape(N, 3),
        vel=np.array([v.velocity for v in vs], float).reshape(N, 3),
        rot=np.array([v.attitude for v in vs], float).reshape(N, 3, 3),
        omg=np.array([v.angular_velocity for v in vs], float).reshape(N, 3),
        cstate=np.zeros((N, CSTATE_SIZE)),
        pair_a=np.array(pa, np.int64), pair_b=np.array(pb, np.int64),
        pair_bveh=np.array(pbv, np.int64), pair_analytic=np.array(pan, np.int64),
        pair_dist=np.zeros(P), pair_normal=np.zeros((P, 3)),
        vp_ptr=vp_ptr, vp_idx=np.array([e[0] for e in flat], np.int64),
        vp_sign=np.array([e[1] for e in flat], np.float64),
        env_kind=env_kind, gravity=gravity, orbit_rate=rate,
        vehicle_shapes=[v.shape for v in vs], obstacle_shapes=[o.shape for o in scenario.obstacles],
    )
