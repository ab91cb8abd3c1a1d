"""The compiled closed loop: proximity → latching → controller → zero-order-hold dynamics → record.

:func:`advance_world` advances one world (N vehicles, M obstacles) through controller
evaluations. Before each evaluation :func:`prepare_pairs` runs the broad phase
(:mod:`gyroavoid.simulation.broadphase`) and measures every closed-form pair; the pairs
that need coal are listed, and when there are any the kernel returns (status
``ST_COAL``) so that the caller measures them and calls again with ``pairs_ready``. When no
pair needs coal the kernel keeps going on its own, so a run with closed-form shapes only
is a single call. The single-run simulator and the batch simulator both run this function.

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

from .._jit import jit
from ..control.activation import ACTIVATION_SMOOTH
from ..control.apf import apf_force
from ..control.cbf import cbf_filter
from ..control.fully_actuated import algorithm1
from ..control.gyroscopic import VD_BRAKE, admissible_desired_velocity, engagement, total_gyroscopic_force
from ..control.moving import moving_gyroscopic_sum
from ..control.underactuated import CS_FLAG, CS_U, algorithm2
from ..dynamics.actuators import MAX_ACTUATORS, quadrotor_mix
from ..dynamics.external import external_force, external_force_rate
from ..geometry.so3 import matvec3
from .reference import reference_state, desired_state
from ..dynamics.integrator import rkmk4_step
from ..geometry.distance_kernels import is_analytic_pair, pair_signed_distance
from .broadphase import candidate_pairs
from .latching import PHASE_FREE, PHASE_LATCHED, PHASE_LATCHING, latching_target, update_phase, waiting
from .world import CTRL_APF, CTRL_GYROSCOPIC, CTRL_NONE, MODEL_FULLY_ACTUATED, VV_ADJACENT, VV_ANALYTIC

__all__ = ["N_ACC", "A_MIN_CLEAR", "A_FIRST_COLL", "A_PATH", "A_EFFORT", "A_ACTIVE", "A_LAST_OUT",
           "A_SAT", "A_STEPS", "A_MIN_CLEAR_T", "A_TRACK_SQ", "A_TRACK_MAX", "A_PEAK_TORQUE", "A_PEAK_DU",
           "A_V_PREV", "A_MAX_DV", "A_CBF_INF", "CS_CBF_INFEASIBLE", "A_MIN_FREE", "A_MIN_FREE_T", "A_CONTACT", "A_CAPTURE_T", "A_LATCH_T",
           "A_LATCH_SPEED", "A_MAX_PAIRS", "ST_DONE", "ST_COAL", "ST_GROW", "ST_STOPPED",
           "new_accumulators", "prepare_pairs", "vehicle_control", "vehicle_control_fleet", "advance_world"]

CS_CBF_INFEASIBLE = 16   # controller-memory slot: 1 when the last CBF programme was infeasible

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
N_ACC = 24

# advance_world status
ST_DONE = 0      # the requested evaluations ran (or the run is complete)
ST_COAL = 1      # stopped before evaluation k: the coal pairs listed in coal_ob / coal_vv need measuring
ST_GROW = 2      # stopped before evaluation k: more vehicle–vehicle pair capacity needed (counts[3])
ST_STOPPED = 3   # stopped at a collision (stop_on_collision)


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
    return acc


@jit
def prepare_pairs(veh, obs, n_obs, pos, rot, radii, t, margin, broad,
                  ob_analytic, ob_dist, ob_normal, ob_meas,
                  vv_a, vv_b, vv_flag, vv_dist, vv_normal, vv_ptr, vv_idx, vv_sign,
                  adj_ptr, adj_idx, coal_ob, coal_vv, counts):
    """Broad phase and closed-form narrow phase (eq. 5) for the state at time t.

    Vehicle–obstacle pairs: closed-form ones are always measured; coal ones are listed in
    ``coal_ob`` when their bounding spheres are closer than ``margin`` (else unmeasured).
    Vehicle–vehicle pairs: the broad-phase candidates (bounding-sphere gap < margin) are
    written to ``vv_*`` with their CSR index; closed-form ones are measured, the others
    listed in ``coal_vv``. ``counts`` = (pairs, coal obstacle pairs, coal vehicle pairs,
    candidates found). Returns False (and writes nothing else) when the candidates do
    not fit in ``vv_a``: grow to ``counts[3]`` and call again.
    """
    N = veh.shape[0]
    M = n_obs
    pa = np.empty(3)
    pb = np.empty(3)
    nn = np.empty(3)
    nvv = candidate_pairs(broad, pos, radii, margin, vv_a, vv_b)
    counts[3] = nvv
    if nvv > vv_a.shape[0]:
        return False
    nco = 0
    for i in range(N):
        for j in range(M):
            p = i * M + j
            if t < obs[j].appears_at:
                ob_meas[p] = 0
                continue
            if ob_analytic[p] == 1:
                d = pair_signed_distance(veh[i].shape_kind, veh[i].shape_prm, pos[i], rot[i],
                                         obs[j].kind, obs[j].prm, obs[j].pos, obs[j].R, pa, pb, nn)
                ob_dist[p] = d
                for c in range(3):
                    ob_normal[p, c] = nn[c]
                ob_meas[p] = 1
            else:
                dx = pos[i, 0] - obs[j].pos[0]
                dy = pos[i, 1] - obs[j].pos[1]
                dz = pos[i, 2] - obs[j].pos[2]
                if math.sqrt(dx * dx + dy * dy + dz * dz) - radii[i] - obs[j].bound_r < margin:
                    ob_meas[p] = 1
                    coal_ob[nco] = p
                    nco += 1
                else:
                    ob_meas[p] = 0
    ncv = 0
    for p in range(nvv):
        a = vv_a[p]
        b = vv_b[p]
        flag = 0
        for e in range(adj_ptr[a], adj_ptr[a + 1]):
            if adj_idx[e] == b:
                flag |= VV_ADJACENT
                break
        if is_analytic_pair(veh[a].shape_kind, veh[b].shape_kind):
            flag |= VV_ANALYTIC
            d = pair_signed_distance(veh[a].shape_kind, veh[a].shape_prm, pos[a], rot[a],
                                     veh[b].shape_kind, veh[b].shape_prm, pos[b], rot[b], pa, pb, nn)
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
    rotors); returns (f_body (3,) N, τ_body (3,) N m, avoidance weight, Lyapunov value
    (V of eq. 9 or V₂ of eq. 26), saturated flag, thrust impulse rate Σ|thrust_i| N).
    Same as :func:`vehicle_control_fleet` with every entry static and no latching.
    """
    return vehicle_control_fleet(rec, t, dt, x, v, R, w, cst, normals, dists, visible, count, count, normals,
                                 0, PHASE_FREE, False, env_kind, gravity, orbit_rate, u)


@jit
def _apply_model(rec, dt, x, v, R, w, cst, xd, vd, ad, jd, sd, f_ext, f_avoid, weight, env_kind, orbit_rate, u,
                 f_body, tau_body):
    """Algorithm 1 or 2 with the avoidance term ``f_avoid`` (activation ``weight``) and the
    actuator model; writes the applied body wrench; returns (V, saturated, thrust impulse rate).
    ẋ_d is made admissible for condition (12) here (identity when weight = 0)."""
    saturated = False
    thrust_sum = 0.0
    vd_eff = admissible_desired_velocity(vd, f_avoid, weight, rec.vd_rule)
    if rec.model == MODEL_FULLY_ACTUATED:
        Rd = np.empty((3, 3))
        for r in range(3):
            for c in range(3):
                Rd[r, c] = rec.goal_R[r, c] if rec.has_goal_att == 1 else R[r, c]
        z = np.zeros(3)
        algorithm1(rec.mass, rec.J, rec.k_x, rec.k_v, rec.K_R, rec.K_w, rec.vd_rule, rec.B_pinv, rec.n_act,
                   x, v, R, w, xd, vd, ad, Rd, z, z, f_ext, f_avoid, weight, u)
        for r in range(3):
            s_t = 0.0
            s_f = 0.0
            for c in range(rec.n_act):
                s_t += rec.B[r, c] * u[c]
                s_f += rec.B[3 + r, c] * u[c]
            tau_body[r] = s_t
            f_body[r] = s_f
        for c in range(rec.n_act):
            thrust_sum += abs(u[c])
        V = 0.0
        for i in range(3):
            V += 0.5 * rec.k_x * (x[i] - xd[i]) ** 2 + 0.5 * rec.mass * (v[i] - vd_eff[i]) ** 2
    else:
        if rec.vd_rule == VD_BRAKE and weight > 0.0:
            keep = 1.0 - engagement(weight)
            ad = ad * keep
            jd = jd * keep
            sd = sd * keep
        Re = matvec3(R, rec.e)
        acc = (f_ext + Re * cst[CS_U]) / rec.mass
        f_ext_dot = external_force_rate(env_kind, orbit_rate, rec.mass, v, acc)
        thrust, tau_cmd, V = algorithm2(rec.mass, rec.J, rec.e, rec.k_x, rec.k_v, rec.k_eta, rec.k_zeta,
                                        rec.k_yaw, rec.u_floor, rec.derivatives, dt,
                                        x, v, R, w, xd, vd_eff, ad, jd, sd, f_ext, f_ext_dot, f_avoid, cst)
        sat, thrust_app, tau_app = quadrotor_mix(rec.k_t, rec.k_m, rec.arm, thrust, tau_cmd,
                                                 rec.rotor_min, rec.rotor_max, u[:4])
        saturated = sat or cst[CS_FLAG] > 0.0
        for i in range(3):
            f_body[i] = rec.e[i] * thrust_app
            tau_body[i] = tau_app[i]
        thrust_sum = thrust_app
    return V, saturated, thrust_sum


@jit
def _baseline_control(rec, t, dt, x, v, R, w, cst, normals, dists, visible, count, env_kind, orbit_rate, f_ext, u):
    """The baselines behind the same interface: the avoidance term of eq. (6)/(19) is the
    APF repulsion (control/apf.py) or the CBF correction (control/cbf.py) instead of Γẋ.
    Condition (12) is the gyroscopic term's: the desired state is the plain one here."""
    f_body = np.zeros(3)
    tau_body = np.zeros(3)
    xd, vd, ad, jd, sd = desired_state(rec, t, 0.0)
    if rec.controller == CTRL_APF:
        band = rec.distance_band if rec.activation == ACTIVATION_SMOOTH else 0.0
        f_avoid, weight = apf_force(normals, dists, visible, count, rec.apf_gain, rec.apf_range, band)
    else:
        f_nom = np.empty(3)
        for i in range(3):
            f_nom[i] = rec.mass * ad[i] - rec.k_x * (x[i] - xd[i]) - rec.k_v * (v[i] - vd[i]) - f_ext[i]
        f_avoid, infeasible, weight = cbf_filter(rec.mass, f_nom, f_ext, v, normals, dists, visible, count,
                                                 rec.cbf_alpha0, rec.cbf_alpha1, rec.cbf_margin,
                                                 rec.cbf_force_limit)
        cst[CS_CBF_INFEASIBLE] = 1.0 if infeasible else 0.0
    V, saturated, thrust_sum = _apply_model(rec, dt, x, v, R, w, cst, xd, vd, ad, jd, sd, f_ext, f_avoid, 0.0,
                                            env_kind, orbit_rate, u, f_body, tau_body)
    return f_body, tau_body, weight, V, saturated, thrust_sum


@jit
def vehicle_control_fleet(rec, t, dt, x, v, R, w, cst, normals, dists, visible, count, n_static, velocities,
                          axis, phase, wait, env_kind, gravity, orbit_rate, u):
    """One controller evaluation for one vehicle of a fleet.

    Entries 0 … n_static − 1 of normals (K, 3), dists (K,), visible (K,) are static
    obstacles (eqs. 7–8); entries n_static … count − 1 are other vehicles moving at
    ``velocities`` (K, 3) m/s (:mod:`gyroavoid.control.moving`, rotation axis ``axis``).
    The sum is bounded by ``gyro_force_limit`` as a whole. ``phase`` is the vehicle's
    latching phase: while LATCHING or LATCHED the desired position is the saturated one of
    :func:`gyroavoid.simulation.latching.latching_target` (and V = k H(Δx) + ½ m ‖ẋ‖²).
    Returns as :func:`vehicle_control`.
    """
    f_body = np.zeros(3)
    tau_body = np.zeros(3)
    for i in range(u.shape[0]):
        u[i] = 0.0
    cst[CS_CBF_INFEASIBLE] = 0.0
    if rec.controller == CTRL_NONE:
        xd, vd, ad, jd, sd = desired_state(rec, t, 0.0)
        V = 0.0
        for i in range(3):
            V += 0.5 * rec.k_x * (x[i] - xd[i]) ** 2 + 0.5 * rec.mass * (v[i] - vd[i]) ** 2
        return f_body, tau_body, 0.0, V, False, 0.0
    f_ext = external_force(env_kind, gravity, orbit_rate, rec.mass, x, v)
    if rec.controller != CTRL_GYROSCOPIC:
        return _baseline_control(rec, t, dt, x, v, R, w, cst, normals, dists, visible, count,
                                 env_kind, orbit_rate, f_ext, u)
    n_mov = count - n_static
    if n_mov <= 0:
        f_gyro, weight = total_gyroscopic_force(v, normals, dists, visible, count, rec.k_g, rec.v_max,
                                                rec.detection_range, rec.activation,
                                                rec.distance_band, rec.heading_band, rec.gyro_force_limit)
    else:
        f_gyro, weight = total_gyroscopic_force(v, normals, dists, visible, n_static, rec.k_g, rec.v_max,
                                                rec.detection_range, rec.activation,
                                                rec.distance_band, rec.heading_band, 0.0)
        f_mov, w_mov = moving_gyroscopic_sum(v, normals[n_static:count], dists[n_static:count],
                                             velocities[n_static:count], visible[n_static:count], n_mov,
                                             rec.k_g, rec.v_max, rec.detection_range, rec.activation,
                                             rec.distance_band, rec.heading_band, axis)
        for c in range(3):
            f_gyro[c] += f_mov[c]
        if w_mov > weight:
            weight = w_mov
        if rec.gyro_force_limit > 0.0:
            f2 = f_gyro[0] * f_gyro[0] + f_gyro[1] * f_gyro[1] + f_gyro[2] * f_gyro[2]
            q = 1.0 / math.sqrt(1.0 + f2 / (rec.gyro_force_limit * rec.gyro_force_limit))
            for c in range(3):
                f_gyro[c] *= q
    latching = phase != PHASE_FREE or (rec.latch == 1 and rec.cruise_speed > 0.0 and rec.ref_kind == 0)
    H = 0.0
    if latching or wait:
        # the saturated spring of latching.py (speed-limited), towards the slot or the staging point
        target = rec.stage_pos if wait else rec.goal_pos
        if latching:
            xd, H = latching_target(rec, x, rec.app_speed if phase != PHASE_FREE else rec.cruise_speed, target)
        else:
            xd = target.copy()
            for c in range(3):
                H += 0.5 * rec.k_x * (x[c] - xd[c]) ** 2
            latching = True
        vd = np.zeros(3)
        ad = np.zeros(3)
        jd = np.zeros(3)
        sd = np.zeros(3)
    else:
        xd, vd, ad, jd, sd = desired_state(rec, t, weight)
    V, saturated, thrust_sum = _apply_model(rec, dt, x, v, R, w, cst, xd, vd, ad, jd, sd, f_ext, f_gyro, weight,
                                            env_kind, orbit_rate, u, f_body, tau_body)
    if latching and rec.model == MODEL_FULLY_ACTUATED:
        V = H
        for i in range(3):
            V += 0.5 * rec.mass * v[i] ** 2
    return f_body, tau_body, weight, V, saturated, thrust_sum




@jit
def advance_world(veh, obs, n_obs, pos, vel, rot, omg, cstate, radii, margin, broad, axis,
                  ob_analytic, ob_dist, ob_normal, ob_meas,
                  vv_a, vv_b, vv_flag, vv_dist, vv_normal, vv_ptr, vv_idx, vv_sign,
                  adj_ptr, adj_idx, adj_n, adj_inner, coal_ob, coal_vv, counts, phase,
                  env_kind, gravity, orbit_rate,
                  dt, substeps, k0, n_eval, total_steps, rec_every, stop_on_collision, pairs_ready,
                  r_count, r_t, r_pos, r_vel, r_rot, r_omg, r_clear, r_u, r_force, r_torque, r_weight, r_lyap,
                  r_phase, acc, u_prev):
    """Run controller evaluations k0 … k0 + n_eval − 1 (evaluation k at t = k dt).

    Evaluation ``total_steps`` is the final one: it measures, controls and records but does
    not integrate. ``pairs_ready``: the pairs of evaluation k0 were prepared by an earlier
    call (status ST_COAL) and their coal entries measured since. Returns (k, status): the
    next evaluation to run and ST_DONE, or the evaluation that could not start and
    ST_COAL / ST_GROW, or the evaluation that collided and ST_STOPPED.
    """
    N = veh.shape[0]
    M = n_obs
    U = MAX_ACTUATORS
    u_all = np.zeros((N, U))
    fb = np.zeros((N, 3))
    tb = np.zeros((N, 3))
    h_sub = dt / substeps
    wait = np.zeros(N, np.bool_)
    ready = pairs_ready
    k = k0
    while k < k0 + n_eval:
        t = k * dt
        if not ready:
            if not prepare_pairs(veh, obs, n_obs, pos, rot, radii, t, margin, broad,
                                 ob_analytic, ob_dist, ob_normal, ob_meas,
                                 vv_a, vv_b, vv_flag, vv_dist, vv_normal, vv_ptr, vv_idx, vv_sign,
                                 adj_ptr, adj_idx, coal_ob, coal_vv, counts):
                return k, ST_GROW
            if counts[1] + counts[2] > 0:
                return k, ST_COAL
        ready = False
        # latching phases: all from the same state, before anyone is controlled
        for i in range(N):
            wait[i] = waiting(phase, adj_idx, adj_inner, adj_ptr[i], adj_ptr[i + 1])
        for i in range(N):
            old = phase[i]
            new = update_phase(veh[i], old, pos[i], vel[i], rot[i], adj_n, adj_ptr[i], adj_ptr[i + 1], wait[i])
            if new != old:
                phase[i] = new
                if new == PHASE_LATCHING and acc[i, A_CAPTURE_T] < 0.0:
                    acc[i, A_CAPTURE_T] = t
                if new == PHASE_LATCHED:
                    acc[i, A_LATCH_T] = t
                    acc[i, A_LATCH_SPEED] = math.sqrt(vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2)
        K = M
        for i in range(N):
            deg = vv_ptr[i + 1] - vv_ptr[i]
            if M + deg > K:
                K = M + deg
        K = max(K, 1)
        sc_n = np.zeros((K, 3))
        sc_d = np.zeros(K)
        sc_u = np.zeros((K, 3))
        sc_vis = np.zeros(K, np.bool_)
        collided = False
        record = (k % rec_every == 0) or (k == total_steps)
        ri = r_count[0]
        for i in range(N):
            rec = veh[i]
            cnt = 0
            clear = math.inf       # everything the vehicle is not latching with
            clear_mate = math.inf  # its latching mates
            for j in range(M):
                p = i * M + j
                if ob_meas[p] == 0:
                    continue
                d = ob_dist[p]
                if d < clear:
                    clear = d
                sc_d[cnt] = d
                for c in range(3):
                    sc_n[cnt, c] = ob_normal[p, c]
                    sc_u[cnt, c] = 0.0
                sc_vis[cnt] = d < rec.detection_range
                cnt += 1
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
            f_b, t_b, wgt, V, sat, thr = vehicle_control_fleet(rec, t, dt, pos[i], vel[i], rot[i], omg[i],
                                                               cstate[i], sc_n, sc_d, sc_vis, cnt, n_static, sc_u,
                                                               axis, phase[i], wait[i], env_kind, gravity,
                                                               orbit_rate, u_all[i])
            for c in range(3):
                fb[i, c] = f_b[c]
                tb[i, c] = t_b[c]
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
                acc[i, A_EFFORT] += thr * dt
                if rec.ref_kind != 0:
                    xr, _, _, _, _ = reference_state(rec, t)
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
            for s in range(substeps):
                rkmk4_step(pos[i], vel[i], rot[i], omg[i], h_sub, rec.mass, rec.J, fb[i], tb[i],
                           env_kind, gravity, orbit_rate)
            acc[i, A_PATH] += math.sqrt((pos[i, 0] - x0) ** 2 + (pos[i, 1] - y0) ** 2 + (pos[i, 2] - z0) ** 2)
        k += 1
    return k, ST_DONE
