"""The compiled step of the Gymnasium environments, for W worlds of one vehicle each.

One call per environment step for all W worlds: a ``prange`` loop, the one compilation the
single (W = 1) and vector environments share (:data:`step`). Per world (:func:`world_step`,
``hot``: no allocation, no reference counting):

1. the policy's velocity command becomes the vehicle's reference line
   x_r(t) = x(t₀) + v_cmd (t − t₀), ẋ_r = v_cmd (``REF_LINE`` of simulation/reference.py), so
   the stabilising law of the vehicle (Algorithm 1 or 2, eq. 6/19) tracks it, with the
   gyroscopic term Γẋ and condition (12) when the safety layer is on;
2. ``periods`` controller periods of :func:`~gyroavoid.simulation.stepping.period_world` (the
   simulator's controller and integrator; proximity by
   :func:`~gyroavoid.simulation.stepping.measure_world`), stopping at a contact;
3. the obstacles are measured at the new state (the first period of the next step reuses these
   measurements), and the observation, reward and outcome are written.

Nothing here is a control law; every law is the simulator's.
"""
from __future__ import annotations

import math

from ..._jit import hot, jit_parallel, prange
from ...control.gyroscopic import engagement
from ...simulation.reference import REF_LINE
from ...simulation.stepping import measure_world, period_world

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



@hot
def _observe(w, Mo, n_obs, pos, vel, rot, omg, ob_dist, ob_normal, ob_meas, goal, k_near, sense_range, out):
    """World w's observation row from the current measurements; returns ‖goal − x‖, m."""
    a = w * Mo
    M = n_obs[w]
    g2 = 0.0
    for c in range(3):
        out[w, c] = goal[w, c] - pos[w, c]
        g2 += (goal[w, c] - pos[w, c]) ** 2
        out[w, 3 + c] = vel[w, c]
        out[w, 15 + c] = omg[w, c]
        for c2 in range(3):
            out[w, 6 + 3 * c + c2] = rot[w, c, c2]
    # the k nearest measured obstacles, by increasing distance (ties by index); no allocation:
    # slot s takes the smallest (d, j) after the one of slot s − 1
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
    return math.sqrt(g2)


@hot
def world_step(w, md, action, speed_limit, k, veh, obs, n_obs, pos, vel, rot, omg, cstate, radii, margin, axis,
               ob_analytic, ob_dist, ob_normal, ob_meas, coal_ob, env_kind, gravity, orbit_rate, dt, substeps,
               periods, sc_n, sc_d, sc_vis, sc_u, u, fb, tb, work, scratch, geo, goal, lo, hi, goal_radius, k_near,
               sense_range, w_progress, w_success, w_collision, w_bounds, obs_out, fout, outcome):
    """One environment step of world w in mode ``md`` (MODE_STEP or MODE_OBSERVE); see _step_all."""
    Mo = obs.shape[0] // n_obs.shape[0]
    stopped = False
    wmax = 0.0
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
        for p in range(periods):
            t = k[w] * dt
            if p > 0:   # the first period uses the measurements of the last observation
                measure_world(w, Mo, veh, obs, n_obs, pos, rot, radii, margin, ob_analytic, ob_dist, ob_normal,
                              ob_meas, coal_ob, t, scratch, geo)
            stopped, wgt, _ = period_world(w, Mo, veh, n_obs, pos, vel, rot, omg, cstate, ob_dist, ob_normal,
                                           ob_meas, axis, env_kind, gravity, orbit_rate, t, dt, substeps, sc_n,
                                           sc_d, sc_vis, sc_u, u, fb, tb, work)
            if stopped:
                break
            if wgt > wmax:
                wmax = wgt
            k[w] += 1
    clear = measure_world(w, Mo, veh, obs, n_obs, pos, rot, radii, margin, ob_analytic, ob_dist, ob_normal, ob_meas,
                          coal_ob, k[w] * dt, scratch, geo)
    g_now = _observe(w, Mo, n_obs, pos, vel, rot, omg, ob_dist, ob_normal, ob_meas, goal, k_near, sense_range,
                     obs_out)
    out = 0
    if stopped or clear <= 0.0:
        out |= OUT_COLLISION
    elif g_now <= goal_radius:
        out |= OUT_SUCCESS
    for c in range(3):
        if pos[w, c] < lo[w, c] or pos[w, c] > hi[w, c]:
            out |= OUT_BOUNDS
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
    fout[w, F_BRAKE] = engagement(wmax) if wmax > 0.0 else 0.0
    fout[w, F_SPEED_CMD] = spd


def _step_all(mode, action, speed_limit, k, veh, obs, n_obs, pos, vel, rot, omg, cstate, radii, margin, axis,
              ob_analytic, ob_dist, ob_normal, ob_meas, coal_ob, env_kind, gravity, orbit_rate, dt, substeps,
              periods, sc_n, sc_d, sc_vis, sc_u, u, fb, tb, work, scratch, geo, goal, lo, hi, goal_radius, k_near,
              sense_range, w_progress, w_success, w_collision, w_bounds, obs_out, fout, outcome):
    """Advance every world whose ``mode`` is MODE_STEP by ``periods`` controller periods under
    its action, observe worlds in MODE_STEP or MODE_OBSERVE, leave MODE_IDLE worlds alone.

    Shapes (W worlds, Mo obstacle rows per world): mode (W,) int64; action (W, 3) in [-1, 1]
    (scaled to ``speed_limit`` m/s, norm-clipped); k (W,) int64, each world's next controller
    period (t = k dt); the simulator's vehicle and obstacle arrays (simulation/world.py) with Mo
    obstacle rows per world (simulation/stepping.py); scratch of stepping.period_world; scratch
    (W, 3, 3); goal, lo, hi (W, 3) m (the arena is [lo, hi]); obs_out (W, 18 + 4 k_near)
    float32; fout (W, N_FOUT); outcome (W,) int64 (OUT_* bits).
    """
    for w in prange(mode.shape[0]):
        md = mode[w]
        if md == MODE_IDLE:
            continue
        world_step(w, md, action, speed_limit, k, veh, obs, n_obs, pos, vel, rot, omg, cstate, radii, margin, axis,
                   ob_analytic, ob_dist, ob_normal, ob_meas, coal_ob, env_kind, gravity, orbit_rate, dt, substeps,
                   periods, sc_n, sc_d, sc_vis, sc_u, u, fb, tb, work, scratch, geo, goal, lo, hi, goal_radius, k_near,
                   sense_range, w_progress, w_success, w_collision, w_bounds, obs_out, fout, outcome)


# One compilation, parallel, for W = 1 too. A serial compilation beside it (there was one, for the
# single environments) made the parallel one's speed depend on which was compiled first: world_step
# compiled, or loaded from numba's cache, before the parallel loop was built is called from it as
# an external function (each call increfs and decrefs its ~50 arrays, from two threads), and the
# vector step ran at ~0.55 M env-steps/s instead of ~1 M (docs/gymnasium.md, "Speed"). With one
# compilation world_step is always built with the loop and inlined into it.
step = jit_parallel(_step_all)
