"""The compiled step of the Gymnasium environments, for W worlds of one vehicle each.

One call per environment step for all W worlds (a ``prange`` loop in the vector environment,
the serial compilation of the same function in the single one). Per world:

1. the policy's velocity command becomes the vehicle's reference line
   x_r(t) = x(t₀) + v_cmd (t − t₀), ẋ_r = v_cmd (``REF_LINE`` of simulation/reference.py), so
   the stabilising law of the vehicle (Algorithm 1 or 2, eq. 6/19) tracks it, with the
   gyroscopic term Γẋ and condition (12) when the safety layer is on;
2. :func:`~gyroavoid.simulation.kernel.advance_world` runs ``periods`` controller periods — the
   very loop of ``simulate`` and ``simulate_batch``, stopping at a contact;
3. :func:`~gyroavoid.simulation.kernel.measure_static_pairs` measures the obstacles at the new
   state (the next ``advance_world`` call reuses these measurements: ``pairs_ready``), and the
   observation, reward and outcome are written.

Nothing here is a control law; every law is the simulator's. No array is allocated per step:
every buffer belongs to the caller.
"""
from __future__ import annotations

import math

from ..._jit import jit, jit_parallel, prange
from ...control.gyroscopic import engagement
from ...simulation.kernel import ST_STOPPED, advance_world, measure_static_pairs
from ...simulation.reference import REF_LINE

MODE_IDLE = 0    # leave the world as it is (finished, waiting for its reset)
MODE_STEP = 1    # apply the action and advance
MODE_OBSERVE = 2  # just reset: measure and observe, reward 0

OUT_COLLISION = 1   # outcome bits
OUT_SUCCESS = 2
OUT_BOUNDS = 4

# columns of the per-world float outputs ``fout``
F_REWARD = 0
F_CLEARANCE = 1      # smallest signed distance to an obstacle at the new state, m
F_GOAL_DIST = 2      # ‖goal − x‖ at the new state, m
F_WEIGHT = 3         # largest activation weight of the gyroscopic term over the step's periods, 0…1
F_BRAKE = 4          # largest engagement σ(w) of condition (12) over the step (share of ẋ_d removed)
F_SPEED_CMD = 5      # ‖v_cmd‖ applied, m/s
N_FOUT = 6

BIG_STEPS = 1 << 62  # "final evaluation" of advance_world that never comes


@jit(inline="always")
def _observe(w, Mo, veh, obs, n_obs, pos, vel, rot, omg, radii, margin, ob_analytic, ob_dist, ob_normal,
             ob_meas, coal_ob, counts, vv_ptr, scratch, t, goal, k_near, sense_range, out):
    """Measure world w's obstacles at time t and write its observation row; returns
    (clearance m, ‖goal − x‖ m). Leaves the pair arrays as advance_world's one-vehicle branch
    does, so that the next step can pass ``pairs_ready``."""
    a = w * Mo
    M = n_obs[w]
    counts[4 * w] = 0
    counts[4 * w + 2] = 0
    counts[4 * w + 3] = 0
    counts[4 * w + 1] = measure_static_pairs(veh[w:w + 1], obs[a:a + Mo], M, pos[w:w + 1], rot[w:w + 1],
                                             radii[w:w + 1], t, margin[w], ob_analytic[a:a + Mo],
                                             ob_dist[a:a + Mo], ob_normal[a:a + Mo], ob_meas[a:a + Mo],
                                             coal_ob[a:a + Mo], scratch[w])
    vv_ptr[2 * w] = 0
    vv_ptr[2 * w + 1] = 0
    g2 = 0.0
    for c in range(3):
        out[w, c] = goal[w, c] - pos[w, c]
        g2 += (goal[w, c] - pos[w, c]) ** 2
        out[w, 3 + c] = vel[w, c]
        out[w, 15 + c] = omg[w, c]
        for c2 in range(3):
            out[w, 6 + 3 * c + c2] = rot[w, c, c2]
    # the k nearest measured obstacles, by increasing distance (ties by index); no allocation:
    # slot s takes the smallest (d, j) above the one of slot s − 1
    clear = math.inf
    for j in range(M):
        if ob_meas[a + j] != 0 and ob_dist[a + j] < clear:
            clear = ob_dist[a + j]
    last_d = -math.inf
    last_j = -1
    for s in range(k_near):
        best_d = math.inf
        best_j = -1
        for j in range(M):
            p = a + j
            if ob_meas[p] == 0:
                continue
            d = ob_dist[p]
            after = d > last_d or (d == last_d and j > last_j)
            if after and (best_j < 0 or d < best_d):
                best_d = d
                best_j = j
        base = 18 + 4 * s
        if best_j >= 0 and best_d < sense_range:
            out[w, base] = best_d
            for c in range(3):
                out[w, base + 1 + c] = ob_normal[a + best_j, c]
            last_d = best_d
            last_j = best_j
        else:
            out[w, base] = sense_range
            for c in range(3):
                out[w, base + 1 + c] = 0.0
            last_d = math.inf
    return clear, math.sqrt(g2)


def _step_all(mode, action, speed_limit, k, veh, obs, n_obs, pos, vel, rot, omg, cstate, radii, margin, broad,
              axis, ob_analytic, ob_dist, ob_normal, ob_meas, vv_a, vv_b, vv_flag, vv_dist, vv_normal, vv_ptr, vv_idx,
              vv_sign, adj_ptr, adj_idx, adj_n, adj_inner, coal_ob, coal_vv, counts, phase, env_kind, gravity,
              orbit_rate, dt, substeps, periods, r_count, r_t, r_pos, r_vel, r_rot, r_omg, r_clear, r_u, r_force,
              r_torque, r_weight, r_lyap, r_phase, acc, u_prev, sense_mem, scratch, goal, lo, hi, goal_radius,
              k_near, sense_range, w_progress, w_success, w_collision, w_bounds, obs_out, fout, outcome):
    """Advance every world whose ``mode`` is MODE_STEP by ``periods`` controller periods under
    its action, observe worlds in MODE_STEP or MODE_OBSERVE, leave MODE_IDLE worlds alone.

    Shapes (W worlds, Mo obstacle rows per world): action (W, 3) in [-1, 1] (scaled to
    ``speed_limit`` m/s, norm-clipped); k (W,) int64, each world's next evaluation index;
    the simulator arrays as :func:`gyroavoid.simulation.batch._pack_batch` with fixed Mo
    obstacle rows per world; r_t (W, periods), r_weight (W, periods, 1) and the other
    recordings with no room along the vehicle axis; scratch (W, 3, 3); goal, lo, hi (W, 3) m;
    obs_out (W, 18 + 4 k_near) float32; fout (W, N_FOUT); outcome (W,) int64 (OUT_* bits).
    """
    W = mode.shape[0]
    Mo = obs.shape[0] // W
    for w in prange(W):
        md = mode[w]
        if md == MODE_IDLE:
            continue
        a = w * Mo
        stopped = False
        wmax = 0.0
        smax = 0.0
        spd = 0.0
        g_prev = 0.0
        if md == MODE_STEP:
            ax = action[w, 0]
            ay = action[w, 1]
            az = action[w, 2]
            n = math.sqrt(ax * ax + ay * ay + az * az)
            s = speed_limit / max(1.0, n)
            vx = ax * s
            vy = ay * s
            vz = az * s
            spd = n * s
            t0 = k[w] * dt
            rec = veh[w]
            rec.ref_kind = REF_LINE
            rec.lookahead = 0.0
            rec.ref_prm[0] = pos[w, 0] - vx * t0
            rec.ref_prm[1] = pos[w, 1] - vy * t0
            rec.ref_prm[2] = pos[w, 2] - vz * t0
            rec.ref_prm[3] = vx
            rec.ref_prm[4] = vy
            rec.ref_prm[5] = vz
            for c in range(3):
                g_prev += (goal[w, c] - pos[w, c]) ** 2
            g_prev = math.sqrt(g_prev)
            r_count[w] = 0
            kk, st = advance_world(
                veh[w:w + 1], obs[a:a + Mo], n_obs[w], pos[w:w + 1], vel[w:w + 1], rot[w:w + 1], omg[w:w + 1],
                cstate[w:w + 1], radii[w:w + 1], margin[w], broad[w], axis[w],
                ob_analytic[a:a + Mo], ob_dist[a:a + Mo], ob_normal[a:a + Mo], ob_meas[a:a + Mo],
                vv_a[w:w + 1], vv_b[w:w + 1], vv_flag[w:w + 1], vv_dist[w:w + 1], vv_normal[w:w + 1],
                vv_ptr[2 * w:2 * w + 2], vv_idx[2 * w:2 * w + 2], vv_sign[2 * w:2 * w + 2],
                adj_ptr[2 * w:2 * w + 2], adj_idx, adj_n, adj_inner, coal_ob[a:a + Mo], coal_vv[w:w + 1],
                counts[4 * w:4 * w + 4], phase[w:w + 1], env_kind[w], gravity[w], orbit_rate[w],
                dt, substeps, k[w], periods, BIG_STEPS, 1, True, True,
                r_count[w:w + 1], r_t[w], r_pos[w], r_vel[w], r_rot[w], r_omg[w], r_clear[w], r_u[w], r_force[w],
                r_torque[w], r_weight[w], r_lyap[w], r_phase[w], acc[w:w + 1], u_prev[w:w + 1],
                sense_mem[a:a + Mo])
            k[w] = kk
            stopped = st == ST_STOPPED
            for i in range(r_count[w]):
                wt = r_weight[w, i, 0]
                if wt > wmax:
                    wmax = wt
            if wmax > 0.0:
                smax = engagement(wmax)
        clear, g_now = _observe(w, Mo, veh, obs, n_obs, pos, vel, rot, omg, radii, margin, ob_analytic, ob_dist,
                                ob_normal, ob_meas, coal_ob, counts, vv_ptr, scratch, k[w] * dt, goal, k_near,
                                sense_range, obs_out)
        out = 0
        if stopped or clear <= 0.0:
            out |= OUT_COLLISION
        elif g_now <= goal_radius:
            out |= OUT_SUCCESS
        for c in range(3):
            if pos[w, c] < lo[w, c] or pos[w, c] > hi[w, c]:
                out |= OUT_BOUNDS
        if out & OUT_COLLISION:
            out &= ~OUT_SUCCESS
        r = 0.0
        if md == MODE_STEP:
            r = w_progress * (g_prev - g_now)
            if out & OUT_SUCCESS:
                r += w_success
            if out & OUT_COLLISION:
                r -= w_collision
            if out & OUT_BOUNDS:
                r -= w_bounds
        outcome[w] = out
        fout[w, F_REWARD] = r
        fout[w, F_CLEARANCE] = clear
        fout[w, F_GOAL_DIST] = g_now
        fout[w, F_WEIGHT] = wmax
        fout[w, F_BRAKE] = smax
        fout[w, F_SPEED_CMD] = spd


step_serial = jit(_step_all)
step_parallel = jit_parallel(_step_all)
