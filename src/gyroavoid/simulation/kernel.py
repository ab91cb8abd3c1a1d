"""The compiled closed loop: proximity → controller → zero-order-hold dynamics → record.

:func:`advance_world` advances one world (N vehicles, M obstacles) through ``n_eval``
controller evaluations. Pairs flagged analytic are measured here with the closed-form
kernels; the others (``pair_analytic == 0``) must be filled in by the caller through coal
before each call, which is why the caller then asks for one evaluation at a time.
The single-run simulator and the batch simulator both run this function.
"""
from __future__ import annotations

import math

import numpy as np

from .._jit import jit
from ..control.fully_actuated import algorithm1
from ..control.gyroscopic import VD_BRAKE, admissible_desired_velocity, engagement, total_gyroscopic_force
from ..control.underactuated import CS_FLAG, CS_U, algorithm2
from ..dynamics.actuators import MAX_ACTUATORS, quadrotor_mix
from ..dynamics.external import external_force, external_force_rate
from ..geometry.so3 import matvec3
from .reference import reference_state, desired_state
from ..dynamics.integrator import rkmk4_step
from ..geometry.distance_kernels import pair_signed_distance
from .world import CTRL_NONE, MODEL_FULLY_ACTUATED

__all__ = ["N_ACC", "A_MIN_CLEAR", "A_FIRST_COLL", "A_PATH", "A_EFFORT", "A_ACTIVE", "A_LAST_OUT",
           "A_SAT", "A_STEPS", "A_MIN_CLEAR_T", "A_TRACK_SQ", "A_TRACK_MAX", "A_PEAK_TORQUE", "A_PEAK_DU", "A_V_PREV", "A_MAX_DV", "new_accumulators", "compute_pairs", "advance_world"]

# Per-vehicle accumulators (columns of ``acc``)
A_MIN_CLEAR = 0    # smallest true clearance so far, m
A_FIRST_COLL = 1   # time of the first collision, s (−1: none)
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
N_ACC = 16


def new_accumulators(n: int) -> np.ndarray:
    acc = np.zeros((n, N_ACC))
    acc[:, A_MIN_CLEAR] = np.inf
    acc[:, A_FIRST_COLL] = -1.0
    acc[:, A_LAST_OUT] = -1.0
    acc[:, A_V_PREV] = np.nan
    acc[:, A_MAX_DV] = -np.inf
    return acc


@jit
def compute_pairs(veh, obs, pos, rot, pair_a, pair_b, pair_bveh, pair_analytic, pair_dist, pair_normal):
    """Closed-form signed distances and normals for every analytic pair (eq. 5)."""
    pa = np.empty(3)
    pb = np.empty(3)
    n = np.empty(3)
    for p in range(pair_a.shape[0]):
        if pair_analytic[p] == 0:
            continue
        i = pair_a[p]
        j = pair_b[p]
        if pair_bveh[p] == 1:
            d = pair_signed_distance(veh[i].shape_kind, veh[i].shape_prm, pos[i], rot[i],
                                     veh[j].shape_kind, veh[j].shape_prm, pos[j], rot[j], pa, pb, n)
        else:
            d = pair_signed_distance(veh[i].shape_kind, veh[i].shape_prm, pos[i], rot[i],
                                     obs[j].kind, obs[j].prm, obs[j].pos, obs[j].R, pa, pb, n)
        pair_dist[p] = d
        for c in range(3):
            pair_normal[p, c] = n[c]


@jit
def vehicle_control(rec, t, dt, x, v, R, w, cst, normals, dists, visible, count,
                    env_kind, gravity, orbit_rate, u):
    """One controller evaluation for one vehicle.

    Writes actuator commands into ``u`` (thrusts N for thrusters, rotor speeds rad/s for
    rotors); returns (f_body (3,) N, τ_body (3,) N m, avoidance weight, Lyapunov value
    (V of eq. 9 or V₂ of eq. 26), saturated flag, thrust impulse rate Σ|thrust_i| N).
    """
    f_body = np.zeros(3)
    tau_body = np.zeros(3)
    for i in range(u.shape[0]):
        u[i] = 0.0
    if rec.controller == CTRL_NONE:
        xd, vd, ad, jd, sd = desired_state(rec, t, 0.0)
        V = 0.0
        for i in range(3):
            V += 0.5 * rec.k_x * (x[i] - xd[i]) ** 2 + 0.5 * rec.mass * (v[i] - vd[i]) ** 2
        return f_body, tau_body, 0.0, V, False, 0.0
    f_ext = external_force(env_kind, gravity, orbit_rate, rec.mass, x, v)
    f_gyro, weight = total_gyroscopic_force(v, normals, dists, visible, count, rec.k_g, rec.v_max,
                                            rec.detection_range, rec.activation,
                                            rec.distance_band, rec.heading_band, rec.gyro_force_limit)
    xd, vd, ad, jd, sd = desired_state(rec, t, weight)
    saturated = False
    thrust_sum = 0.0
    if rec.model == MODEL_FULLY_ACTUATED:
        Rd = np.empty((3, 3))
        for r in range(3):
            for c in range(3):
                Rd[r, c] = rec.goal_R[r, c] if rec.has_goal_att == 1 else R[r, c]
        z = np.zeros(3)
        algorithm1(rec.mass, rec.J, rec.k_x, rec.k_v, rec.K_R, rec.K_w, rec.vd_rule, rec.B_pinv, rec.n_act,
                   x, v, R, w, xd, vd, ad, Rd, z, z, f_ext, f_gyro, weight, u)
        # the wrench the thrusters actually produce: B u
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
        vd_eff = admissible_desired_velocity(vd, f_gyro, weight, rec.vd_rule)
        for i in range(3):
            V += 0.5 * rec.k_x * (x[i] - xd[i]) ** 2 + 0.5 * rec.mass * (v[i] - vd_eff[i]) ** 2
    else:
        vd_eff = admissible_desired_velocity(vd, f_gyro, weight, rec.vd_rule)
        if rec.vd_rule == VD_BRAKE:
            keep = 1.0 - engagement(weight)
            ad = ad * keep
            jd = jd * keep
            sd = sd * keep
        Re = matvec3(R, rec.e)
        acc = (f_ext + Re * cst[CS_U]) / rec.mass
        f_ext_dot = external_force_rate(env_kind, orbit_rate, rec.mass, v, acc)
        thrust, tau_cmd, V = algorithm2(rec.mass, rec.J, rec.e, rec.k_x, rec.k_v, rec.k_eta, rec.k_zeta,
                                        rec.k_yaw, rec.u_floor, rec.derivatives, dt,
                                        x, v, R, w, xd, vd_eff, ad, jd, sd, f_ext, f_ext_dot, f_gyro, cst)
        sat, thrust_app, tau_app = quadrotor_mix(rec.k_t, rec.k_m, rec.arm, thrust, tau_cmd,
                                                 rec.rotor_min, rec.rotor_max, u[:4])
        saturated = sat or cst[CS_FLAG] > 0.0
        for i in range(3):
            f_body[i] = rec.e[i] * thrust_app
            tau_body[i] = tau_app[i]
        thrust_sum = thrust_app
    return f_body, tau_body, weight, V, saturated, thrust_sum


@jit
def advance_world(veh, obs, n_obs, pos, vel, rot, omg, cstate,
                  pair_a, pair_b, pair_bveh, pair_analytic, pair_dist, pair_normal,
                  vp_ptr, vp_idx, vp_sign, env_kind, gravity, orbit_rate,
                  dt, substeps, k0, n_eval, total_steps, rec_every, stop_on_collision,
                  r_count, r_t, r_pos, r_vel, r_rot, r_omg, r_clear, r_u, r_force, r_torque, r_weight, r_lyap,
                  acc, u_prev, sc_n, sc_d, sc_vis):
    """Run controller evaluations k0 … k0 + n_eval − 1 (evaluation k at t = k dt).

    Evaluation ``total_steps`` is the final one: it measures, controls and records but does
    not integrate. Returns the index of the next evaluation, or −1 when stopped at a collision.
    """
    N = veh.shape[0]
    U = MAX_ACTUATORS
    u_all = np.zeros((N, U))
    fb = np.zeros((N, 3))
    tb = np.zeros((N, 3))
    h_sub = dt / substeps
    for k in range(k0, k0 + n_eval):
        t = k * dt
        compute_pairs(veh, obs, pos, rot, pair_a, pair_b, pair_bveh, pair_analytic, pair_dist, pair_normal)
        collided = False
        record = (k % rec_every == 0) or (k == total_steps)
        ri = r_count[0]
        for i in range(N):
            rec = veh[i]
            cnt = 0
            clear = math.inf
            for e in range(vp_ptr[i], vp_ptr[i + 1]):
                p = vp_idx[e]
                if pair_bveh[p] == 0 and t < obs[pair_b[p]].appears_at:
                    continue
                d = pair_dist[p]
                if d < clear:
                    clear = d
                sc_d[i, cnt] = d
                s = vp_sign[e]
                for c in range(3):
                    sc_n[i, cnt, c] = s * pair_normal[p, c]
                sc_vis[i, cnt] = d < rec.detection_range
                cnt += 1
            if clear < acc[i, A_MIN_CLEAR]:
                acc[i, A_MIN_CLEAR] = clear
                acc[i, A_MIN_CLEAR_T] = t
            if clear <= 0.0:
                collided = True
                if acc[i, A_FIRST_COLL] < 0.0:
                    acc[i, A_FIRST_COLL] = t
            f_b, t_b, wgt, V, sat, thr = vehicle_control(rec, t, dt, pos[i], vel[i], rot[i], omg[i], cstate[i],
                                                    sc_n[i], sc_d[i], sc_vis[i], cnt,
                                                    env_kind, gravity, orbit_rate, u_all[i])
            for c in range(3):
                fb[i, c] = f_b[c]
                tb[i, c] = t_b[c]
            err = 0.0
            for c in range(3):
                err += (pos[i, c] - rec.goal_pos[c]) ** 2
            if math.sqrt(err) >= rec.goal_tol:
                acc[i, A_LAST_OUT] = t
            if record or (collided and stop_on_collision):
                r_t[ri] = t
                for c in range(3):
                    r_pos[ri, i, c] = pos[i, c]
                    r_vel[ri, i, c] = vel[i, c]
                    r_omg[ri, i, c] = omg[i, c]
                    r_torque[ri, i, c] = t_b[c]
                    r_force[ri, i, c] = (rot[i, c, 0] * f_b[0] + rot[i, c, 1] * f_b[1] + rot[i, c, 2] * f_b[2])
                    for c2 in range(3):
                        r_rot[ri, i, c, c2] = rot[i, c, c2]
                for c in range(U):
                    r_u[ri, i, c] = u_all[i, c]
                r_clear[ri, i] = clear
                r_weight[ri, i] = wgt
                r_lyap[ri, i] = V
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
            return -1
        if k >= total_steps:
            return k + 1
        for i in range(N):
            rec = veh[i]
            x0 = pos[i, 0]
            y0 = pos[i, 1]
            z0 = pos[i, 2]
            for s in range(substeps):
                rkmk4_step(pos[i], vel[i], rot[i], omg[i], h_sub, rec.mass, rec.J, fb[i], tb[i],
                           env_kind, gravity, orbit_rate)
            acc[i, A_PATH] += math.sqrt((pos[i, 0] - x0) ** 2 + (pos[i, 1] - y0) ** 2 + (pos[i, 2] - z0) ** 2)
    return k0 + n_eval
