"""One controller period of one world at a time, for callers that step many worlds period by period
(the Gymnasium environments: an action every period or every few).

:func:`~gyroavoid.simulation.kernel.advance_world` is the loop for whole runs: each call allocates
its scratch space and takes ~60 array arguments, about 3–8 µs per call on this project's machine,
more than a controller period costs (~1 µs). The two ``hot`` functions here advance a lone vehicle
among static obstacles by one period with every buffer the caller's and no reference counting:

- :func:`measure_world`: the closed-form proximity of world w's vehicle to its obstacles
  (``measure_vehicle_obstacles``, eq. 5, on its rows in place);
- :func:`period_world`: what ``advance_world`` does for that vehicle in one period — the collision
  test on those measurements, the detection-range test, the controller (``vehicle_control_fleet``:
  the gyroscopic term, Algorithm 1 or 2, the mixer or the allocation) and the plant over the period
  (``integrate_period``: zero-order-hold RKMK4, the motors' lag and the aerodynamics of a
  multirotor that has them).

Same laws, same order, same arithmetic: ``tests/test_gym_env.py`` checks that periods stepped
here give ``simulate``'s trajectory to 1e-9. Limits: one vehicle per world, static closed-form
obstacles, controller ``gyroscopic`` or ``none`` (the baselines allocate), no sensor model, no
latching, no accumulators (metrics are the caller's).

World w owns obstacle rows ``w Mo … (w + 1) Mo − 1`` of the obstacle and pair arrays (its first
``n_obs[w]`` used) and row w of the per-vehicle arrays (simulation/world.py for each field).
"""
from __future__ import annotations

import math

import numpy as np

from .._jit import hot
from ..dynamics.actuators import MAX_ACTUATORS
from .kernel import WORK_SIZE, integrate_period, measure_vehicle_obstacles, vehicle_control_fleet
from .latching import PHASE_FREE

__all__ = ["WORK_SIZE", "measure_world", "period_world"]

if WORK_SIZE < MAX_ACTUATORS + 6:   # pragma: no cover - period_world lends the controller's scratch row to the plant
    raise ImportError(f"stepping: WORK_SIZE {WORK_SIZE} < MAX_ACTUATORS + 6 = {MAX_ACTUATORS + 6}")


@hot
def measure_world(w, Mo, veh, obs, n_obs, pos, rot, radii, margin, ob_analytic, ob_dist, ob_normal, ob_meas,
                  coal_ob, t, scratch, geo):
    """Measure world w's vehicle–obstacle pairs at time t (s) into ob_dist (m), ob_normal (unit,
    vehicle → obstacle) and ob_meas; returns the smallest signed distance, m (+inf: none).
    scratch: (W, 3, 3) floats; geo: (verts (V, 3), GJK/EPA work, iwork) as measure_vehicle_obstacles takes them
    (geometry/gjk.py ``new_workspace``; written only by GJK pairs, so one workspace may serve
    every world of a parallel loop only when all pairs are closed-form). A coal pair would be listed in
    coal_ob[a …] by its global pair row; the Gymnasium scenes have none (core.ScenePool.pack)."""
    a = w * Mo
    verts, gjk_work, gjk_iwork = geo
    sw = scratch[w]
    measure_vehicle_obstacles(w, veh, obs, a, n_obs[w], verts, pos, rot, radii, t, margin[w], a, ob_analytic,
                              ob_dist, ob_normal, ob_meas, coal_ob, a, sw[0], sw[1], sw[2], gjk_work, gjk_iwork)
    clear = math.inf
    for j in range(n_obs[w]):
        if ob_meas[a + j] != 0 and ob_dist[a + j] < clear:
            clear = ob_dist[a + j]
    return clear


@hot
def period_world(w, Mo, veh, n_obs, pos, vel, rot, omg, cstate, ob_dist, ob_normal, ob_meas, axis, env_kind,
                 gravity, orbit_rate, t, dt, substeps, sc_n, sc_d, sc_vis, sc_u, u, fb, tb, work):
    """One controller period of world w from the measurements of :func:`measure_world` at time t.

    Returns (collided, avoidance weight, Lyapunov value): collided — a measured distance ≤ 0, in
    which case nothing is controlled or integrated (``advance_world``'s stop_on_collision).
    Scratch rows of world w: sc_n, sc_u (W Mo, 3), sc_d (W Mo,), sc_vis (W Mo,) bool; u (W,
    MAX_ACTUATORS) commands (holding the previous ones: the bounded allocation's warm start);
    fb, tb (W, 3) the applied body wrench; work (W, ≥ WORK_SIZE).
    """
    a = w * Mo
    rec = veh[w]
    cnt = np.int64(0)   # not the literal 0 (numba would compile the controller again for Literal[int](0))
    for j in range(n_obs[w]):
        p = a + j
        if ob_meas[p] == 0:
            continue
        d = ob_dist[p]
        if d <= 0.0:
            return True, 0.0, 0.0
        sc_d[a + cnt] = d
        for c in range(3):
            sc_n[a + cnt, c] = ob_normal[p, c]
            sc_u[a + cnt, c] = 0.0
        sc_vis[a + cnt] = d < rec.detection_range
        cnt += 1
    wgt, V, _, _, _, _, _ = vehicle_control_fleet(
        rec, t, dt, pos[w], vel[w], rot[w], omg[w], cstate[w], sc_n[a:a + Mo], sc_d[a:a + Mo], sc_vis[a:a + Mo],
        cnt, cnt, sc_u[a:a + Mo], axis[w], PHASE_FREE, False, env_kind[w], gravity[w], orbit_rate[w], u[w], fb[w],
        tb[w], work[w])
    # the plant, as advance_world integrates it (motor lag and aerodynamics included); the
    # controller's scratch row is free again and holds the plant's
    U = MAX_ACTUATORS
    integrate_period(rec, w, pos, vel, rot, omg, cstate, u, fb, tb, dt / substeps, substeps, env_kind[w], gravity[w],
                     orbit_rate[w], work[w, :U], work[w, U:U + 3], work[w, U + 3:U + 6])
    return False, wgt, V
