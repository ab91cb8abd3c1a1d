"""The compiled closed loop: proximity → latching → controller → zero-order-hold dynamics → record.

:func:`advance_world` advances one world (N vehicles, M obstacles) through controller
evaluations. Before each evaluation :func:`prepare_pairs` runs the broad phase
(:mod:`gyroavoid.simulation.broadphase`) and measures every pair of convex shapes in the
kernel: the closed forms of :mod:`gyroavoid.geometry.distance_kernels` where they exist, GJK
and EPA (:mod:`gyroavoid.geometry.gjk`, docs/distances.md) for every other pair. A pair the
kernel cannot measure (a shape kind that is not convex: none is built in) is listed, and
when there are any the kernel returns (status ``ST_COAL``) so that the caller measures them
with coal and calls again with ``pairs_ready``. Every built-in shape is convex, so a run is a
single call. The single-run simulator and the batch simulator both run this function.

Every vehicle treats every other vehicle within its detection range as a moving obstacle
(:mod:`gyroavoid.control.moving`) next to the static obstacles, except the vehicles it is
latching with (:mod:`gyroavoid.simulation.latching`). Latching phases are updated for all
vehicles from the same state before any of them is controlled, and each vehicle's pairs
are visited in the order of the other vehicle's index, so the result does not depend on
how the loop is ordered.
"""
from __future__ import annotations

import math

import numpy as np

from .._jit import hot, jit
from ..control.activation import ACTIVATION_ON_OFF
from ..control.apf import apf_force
from ..control.boundary_follow import follow_subgoal
from ..control.cbf import cbf_filter
from ..control.fully_actuated import algorithm1
from ..control.goal_release import release_radius
from ..control.gyroscopic import VD_BRAKE, _admissible, _total_gyroscopic, approach_free_velocity, engagement
from ..control.moving import _moving_sum
from ..control.saturation import limited_spring_potential
from ..control.underactuated import CS_CLAMPED, CS_FLAG, CS_U, algorithm2
from ..dynamics.actuators import MAX_ACTUATORS
from ..dynamics.aero import aero_wrench
from ..dynamics.bounded_allocation import ALLOC_WORK_SIZE
from ..dynamics.external import ENV_GRAVITY, external_force, external_force_rate
from ..dynamics.integrator import rkmk4_step
from ..dynamics.rotor_mixer import MIX_EXACT, mix_prioritised, mix_rotors, rotors_wrench
from ..geometry.gjk import IWORK_ROWS, WORK_ROWS, compiled_pair_distance, is_compiled_pair
from ..geometry.vec3 import ZERO3, matTvec, matvec, scale
from .broadphase import candidate_pairs
from .latching import PHASE_FREE, PHASE_LATCHED, PHASE_LATCHING, latching_target, update_phase, waiting
from .reference import _reference_state, desired_state
from .sensing import MEM_D, MEM_N, MEM_VALID, SENSOR_LIDAR, SENSOR_MODEL, sense_obstacles
from .world import CTRL_APF, CTRL_CBF, CTRL_NONE, CTRL_REGISTERED, MODEL_FULLY_ACTUATED, VV_ADJACENT, VV_ANALYTIC

__all__ = ["N_ACC", "A_MIN_CLEAR", "A_FIRST_COLL", "A_PATH", "A_EFFORT", "A_ACTIVE", "A_LAST_OUT",
           "A_SAT", "A_STEPS", "A_MIN_CLEAR_T", "A_TRACK_SQ", "A_TRACK_MAX", "A_PEAK_TORQUE", "A_PEAK_DU",
           "A_V_PREV", "A_MAX_DV", "A_CBF_INF", "CS_CBF_INFEASIBLE", "A_MIN_FREE", "A_MIN_FREE_T", "A_CONTACT",
           "A_CAPTURE_T", "A_LATCH_T",
           "A_LATCH_SPEED", "A_MAX_PAIRS", "A_WRENCH_ERR", "A_FORCE_ERR", "A_TORQUE_ERR", "A_U_MAX", "A_U_MIN",
           "A_UNSEEN", "A_RANGE_ERR", "A_NET_IMPULSE", "A_ROTOR_ENERGY", "ST_DONE", "ST_COAL", "ST_GROW", "ST_STOPPED",
           "ST_METHOD", "CS_METHOD",
           "new_accumulators", "prepare_pairs", "vehicle_control", "vehicle_control_fleet", "integrate_period", "advance_world"]

WORK_SIZE = ALLOC_WORK_SIZE + 9   # per-call scratch of the controller: allocation workspace, R_d
CS_CBF_INFEASIBLE = 16   # controller-memory slot: 1 when the last CBF programme was infeasible
CS_METHOD = 50           # a registered method's force (3) N world frame and weight, written by the caller (ST_METHOD)

# Per-vehicle accumulators (columns of ``acc``)
A_MIN_CLEAR = 0    # smallest true clearance so far, every measured pair (latching contact included), m
A_FIRST_COLL = 1   # time of the first collision, s (−1: none); contact between latching mates is not one
A_PATH = 2         # path length, m
A_EFFORT = 3       # thrust impulse ∫ Σ|thrust_i| dt, N s
A_ACTIVE = 4       # controller periods with avoidance active
A_LAST_OUT = 5     # last evaluation time with position error ≥ tolerance, s (−1: none)
A_SAT = 6          # controller periods with an actuator command saturated
A_STEPS = 7        # controller periods run
A_MIN_CLEAR_T = 8  # time of the smallest clearance, s
A_TRACK_SQ = 9     # Σ ‖x − x_r(t)‖² over controller periods, m² (reference tracking)
A_TRACK_MAX = 10   # max ‖x − x_r(t)‖, m
A_PEAK_TORQUE = 11  # max ‖τ‖ applied, N m
A_PEAK_DU = 12     # max |u_i(k) − u_i(k−1)| / dt over actuators (N/s or rad/s²)
A_V_PREV = 13      # Lyapunov value at the previous evaluation (NaN before the first)
A_MAX_DV = 14      # largest increase of the Lyapunov function between two evaluations
A_CBF_INF = 15     # controller periods in which the CBF quadratic programme was infeasible
A_MIN_FREE = 16    # smallest clearance to everything the vehicle is not latching with, m
A_MIN_FREE_T = 17  # its time, s
A_CONTACT = 18     # smallest clearance to a latching mate, m (latching contact; +inf: never mated)
A_CAPTURE_T = 19   # first time the latching phase began, s (−1: never)
A_LATCH_T = 20     # time the vehicle latched, s (−1: never)
A_LATCH_SPEED = 21  # speed when it latched, m/s
A_MAX_PAIRS = 22   # most vehicle–vehicle candidate pairs the vehicle had in one period
A_WRENCH_ERR = 23  # largest wrench error of the allocation/mixer (weighted for bounded thrusters)
A_FORCE_ERR = 24   # largest ‖f_applied − f_commanded‖ (body), N
A_TORQUE_ERR = 25  # largest ‖τ_applied − τ_commanded‖, N m
A_U_MAX = 26       # largest actuator command (thrust N or rotor speed rad/s)
A_U_MIN = 27       # smallest actuator command
A_UNSEEN = 28      # controller periods with an obstacle within the detection range the sensor did not report
A_RANGE_ERR = 29   # largest |sensed − true distance| over obstacles known and measured, m
A_NET_IMPULSE = 30  # net-force impulse ∫ ‖R f_body + f_ext‖ dt = ∫ m ‖ẍ‖ dt, N s (0 at hover or cruise)
A_ROTOR_ENERGY = 31  # rotor mechanical energy ∫ Σ k_m ω_i³ dt (drag moment × speed) of the commands, J
N_ACC = 32

# advance_world status
ST_DONE = 0      # the requested evaluations ran (or the run is complete)
ST_COAL = 1      # stopped before evaluation k: the coal pairs listed in coal_ob / coal_vv need measuring
ST_GROW = 2      # stopped before evaluation k: more vehicle–vehicle pair capacity needed (counts[3])
ST_STOPPED = 3   # stopped at a collision (stop_on_collision)
ST_METHOD = 4    # stopped before evaluation k, its pairs measured: a registered method's force is needed (CS_METHOD)


def new_accumulators(n: int) -> np.ndarray:
    acc = np.zeros((n, N_ACC))
    acc[:, A_MIN_CLEAR] = np.inf
    acc[:, A_FIRST_COLL] = -1.0
    acc[:, A_LAST_OUT] = -1.0
    acc[:, A_V_PREV] = np.nan
    acc[:, A_MAX_DV] = -np.inf
    acc[:, A_MIN_FREE] = np.inf
    acc[:, A_CONTACT] = np.inf
    acc[:, A_CAPTURE_T] = -1.0
    acc[:, A_LATCH_T] = -1.0
    acc[:, A_U_MAX] = -np.inf
    acc[:, A_U_MIN] = np.inf
    return acc


@hot(inline="always")
def measure_vehicle_obstacles(i, veh, obs, o0, M, verts, pos, rot, radii, t, margin, p0, ob_analytic, ob_dist,
                              ob_normal, ob_meas, coal_ob, c0, pa, pb, nn, gjk_work, gjk_iwork):
    """Vehicle i against obstacles o0 … o0 + M − 1, into pair rows p0 … p0 + M − 1: compiled
    pairs (``ob_analytic`` = 1: closed form or GJK/EPA) measured, coal pairs within ``margin``
    listed in ``coal_ob`` from row c0 on; returns how many were listed. Indices instead of
    slices: a world of the Gymnasium step measures its rows of the shared arrays in place
    (simulation/stepping.py). pa, pb, nn: (3,) scratch."""
    nco = 0
    for j in range(M):
        p = p0 + j
        o = o0 + j
        if t < obs[o].appears_at:
            ob_meas[p] = 0
            continue
        if ob_analytic[p] == 1:
            d = compiled_pair_distance(veh[i].shape_kind, veh[i].shape_prm, pos[i], rot[i],
                                       obs[o].kind, obs[o].prm, obs[o].pos, obs[o].R, verts, pa, pb, nn,
                                       gjk_work, gjk_iwork)
            ob_dist[p] = d
            for c in range(3):
                ob_normal[p, c] = nn[c]
            ob_meas[p] = 1
        else:
            dx = pos[i, 0] - obs[o].pos[0]
            dy = pos[i, 1] - obs[o].pos[1]
            dz = pos[i, 2] - obs[o].pos[2]
            if math.sqrt(dx * dx + dy * dy + dz * dz) - radii[i] - obs[o].bound_r < margin:
                ob_meas[p] = 1
                coal_ob[c0 + nco] = p
                nco += 1
            else:
                ob_meas[p] = 0
    return nco


@hot
def measure_static_pairs(veh, obs, n_obs, verts, pos, rot, radii, t, margin, ob_analytic, ob_dist, ob_normal,
                         ob_meas, coal_ob, scratch, gjk_work, gjk_iwork):
    """The vehicle–obstacle part of :func:`prepare_pairs`: every vehicle against the ``n_obs``
    obstacles (pair p = i n_obs + j) by :func:`measure_vehicle_obstacles`; returns how many coal
    pairs were listed in ``coal_ob``. ``verts``: the convex hulls' vertex table (V, 3), m;
    ``gjk_work``, ``gjk_iwork``: GJK/EPA workspaces (geometry/gjk.py, ``new_workspace``)."""
    M = n_obs
    nco = 0
    for i in range(veh.shape[0]):
        nco += measure_vehicle_obstacles(i, veh, obs, 0, M, verts, pos, rot, radii, t, margin, i * M, ob_analytic,
                                         ob_dist, ob_normal, ob_meas, coal_ob, nco, scratch[0], scratch[1],
                                         scratch[2], gjk_work, gjk_iwork)
    return nco


@jit
def prepare_pairs(veh, obs, n_obs, verts, pos, rot, radii, t, margin, broad,
                  ob_analytic, ob_dist, ob_normal, ob_meas,
                  vv_a, vv_b, vv_flag, vv_dist, vv_normal, vv_ptr, vv_idx, vv_sign,
                  adj_ptr, adj_idx, coal_ob, coal_vv, counts, scratch, gjk_work, gjk_iwork):
    """Broad phase and compiled narrow phase (eq. 5) for the state at time t.

    Vehicle–obstacle pairs: compiled ones (closed form or GJK/EPA) are always measured; coal
    ones are listed in ``coal_ob`` when their bounding spheres are closer than ``margin``
    (else unmeasured). Vehicle–vehicle pairs: the broad-phase candidates (bounding-sphere
    gap < margin) are written to ``vv_*`` with their CSR index; compiled ones are measured,
    the others listed in ``coal_vv``. ``counts`` = (pairs, coal obstacle pairs, coal vehicle
    pairs, candidates found). Returns False (and writes nothing else) when the candidates do
    not fit in ``vv_a``: grow to ``counts[3]`` and call again. ``scratch``: (3, 3) floats;
    ``verts``, ``gjk_work``, ``gjk_iwork``: as in :func:`measure_static_pairs`.
    """
    N = veh.shape[0]
    pa = scratch[0]
    pb = scratch[1]
    nn = scratch[2]
    nvv = candidate_pairs(broad, pos, radii, margin, vv_a, vv_b) if N > 1 else 0
    counts[3] = nvv
    if nvv > vv_a.shape[0]:
        return False
    nco = measure_static_pairs(veh, obs, n_obs, verts, pos, rot, radii, t, margin, ob_analytic, ob_dist,
                               ob_normal, ob_meas, coal_ob, scratch, gjk_work, gjk_iwork)
    ncv = 0
    for p in range(nvv):
        a = vv_a[p]
        b = vv_b[p]
        flag = 0
        for e in range(adj_ptr[a], adj_ptr[a + 1]):
            if adj_idx[e] == b:
                flag |= VV_ADJACENT
                break
        if is_compiled_pair(veh[a].shape_kind, veh[b].shape_kind):
            flag |= VV_ANALYTIC
            d = compiled_pair_distance(veh[a].shape_kind, veh[a].shape_prm, pos[a], rot[a],
                                       veh[b].shape_kind, veh[b].shape_prm, pos[b], rot[b], verts, pa, pb, nn,
                                       gjk_work, gjk_iwork)
            vv_dist[p] = d
            for c in range(3):
                vv_normal[p, c] = nn[c]
        else:
            coal_vv[ncv] = p
            ncv += 1
        vv_flag[p] = flag
    counts[0] = nvv
    counts[1] = nco
    counts[2] = ncv
    # CSR rows; pairs are sorted by (a, b), so each row lists the other vehicle in increasing index
    for i in range(N + 1):
        vv_ptr[i] = 0
    if nvv == 0:
        return True
    for p in range(nvv):
        vv_ptr[vv_a[p] + 1] += 1
        vv_ptr[vv_b[p] + 1] += 1
    for i in range(N):
        vv_ptr[i + 1] += vv_ptr[i]
    fill = vv_ptr[:N].copy()
    for p in range(nvv):
        a = vv_a[p]
        b = vv_b[p]
        vv_idx[fill[a]] = p
        vv_sign[fill[a]] = 1.0
        fill[a] += 1
        vv_idx[fill[b]] = p
        vv_sign[fill[b]] = -1.0
        fill[b] += 1
    return True


@jit
def vehicle_control(rec, t, dt, x, v, R, w, cst, normals, dists, visible, count,
                    env_kind, gravity, orbit_rate, u):
    """One controller evaluation for one vehicle among static obstacles.

    Writes actuator commands into ``u`` (thrusts N for thrusters, rotor speeds rad/s for
    rotors; with bounded thrusters ``u`` also holds the warm start, the previous thrusts);
    returns (f_body (3,) N, τ_body (3,) N m, avoidance weight, Lyapunov value (V of eq. 9 or
    V₂ of eq. 26), saturated flag, thrust impulse rate Σ|thrust_i| N).
    Same as :func:`vehicle_control_fleet` with every entry static and no latching.
    """
    f_body = np.zeros(3)
    tau_body = np.zeros(3)
    work = np.empty(WORK_SIZE)
    if rec.controller == CTRL_APF or rec.controller == CTRL_CBF:
        wgt, V, sat, thr, _, _, _ = _baseline_control(rec, t, dt, x, v, R, w, cst, normals, dists, visible, count,
                                                      env_kind, gravity, orbit_rate, u, f_body, tau_body, work)
    else:
        wgt, V, sat, thr, _, _, _ = vehicle_control_fleet(rec, t, dt, x, v, R, w, cst, normals, dists, visible,
                                                          count, count, normals, 0, PHASE_FREE, False, env_kind,
                                                          gravity, orbit_rate, u, f_body, tau_body, work)
    return f_body, tau_body, wgt, V, sat, thr


@hot
def _apply_model(rec, dt, x, v, R, w, cst, xd, vd, ad, jd, sd, f_ext, f_avoid, weight, env_kind, orbit_rate, u,
                 f_body, tau_body, work):
    """Algorithm 1 or 2 with the avoidance term ``f_avoid`` (activation ``weight``), the control
    bounds of the record and the actuator model; writes the applied body wrench.

    Returns (V, saturated, thrust impulse rate N, wrench error, force error N, torque error
    N m): the errors compare the applied wrench with the commanded one (weighted for the
    bounded allocation, docs/control-bounds.md §1). ẋ_d is made admissible for condition (12)
    here (identity when weight = 0).
    """
    F_x = rec.F_x if rec.F_x > 0.0 else math.inf
    F_v = rec.F_v if rec.F_v > 0.0 else math.inf
    vd_eff = _admissible(vd, f_avoid, weight, rec.vd_rule)
    dx = (x[0] - xd[0], x[1] - xd[1], x[2] - xd[2])
    spring = (0.5 * rec.k_x * (dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2]) if F_x == math.inf
              else limited_spring_potential(rec.k_x, dx, F_x))
    if rec.model == MODEL_FULLY_ACTUATED:
        bounded = rec.bounded_alloc == 1
        Rd = work[ALLOC_WORK_SIZE:ALLOC_WORK_SIZE + 9].reshape((3, 3))   # goal attitude, or hold the current one
        for r in range(3):
            for c in range(3):
                Rd[r, c] = rec.goal_R[r, c] if rec.has_goal_att == 1 else R[r, c]
        f_d, tau_d, err_w, _ = algorithm1(rec.mass, rec.J, rec.k_x, rec.k_v, rec.K_R, rec.K_w, rec.vd_rule,
                                          rec.B_pinv, rec.n_act, x, v, R, w, xd, vd, ad, Rd, ZERO3, ZERO3,
                                          f_ext, f_avoid, weight, u, F_x, F_v, bounded, rec.B, rec.u_lo,
                                          rec.u_hi, rec.alloc_w, work)
        f_cmd = matTvec(R, f_d)
        e_f = 0.0
        e_t = 0.0
        w_n = 0.0
        for r in range(3):
            s_t = 0.0
            s_f = 0.0
            for c in range(rec.n_act):
                s_t += rec.B[r, c] * u[c]
                s_f += rec.B[3 + r, c] * u[c]
            tau_body[r] = s_t
            f_body[r] = s_f
            e_t += (s_t - tau_d[r]) ** 2
            e_f += (s_f - f_cmd[r]) ** 2
            w_n += (rec.alloc_w[r] * tau_d[r]) ** 2 + (rec.alloc_w[3 + r] * f_cmd[r]) ** 2
        thrust_sum = 0.0
        for c in range(rec.n_act):
            thrust_sum += abs(u[c])
        # saturated: the box left a wrench error above 1e-6 of the (weighted) command; the active-set
        # solve is exact to ~1e-8 relative when its free set is nearly rank-deficient (Tikhonov bias)
        saturated = bounded and err_w > 1e-6 * (1.0 + math.sqrt(w_n))
        V = spring
        for i in range(3):
            V += 0.5 * rec.mass * (v[i] - vd_eff[i]) ** 2
        return V, saturated, thrust_sum, err_w, math.sqrt(e_f), math.sqrt(e_t)
    if rec.vd_rule == VD_BRAKE and weight > 0.0:
        keep = 1.0 - engagement(weight)
        ad = scale(ad, keep)
        jd = scale(jd, keep)
        sd = scale(sd, keep)
    Re = matvec(R, rec.e)
    u_now = cst[CS_U]
    acc = ((f_ext[0] + Re[0] * u_now) / rec.mass, (f_ext[1] + Re[1] * u_now) / rec.mass,
           (f_ext[2] + Re[2] * u_now) / rec.mass)
    f_ext_dot = external_force_rate(env_kind, orbit_rate, rec.mass, v, acc)
    # anti-windup envelope (control/saturation.py); a record without one (env_hi ≤ env_lo) has none
    lo = rec.env_lo if rec.env_hi > rec.env_lo else -math.inf
    hi = rec.env_hi if rec.env_hi > rec.env_lo else math.inf
    thrust, tau_cmd, V = algorithm2(rec.mass, rec.J, rec.e, rec.k_x, rec.k_v, rec.k_eta, rec.k_zeta,
                                    rec.k_yaw, rec.u_floor, rec.derivatives, dt,
                                    x, v, R, w, xd, vd_eff, ad, jd, sd, f_ext, f_ext_dot, f_avoid, cst,
                                    F_x, F_v, lo, hi, rec.chain_c if rec.chain_c > 0.0 else 1.0)
    if rec.mixer == 0:     # eq. (15)'s "+" quadrotor: the closed form
        sat, thrust_app, tau_app = mix_prioritised(rec.k_t, rec.k_m, rec.arm, thrust, tau_cmd,
                                                   rec.rotor_min, rec.rotor_max, u)
    else:                  # any multirotor: the same priorities through its B (rotor_mixer.mix_rotors)
        level, thrust_app, tau_app = mix_rotors(rec.B, rec.n_act, rec.u_lo, rec.u_hi, rec.rotor_min, rec.rotor_max,
                                                rec.alloc_w, thrust, tau_cmd, u, work)
        sat = level != MIX_EXACT
    if rec.motor_lead > 0.0:
        motor_lead(rec.n_act, rec.motor_lead, dt, rec.rotor_min, rec.rotor_max, u, cst)
    saturated = sat or cst[CS_FLAG] > 0.0 or cst[CS_CLAMPED] > 0.0
    e_t = 0.0
    for i in range(3):
        f_body[i] = rec.e[i] * thrust_app
        tau_body[i] = tau_app[i]
        e_t += (tau_app[i] - tau_cmd[i]) ** 2
    e_f = abs(thrust_app - thrust)
    e_t = math.sqrt(e_t)
    return V, saturated, thrust_app, math.sqrt(e_f * e_f + e_t * e_t), e_f, e_t


CS_LEAD = 22          # controller memory: previous desired rotor speeds of the lag compensation (12)
CS_LEAD_INIT = 34     # 1 once CS_LEAD holds them
CS_ROTOR = 35         # the simulated motors' rotor speeds, rad/s (12): plant state kept beside the controller's
CS_ROTOR_INIT = 47    # 1 once CS_ROTOR holds them (the motors start at the first command)


@hot
def motor_lead(n, tau_m, dt, speed_min, speed_max, u, cst):
    """Lead the rotor commands ``u`` (n,) rad/s by the motor lag τ_m (in place).

    A motor ω̇ = (ω_c − ω)/τ_m follows a desired ω_d(t) exactly when commanded
    ω_c = ω_d + τ_m ω̇_d (the model's inverse; the error e = ω − ω_d then obeys ė = −e/τ_m).
    ω̇_d is the finite difference of the mixer's speeds over the controller period, as
    Algorithm 2 differences f_d and c (lines 2 and 6); the lead is zero on the first call,
    and the command is clamped to [ω_min, ω_max]. Departure from the paper, which assumes
    instant rotors (docs/multirotors.md).
    """
    first = cst[CS_LEAD_INIT] == 0.0
    for j in range(n):
        wd = u[j]
        dw = 0.0 if first else (wd - cst[CS_LEAD + j]) / dt
        cst[CS_LEAD + j] = wd
        u[j] = min(max(wd + tau_m * dw, speed_min), speed_max)
    cst[CS_LEAD_INIT] = 1.0


@jit
def _baseline_control(rec, t, dt, x, v, R, w, cst, normals, dists, visible, count, env_kind, gravity, orbit_rate, u,
                      f_body, tau_body, work):
    """The baselines behind the same interface: the avoidance term of eq. (6)/(19) is the
    APF repulsion (control/apf.py), the CBF correction (control/cbf.py) or a registered
    method's force (control/methods.py, read from ``cst[CS_METHOD:]``) instead of Γẋ.
    Condition (12) is the gyroscopic term's: the desired state is the plain one here.
    Same arguments and results as :func:`vehicle_control_fleet` for static obstacles (the
    baselines allocate, so they are not ``hot``)."""
    for i in range(3):
        f_body[i] = 0.0
        tau_body[i] = 0.0
    cst[CS_CBF_INFEASIBLE] = 0.0
    f_ext = external_force(env_kind, gravity, orbit_rate, rec.mass, x, v)
    xd, vd, ad, jd, sd = desired_state(rec, t, 0.0)
    if rec.controller == CTRL_APF:
        band = rec.apf_band if rec.activation != ACTIVATION_ON_OFF else 0.0
        f_avoid, weight = apf_force(normals, dists, visible, count, rec.apf_gain, rec.apf_range, band)
    elif rec.controller == CTRL_REGISTERED:   # computed by the caller from the same pairs (control/methods.py)
        f_avoid = np.empty(3)
        for i in range(3):
            f_avoid[i] = cst[CS_METHOD + i]
        weight = cst[CS_METHOD + 3]
    else:
        f_nom = np.empty(3)
        for i in range(3):
            f_nom[i] = rec.mass * ad[i] - rec.k_x * (x[i] - xd[i]) - rec.k_v * (v[i] - vd[i]) - f_ext[i]
        f_avoid, infeasible, weight = cbf_filter(rec.mass, f_nom, f_ext, v, normals, dists, visible, count,
                                                 rec.cbf_alpha0, rec.cbf_alpha1, rec.cbf_margin,
                                                 rec.cbf_force_limit)
        cst[CS_CBF_INFEASIBLE] = 1.0 if infeasible else 0.0
    V, saturated, thrust_sum, e_w, e_f, e_t = _apply_model(rec, dt, x, v, R, w, cst, xd, vd, ad, jd, sd, f_ext,
                                                           (f_avoid[0], f_avoid[1], f_avoid[2]), 0.0,
                                                           env_kind, orbit_rate, u, f_body, tau_body, work)
    return weight, V, saturated, thrust_sum, e_w, e_f, e_t


@hot
def vehicle_control_fleet(rec, t, dt, x, v, R, w, cst, normals, dists, visible, count, n_static, velocities,
                          axis, phase, wait, env_kind, gravity, orbit_rate, u, f_body, tau_body, work):
    """One controller evaluation for one vehicle of a fleet (controller "none" or "gyroscopic";
    the baselines run through :func:`_baseline_control`).

    Entries 0 … n_static − 1 of normals (K, 3), dists (K,), visible (K,) are static
    obstacles (eqs. 7–8); entries n_static … count − 1 are other vehicles moving at
    ``velocities`` (K, 3) m/s (:mod:`gyroavoid.control.moving`, rotation axis ``axis``).
    The sum is bounded by ``gyro_force_limit`` as a whole. ``phase`` is the vehicle's
    latching phase: while LATCHING or LATCHED the desired position is the saturated one of
    :func:`gyroavoid.simulation.latching.latching_target` (and V = k H(Δx) + ½ m ‖ẋ‖²).
    Writes the commands into ``u`` (which holds the previous ones, the bounded allocation's
    warm start) and the applied body wrench into f_body, tau_body (3,); ``work``: ≥
    WORK_SIZE floats of scratch. Returns (avoidance weight, V, saturated, thrust
    impulse rate N, wrench error, force error N, torque error N m), see :func:`_apply_model`.
    """
    for i in range(3):
        f_body[i] = 0.0
        tau_body[i] = 0.0
    cst[CS_CBF_INFEASIBLE] = 0.0
    if rec.controller == CTRL_NONE:
        for i in range(u.shape[0]):
            u[i] = 0.0
        xd, vd, _, _, _ = desired_state(rec, t, 0.0)
        V = 0.0
        for i in range(3):
            V += 0.5 * rec.k_x * (x[i] - xd[i]) ** 2 + 0.5 * rec.mass * (v[i] - vd[i]) ** 2
        return 0.0, V, False, 0.0, 0.0, 0.0, 0.0
    f_ext = external_force(env_kind, gravity, orbit_rate, rec.mass, x, v)
    n_mov = count - n_static
    latching = phase != PHASE_FREE or (rec.latch == 1 and rec.cruise_speed > 0.0 and rec.ref_kind == 0)
    # boundary following (safe profile, fixed goals): a sub-goal along the obstacle the goal lies
    # behind, and the preferred turn axis for the head-on bias (control/boundary_follow.py)
    follow = rec.follow == 1 and rec.ref_kind == 0 and rec.F_x > 0.0 and not (latching or wait)
    x_sub = ZERO3
    pref = ZERO3
    if follow:
        x_sub, _, pref = follow_subgoal(x, v, rec.goal_pos, normals, dists, visible, n_static, rec.detection_range,
                                        rec.distance_band, rec.follow_band, rec.k_x, rec.F_x,
                                        env_kind == ENV_GRAVITY,
                                        rec.follow_speed, cst)
    # goal release (safe profile, fixed goals): static obstacles the goal's energy ball cannot
    # reach are let go (control/goal_release.py)
    r_e = -1.0
    if rec.release == 1 and rec.ref_kind == 0 and not (latching or wait):
        r_e = release_radius(rec.mass, rec.k_x, rec.F_x if rec.F_x > 0.0 else math.inf, x, v, rec.goal_pos)
    g_off = (rec.goal_pos[0] - x[0], rec.goal_pos[1] - x[1], rec.goal_pos[2] - x[2])
    if n_mov <= 0:
        f_gyro, weight = _total_gyroscopic(v, normals, dists, visible, count, rec.k_g, rec.v_max,
                                           rec.detection_range, rec.activation,
                                           rec.distance_band, rec.heading_band, rec.gyro_force_limit,
                                           pref, rec.head_on_band, g_off, r_e, rec.release_slack,
                                           rec.release_margin)
    else:
        f_st, weight = _total_gyroscopic(v, normals, dists, visible, n_static, rec.k_g, rec.v_max,
                                         rec.detection_range, rec.activation,
                                         rec.distance_band, rec.heading_band, 0.0, pref, rec.head_on_band,
                                         g_off, r_e, rec.release_slack, rec.release_margin)
        f_mov, w_mov = _moving_sum(v, normals[n_static:count], dists[n_static:count],
                                             velocities[n_static:count], visible[n_static:count], n_mov,
                                             rec.k_g, rec.v_max, rec.detection_range, rec.activation,
                                             rec.distance_band, rec.heading_band, axis)
        gx = f_st[0] + f_mov[0]
        gy = f_st[1] + f_mov[1]
        gz = f_st[2] + f_mov[2]
        if w_mov > weight:
            weight = w_mov
        if rec.gyro_force_limit > 0.0:
            q = 1.0 / math.sqrt(1.0 + (gx * gx + gy * gy + gz * gz) / (rec.gyro_force_limit * rec.gyro_force_limit))
            gx *= q
            gy *= q
            gz *= q
        f_gyro = (gx, gy, gz)
    H = 0.0
    if latching or wait:
        # the saturated spring of latching.py (speed-limited), towards the slot or the staging point
        target = rec.stage_pos if wait else rec.goal_pos
        if latching:
            xd, H = latching_target(rec, x, rec.app_speed if phase != PHASE_FREE else rec.cruise_speed, target)
        else:
            xd = (target[0], target[1], target[2])
            for c in range(3):
                H += 0.5 * rec.k_x * (x[c] - xd[c]) ** 2
            latching = True
        vd = ZERO3
        ad = ZERO3
        jd = ZERO3
        sd = ZERO3
    else:
        xd, vd, ad, jd, sd = desired_state(rec, t, weight)
        if follow:
            xd = x_sub
        if rec.ref_guard == 1 and rec.ref_kind != 0:
            vd = approach_free_velocity(vd, normals, dists, visible, n_static, rec.detection_range, rec.distance_band)
    V, saturated, thrust_sum, e_w, e_f, e_t = _apply_model(rec, dt, x, v, R, w, cst, xd, vd, ad, jd, sd, f_ext,
                                                           f_gyro, weight, env_kind, orbit_rate, u, f_body,
                                                           tau_body, work)
    if latching and rec.model == MODEL_FULLY_ACTUATED:
        V = H
        for i in range(3):
            V += 0.5 * rec.mass * v[i] ** 2
    return weight, V, saturated, thrust_sum, e_w, e_f, e_t


@hot
def integrate_period(rec, i, pos, vel, rot, omg, cstate, u_all, fb, tb, h_sub, substeps, env_kind, gravity,
                     orbit_rate, lag_w, lag_f, lag_t):
    """The plant of vehicle row i over one controller period (in place): ``substeps`` RKMK4 steps
    of h_sub s (dynamics/integrator.py, eqs. 1–4) of its state pos, vel (N, 3), rot (N, 3, 3),
    omg (N, 3) under the period's commands, held (zero-order hold).

    A fully actuated vehicle, or a multirotor with instant motors and no aerodynamics, applies
    the body wrench fb[i], tb[i] (N, m N) its controller wrote. A multirotor with motor lag
    (rec.motor_tau > 0) or aerodynamics (rec.aero) flies its rotors instead: first-order motors
    ω̇ = (ω_c − ω)/τ_m, exact over each substep, from the commands u_all[i] (n_act,) rad/s, the
    motors starting at the first command (their speeds live in the controller memory cstate[i],
    CS_ROTOR…); each substep's wrench from the speeds at its midpoint, plus the aerodynamics
    (dynamics/aero.py) at the substep's start. lag_w (MAX_ACTUATORS,), lag_f, lag_t (3,):
    scratch. One implementation for the simulator's loop (advance_world) and the period-by-
    period callers (stepping.period_world: the Gymnasium environments).
    """
    lagged = rec.motor_tau > 0.0
    if rec.model != MODEL_FULLY_ACTUATED and (lagged or rec.aero == 1) and rec.controller != CTRL_NONE:
        cs = cstate[i]
        if lagged and cs[CS_ROTOR_INIT] == 0.0:
            for c in range(rec.n_act):
                cs[CS_ROTOR + c] = u_all[i, c]
            cs[CS_ROTOR_INIT] = 1.0
        a_half = math.exp(-0.5 * h_sub / rec.motor_tau) if lagged else 0.0
        for s in range(substeps):
            for c in range(rec.n_act):
                lag_w[c] = u_all[i, c] + (cs[CS_ROTOR + c] - u_all[i, c]) * a_half if lagged else u_all[i, c]
            f_l, t_l = rotors_wrench(rec.B, rec.n_act, rec.rotor_max, lag_w)
            for c in range(3):
                lag_f[c] = rec.e[c] * f_l
                lag_t[c] = t_l[c]
            if rec.aero == 1:
                aero_wrench(rec.n_act, rec.rotor_pos, rec.c_drag, rec.k_d, rec.k_z, rec.k_h, rec.k_flap,
                            rot[i], vel[i], omg[i], lag_w, lag_f, lag_t)
            rkmk4_step(pos[i], vel[i], rot[i], omg[i], h_sub, rec.mass, rec.J, lag_f, lag_t,
                       env_kind, gravity, orbit_rate)
            if lagged:
                for c in range(rec.n_act):
                    cs[CS_ROTOR + c] = u_all[i, c] + (cs[CS_ROTOR + c] - u_all[i, c]) * a_half * a_half
    else:
        for s in range(substeps):
            rkmk4_step(pos[i], vel[i], rot[i], omg[i], h_sub, rec.mass, rec.J, fb[i], tb[i],
                       env_kind, gravity, orbit_rate)


@jit
def advance_world(veh, obs, n_obs, verts, pos, vel, rot, omg, cstate, radii, margin, broad, axis,
                  ob_analytic, ob_dist, ob_normal, ob_meas,
                  vv_a, vv_b, vv_flag, vv_dist, vv_normal, vv_ptr, vv_idx, vv_sign,
                  adj_ptr, adj_idx, adj_n, adj_inner, coal_ob, coal_vv, counts, phase,
                  env_kind, gravity, orbit_rate,
                  dt, substeps, k0, n_eval, total_steps, rec_every, stop_on_collision, pairs_ready,
                  r_count, r_t, r_pos, r_vel, r_rot, r_omg, r_clear, r_u, r_force, r_torque, r_weight, r_lyap,
                  r_phase, acc, u_prev, sense_mem):
    """Run controller evaluations k0 … k0 + n_eval − 1 (evaluation k at t = k dt).

    Evaluation ``total_steps`` is the final one: it measures, controls and records but does
    not integrate. ``pairs_ready``: the pairs of evaluation k0 were prepared by an earlier
    call (status ST_COAL or ST_METHOD) and their coal entries measured since, and the
    registered methods' forces written into ``cstate[:, CS_METHOD:]``. Returns (k, status): the
    next evaluation to run and ST_DONE, or the evaluation that could not start and
    ST_COAL / ST_METHOD / ST_GROW, or the evaluation that collided and ST_STOPPED.

    ``verts`` (V, 3): the convex hulls' vertex table, m (``World.verts``; the hulls' ``prm``
    hold their first row and row count). ``u_prev`` (N, MAX_ACTUATORS): the previous period's commands (bounded allocation's warm
    start); ``sense_mem`` (N S, MEM_SIZE): S = sense_mem.shape[0] / N rows per vehicle (S ≥ M;
    S = M unless a vehicle has a lidar), rows i S … i S + S − 1 for vehicle i: a sensor model's
    memories, one per obstacle (simulation/sensing.py, its first M rows), or what a lidar vehicle
    knows (``has_sensor`` = SENSOR_LIDAR: rows with MEM_VALID ≠ 0 are its obstacles, MEM_D and
    MEM_N their distances and normals, written before the call by simulation/lidar.LidarFeed).
    Every scratch array is allocated once per call.
    """
    N = veh.shape[0]
    M = n_obs
    U = MAX_ACTUATORS
    u_all = np.zeros((N, U))
    fb = np.zeros((N, 3))
    tb = np.zeros((N, 3))
    h_sub = dt / substeps
    wait = np.zeros(N, np.bool_)
    scratch = np.empty((3, 3))
    gjk_work = np.zeros((WORK_ROWS, 10))
    gjk_iwork = np.zeros((IWORK_ROWS, 3), np.int64)
    work = np.empty(WORK_SIZE)
    lag_w = np.zeros(U)
    lag_f = np.zeros(3)
    lag_t = np.zeros(3)
    s_d = np.zeros(max(M, 1))
    s_n = np.zeros((max(M, 1), 3))
    s_vis = np.zeros(max(M, 1), np.bool_)
    S = sense_mem.shape[0] // N if N > 0 else 0   # sensor rows per vehicle
    cap = max(M, S, 1)
    sc_n = np.zeros((cap, 3))
    sc_d = np.zeros(cap)
    sc_u = np.zeros((cap, 3))
    sc_vis = np.zeros(cap, np.bool_)
    ready = pairs_ready
    any_latch = False
    registered = False   # a vehicle runs a registered method: the caller computes its force each period
    for i in range(N):
        any_latch = any_latch or veh[i].latch == 1
        registered = registered or veh[i].controller == CTRL_REGISTERED
    k = k0
    while k < k0 + n_eval:
        t = k * dt
        if not ready:
            if N == 1:
                # one vehicle: no vehicle pairs, only the static ones (vv_ptr stays zero). Kept
                # apart from prepare_pairs on purpose: calling it (27 arrays, NRT: it runs the
                # allocating broad phase), or moving the broad phase and vehicle-pair call sites
                # into this loop, measured 0.76 → 0.99-1.5 µs per batch vehicle-step
                counts[0] = 0
                counts[2] = 0
                counts[3] = 0
                counts[1] = measure_static_pairs(veh, obs, n_obs, verts, pos, rot, radii, t, margin, ob_analytic,
                                                 ob_dist, ob_normal, ob_meas, coal_ob, scratch, gjk_work, gjk_iwork)
                vv_ptr[0] = 0
                vv_ptr[1] = 0
            elif not prepare_pairs(veh, obs, n_obs, verts, pos, rot, radii, t, margin, broad,
                                   ob_analytic, ob_dist, ob_normal, ob_meas,
                                   vv_a, vv_b, vv_flag, vv_dist, vv_normal, vv_ptr, vv_idx, vv_sign,
                                   adj_ptr, adj_idx, coal_ob, coal_vv, counts, scratch, gjk_work, gjk_iwork):
                return k, ST_GROW
            if counts[1] + counts[2] > 0:
                return k, ST_COAL
            if registered:
                return k, ST_METHOD
        ready = False
        # latching phases: all from the same state, before anyone is controlled
        for i in range(N if any_latch else 0):
            wait[i] = waiting(phase, adj_idx, adj_inner, adj_ptr[i], adj_ptr[i + 1])
        for i in range(N if any_latch else 0):
            old = phase[i]
            new = update_phase(veh[i], old, pos[i], vel[i], rot[i], adj_n, adj_ptr[i], adj_ptr[i + 1], wait[i])
            if new != old:
                phase[i] = new
                if new == PHASE_LATCHING and acc[i, A_CAPTURE_T] < 0.0:
                    acc[i, A_CAPTURE_T] = t
                if new == PHASE_LATCHED:
                    acc[i, A_LATCH_T] = t
                    acc[i, A_LATCH_SPEED] = math.sqrt(vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2)
        K = max(M, S)
        for i in range(N):
            deg = vv_ptr[i + 1] - vv_ptr[i]
            if M + deg > K:
                K = M + deg
        if K > cap:
            cap = max(K, 2 * cap)
            sc_n = np.zeros((cap, 3))
            sc_d = np.zeros(cap)
            sc_u = np.zeros((cap, 3))
            sc_vis = np.zeros(cap, np.bool_)
        collided = False
        record = (k % rec_every == 0) or (k == total_steps)
        ri = r_count[0]
        for i in range(N):
            rec = veh[i]
            cnt = np.int64(0)   # not the literal 0: numba would also compile the callees for Literal[int](0)
            clear = math.inf       # everything the vehicle is not latching with
            clear_mate = math.inf  # its latching mates
            sensing = rec.has_sensor == SENSOR_MODEL and M > 0
            lidar = rec.has_sensor == SENSOR_LIDAR
            if sensing:
                # what the vehicle knows of the static obstacles (field of view, range, noise,
                # rate, memory); the true distances still give clearance and collisions
                sense_obstacles(rec.sensor, rec.index, k, t, pos[i], rot[i], ob_dist[i * M:(i + 1) * M],
                                ob_normal[i * M:(i + 1) * M], ob_meas[i * M:(i + 1) * M], M,
                                sense_mem[i * S:i * S + M], s_d, s_n, s_vis)
            unseen = False
            near = False   # a lidar vehicle: an obstacle is within its detection range
            for j in range(M):
                p = i * M + j
                measured = ob_meas[p] != 0
                d = ob_dist[p]
                if measured and d < clear:
                    clear = d
                if lidar:
                    # the obstacles it knows are its lidar groups (below), not these pairs
                    if measured and d < rec.detection_range:
                        near = True
                    continue
                if sensing:
                    if measured and d < rec.detection_range and not s_vis[j]:
                        unseen = True
                    if not s_vis[j]:
                        continue
                    if measured and abs(s_d[j] - d) > acc[i, A_RANGE_ERR]:
                        acc[i, A_RANGE_ERR] = abs(s_d[j] - d)
                    sc_d[cnt] = s_d[j]
                    for c in range(3):
                        sc_n[cnt, c] = s_n[j, c]
                        sc_u[cnt, c] = 0.0
                    sc_vis[cnt] = s_d[j] < rec.detection_range
                else:
                    if not measured:
                        continue
                    sc_d[cnt] = d
                    for c in range(3):
                        sc_n[cnt, c] = ob_normal[p, c]
                        sc_u[cnt, c] = 0.0
                    sc_vis[cnt] = d < rec.detection_range
                cnt += 1
            if lidar:
                nearest = math.inf
                for g in range(i * S, i * S + S):
                    if sense_mem[g, MEM_VALID] == 0.0:
                        continue
                    d = sense_mem[g, MEM_D]
                    sc_d[cnt] = d
                    for c in range(3):
                        sc_n[cnt, c] = sense_mem[g, MEM_N + c]
                        sc_u[cnt, c] = 0.0
                    sc_vis[cnt] = d < rec.detection_range
                    if sc_vis[cnt] and d < nearest:
                        nearest = d
                    cnt += 1
                # the groups stand for no obstacle in particular: unseen when nothing within the
                # range is known, range error of the nearest group against the true clearance
                unseen = near and nearest == math.inf
                if near and nearest < math.inf and abs(nearest - clear) > acc[i, A_RANGE_ERR]:
                    acc[i, A_RANGE_ERR] = abs(nearest - clear)
            n_static = cnt
            deg = vv_ptr[i + 1] - vv_ptr[i]
            if deg > acc[i, A_MAX_PAIRS]:
                acc[i, A_MAX_PAIRS] = deg
            for e in range(vv_ptr[i], vv_ptr[i + 1]):
                p = vv_idx[e]
                s = vv_sign[e]
                o = vv_b[p] if s > 0.0 else vv_a[p]
                d = vv_dist[p]
                adjacent = (vv_flag[p] & VV_ADJACENT) != 0
                if adjacent and phase[i] != PHASE_FREE and phase[o] != PHASE_FREE:
                    # latching mates: contact is intended, and they are not obstacles to each other
                    if d < clear_mate:
                        clear_mate = d
                    continue
                if d < clear:
                    clear = d
                if phase[i] != PHASE_FREE:
                    # a latching vehicle closes its gap on the path its capture test checked
                    # (latching.outside_adjacent_slots): it leaves avoiding it to the free vehicles
                    continue
                sc_d[cnt] = d
                for c in range(3):
                    sc_n[cnt, c] = s * vv_normal[p, c]
                    sc_u[cnt, c] = vel[o, c]
                sc_vis[cnt] = d < rec.detection_range
                cnt += 1
            lowest = min(clear, clear_mate)
            if lowest < acc[i, A_MIN_CLEAR]:
                acc[i, A_MIN_CLEAR] = lowest
                acc[i, A_MIN_CLEAR_T] = t
            if clear < acc[i, A_MIN_FREE]:
                acc[i, A_MIN_FREE] = clear
                acc[i, A_MIN_FREE_T] = t
            if clear_mate < acc[i, A_CONTACT]:
                acc[i, A_CONTACT] = clear_mate
            if clear <= 0.0:
                collided = True
                if acc[i, A_FIRST_COLL] < 0.0:
                    acc[i, A_FIRST_COLL] = t
            for c in range(rec.n_act):
                u_all[i, c] = u_prev[i, c]     # warm start of the bounded allocation
            f_b = fb[i]
            t_b = tb[i]
            if rec.controller == CTRL_APF or rec.controller == CTRL_CBF or rec.controller == CTRL_REGISTERED:
                wgt, V, sat, thr, e_w, e_f, e_t = _baseline_control(
                    rec, t, dt, pos[i], vel[i], rot[i], omg[i], cstate[i], sc_n, sc_d, sc_vis, cnt,
                    env_kind, gravity, orbit_rate, u_all[i], f_b, t_b, work)
            else:
                wgt, V, sat, thr, e_w, e_f, e_t = vehicle_control_fleet(
                    rec, t, dt, pos[i], vel[i], rot[i], omg[i], cstate[i], sc_n, sc_d, sc_vis, cnt, n_static, sc_u,
                    axis, phase[i], wait[i], env_kind, gravity, orbit_rate, u_all[i], f_b, t_b, work)
            if e_w > acc[i, A_WRENCH_ERR]:
                acc[i, A_WRENCH_ERR] = e_w
            if e_f > acc[i, A_FORCE_ERR]:
                acc[i, A_FORCE_ERR] = e_f
            if e_t > acc[i, A_TORQUE_ERR]:
                acc[i, A_TORQUE_ERR] = e_t
            for c in range(rec.n_act):
                if u_all[i, c] > acc[i, A_U_MAX]:
                    acc[i, A_U_MAX] = u_all[i, c]
                if u_all[i, c] < acc[i, A_U_MIN]:
                    acc[i, A_U_MIN] = u_all[i, c]
            err = 0.0
            for c in range(3):
                err += (pos[i, c] - rec.goal_pos[c]) ** 2
            if math.sqrt(err) >= rec.goal_tol:
                acc[i, A_LAST_OUT] = t
            if record or (collided and stop_on_collision):
                # a recording array with no room along the vehicle axis is a field not recorded
                r_t[ri] = t
                for c in range(3):
                    if r_pos.shape[1]:
                        r_pos[ri, i, c] = pos[i, c]
                    if r_vel.shape[1]:
                        r_vel[ri, i, c] = vel[i, c]
                    if r_omg.shape[1]:
                        r_omg[ri, i, c] = omg[i, c]
                    if r_torque.shape[1]:
                        r_torque[ri, i, c] = t_b[c]
                    if r_force.shape[1]:
                        r_force[ri, i, c] = (rot[i, c, 0] * f_b[0] + rot[i, c, 1] * f_b[1] + rot[i, c, 2] * f_b[2])
                    if r_rot.shape[1]:
                        for c2 in range(3):
                            r_rot[ri, i, c, c2] = rot[i, c, c2]
                if r_u.shape[1]:
                    for c in range(min(U, r_u.shape[2])):
                        r_u[ri, i, c] = u_all[i, c]
                if r_clear.shape[1]:
                    r_clear[ri, i] = clear
                if r_weight.shape[1]:
                    r_weight[ri, i] = wgt
                if r_lyap.shape[1]:
                    r_lyap[ri, i] = V
                if r_phase.shape[1]:
                    r_phase[ri, i] = phase[i]
            tn = math.sqrt(t_b[0] ** 2 + t_b[1] ** 2 + t_b[2] ** 2)
            if tn > acc[i, A_PEAK_TORQUE]:
                acc[i, A_PEAK_TORQUE] = tn
            if not math.isnan(acc[i, A_V_PREV]):
                if V - acc[i, A_V_PREV] > acc[i, A_MAX_DV]:
                    acc[i, A_MAX_DV] = V - acc[i, A_V_PREV]
                for c in range(rec.n_act):
                    du = abs(u_all[i, c] - u_prev[i, c]) / dt
                    if du > acc[i, A_PEAK_DU]:
                        acc[i, A_PEAK_DU] = du
            acc[i, A_V_PREV] = V
            for c in range(rec.n_act):
                u_prev[i, c] = u_all[i, c]
            if k < total_steps:
                acc[i, A_STEPS] += 1.0
                if wgt > 0.0:
                    acc[i, A_ACTIVE] += 1.0
                if sat:
                    acc[i, A_SAT] += 1.0
                if cstate[i, CS_CBF_INFEASIBLE] > 0.0:
                    acc[i, A_CBF_INF] += 1.0
                if unseen:
                    acc[i, A_UNSEEN] += 1.0
                acc[i, A_EFFORT] += thr * dt
                fx = external_force(env_kind, gravity, orbit_rate, rec.mass, pos[i], vel[i])
                net = 0.0
                for c in range(3):
                    net += (rot[i, c, 0] * f_b[0] + rot[i, c, 1] * f_b[1] + rot[i, c, 2] * f_b[2] + fx[c]) ** 2
                acc[i, A_NET_IMPULSE] += math.sqrt(net) * dt
                if rec.model != MODEL_FULLY_ACTUATED:
                    pw = 0.0
                    for c in range(rec.n_act):
                        pw += rec.k_m * u_all[i, c] ** 3
                    acc[i, A_ROTOR_ENERGY] += pw * dt
                if rec.ref_kind != 0:
                    xr, _, _, _, _ = _reference_state(rec, t)
                    te = math.sqrt((pos[i, 0] - xr[0]) ** 2 + (pos[i, 1] - xr[1]) ** 2 + (pos[i, 2] - xr[2]) ** 2)
                    acc[i, A_TRACK_SQ] += te * te
                    if te > acc[i, A_TRACK_MAX]:
                        acc[i, A_TRACK_MAX] = te
        if record or (collided and stop_on_collision):
            r_count[0] += 1
        if collided and stop_on_collision:
            return k, ST_STOPPED
        if k >= total_steps:
            return k + 1, ST_DONE
        for i in range(N):
            rec = veh[i]
            x0 = pos[i, 0]
            y0 = pos[i, 1]
            z0 = pos[i, 2]
            integrate_period(rec, i, pos, vel, rot, omg, cstate, u_all, fb, tb, h_sub, substeps, env_kind, gravity,
                             orbit_rate, lag_w, lag_f, lag_t)
            acc[i, A_PATH] += math.sqrt((pos[i, 0] - x0) ** 2 + (pos[i, 1] - y0) ** 2 + (pos[i, 2] - z0) ** 2)
        k += 1
    return k, ST_DONE
