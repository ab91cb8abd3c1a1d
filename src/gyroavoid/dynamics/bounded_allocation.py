"""Bounded thruster allocation for fully actuated vehicles (the paper's "control bounds").

Eq. (13) allocates u = B⁺ [τ; f] with the pseudo-inverse, which for the §VI-A satellite
returns negative thrusts that real (one-way) thrusters cannot produce. Here the thrusts are
kept in a box, u_min ≤ u ≤ u_max (thrusters: 0 ≤ u_i ≤ u_max), and the wrench is met as well
as the box allows:

    minimise   ‖W (B u − w)‖² + λ ‖u‖²     subject to   u_min ≤ u ≤ u_max,          (A1)

with W = diag(weights) and a tiny λ = LAMBDA_REL · tr(BᵀW²B)/c that only makes the solution
unique (B has a 4-D null space for the satellite: many thrust vectors give the same wrench;
λ picks the one of least ‖u‖ among them). The solver is a primal active-set method for this
strictly convex box-constrained QP (Nocedal & Wright, *Numerical Optimization*, Alg. 16.3):

- the iterate is always inside the box (it starts from the clipped unconstrained solution,
  or from the clipped previous command with ``warm_start``), so stopping at any iteration
  still returns admissible thrusts;
- each iteration solves the equality-constrained QP on the free set by a Cholesky
  factorisation of H_FF = (BᵀW²B + λI)_FF (≤ 12 × 12), then either steps to the first bound
  it meets (that actuator joins the working set) or, at a free-set optimum, releases the
  bound actuator with the most negative Lagrange multiplier; it stops when none is negative
  (the KKT conditions of (A1) hold) — finitely many steps for a strictly convex QP;
- on the final free set two steps of iterated Tikhonov refinement remove the O(λ) bias of
  the regularisation, so a wrench that the box can produce is produced to round-off
  (≈ 1e-15 relative), including when B⁺w violates the bounds and the exact solution is
  found elsewhere along the null space of B;
- thrusts are finally clamped to the box, so bounds hold exactly (not within a tolerance).

Weights. Row r of the wrench is [τ_x, τ_y, τ_z, f_x, f_y, f_z] (body frame, B's rows) and
W scales its residual. When the wrench is reachable the weights do not matter (the error is
zero); when it is not, the error is shared out in proportion to 1/weight²: weights
(1, 1, 1, 100, 100, 100) make a newton of force error cost as much as 0.01 N m of torque
error, so the force — which carries the avoidance term Γẋ — is kept and the attitude torque
gives way first. Why protect the force: the no-collision argument is about the translational
motion only (the gyroscopic force turns ẋ without doing work, and a convex obstacle is
cleared if the turn is fast enough, docs/control-bounds.md); a torque error only delays the
attitude, which for body-fixed thrusters changes nothing about what force can be made,
while a force error directly removes turning authority. Units differ (N m against N), so a
user sets them by choosing the torque error worth one newton: weights = (1/τ_eq, …, 1, 1, 1)
up to a common factor. Use :func:`prioritised_allocation` for a strict (lexicographic)
priority of the avoidance force over torque and goal terms.

All kernels are numba ``@jit(cache=True)``; they never allocate in their inner loops (one
workspace per call, or none with :func:`allocate_bounded_ws`).
"""
from __future__ import annotations

import math

import numpy as np

from .._jit import hot, jit
from .actuators import MAX_ACTUATORS

__all__ = ["LAMBDA_REL", "ALLOC_WORK_SIZE", "MAX_ITER", "allocate_bounded", "allocate_bounded_ws",
           "bounded_allocation", "prioritised_allocation", "allocate_prioritised", "force_priority_weights"]

LAMBDA_REL = 1e-10          # λ relative to the mean diagonal of BᵀW²B
_REFINE = 2                 # iterated-Tikhonov refinement steps on the final free set
_C = MAX_ACTUATORS
# workspace (floats): A = W B (6c), A_F (6c), Gram matrix and its factor (2 × 36), z, state,
# free list (3c), W w, free-set right-hand side, residual, dual unknowns (4 × 6)
ALLOC_WORK_SIZE = 15 * _C + 96
MAX_ITER = 6 * _C + 10      # iteration cap (never reached in the tests; feasibility is kept anyway)


@jit(inline="always")
def _clip(x, lo, hi):
    if not (x >= lo):       # also NaN
        return lo
    if x > hi:
        return hi
    return x


@jit
def _factor_free(AF, nF, lam, G):
    """Cholesky factor (lower, row-major n × n in G) of the smaller Gram matrix of A_F (6 × nF).

    nF ≤ 6: G = A_FᵀA_F + λI (primal, nF × nF); nF > 6: G = A_F A_Fᵀ + λI (dual, 6 × 6). Both
    give the same regularised solution (push-through identity). Returns False if not PD.
    """
    n = nF if nF <= 6 else 6
    for p in range(n):
        for q in range(p + 1):
            s = 0.0
            if nF <= 6:
                for r in range(6):
                    s += AF[r * nF + p] * AF[r * nF + q]
            else:
                for a in range(nF):
                    s += AF[p * nF + a] * AF[q * nF + a]
            if p == q:
                s += lam
            for k in range(q):
                s -= G[p * 6 + k] * G[q * 6 + k]
            if p == q:
                if not (s > 0.0):
                    return False
                G[p * 6 + p] = math.sqrt(s)
            else:
                G[p * 6 + q] = s / G[q * 6 + q]
    return True


@jit
def _solve_free(AF, nF, G, r, y, z):
    """z = argmin ‖A_F z − r‖² + λ‖z‖² with the factor of :func:`_factor_free`; r (6,), z (nF,)."""
    if nF <= 6:
        for p in range(nF):                 # rhs = A_Fᵀ r, then forward substitution
            s = 0.0
            for q in range(6):
                s += AF[q * nF + p] * r[q]
            for k in range(p):
                s -= G[p * 6 + k] * y[k]
            y[p] = s / G[p * 6 + p]
        for p in range(nF - 1, -1, -1):
            s = y[p]
            for k in range(p + 1, nF):
                s -= G[k * 6 + p] * z[k]
            z[p] = s / G[p * 6 + p]
    else:
        for p in range(6):                  # (A_F A_Fᵀ + λI) y = r, then z = A_Fᵀ y
            s = r[p]
            for k in range(p):
                s -= G[p * 6 + k] * y[k]
            y[p] = s / G[p * 6 + p]
        for p in range(5, -1, -1):
            s = y[p]
            for k in range(p + 1, 6):
                s -= G[k * 6 + p] * y[k]
            y[p] = s / G[p * 6 + p]
        for a in range(nF):
            s = 0.0
            for q in range(6):
                s += AF[q * nF + a] * y[q]
            z[a] = s


@jit(inline="always")
def _gather_free(A, c, state, free, AF):
    """Free list and packed free columns A_F (6 × nF, row-major); returns nF."""
    nF = 0
    for j in range(c):
        if state[j] == 0.0:
            free[nF] = j
            nF += 1
    for a in range(nF):
        j = int(free[a])
        for r in range(6):
            AF[r * nF + a] = A[r * c + j]
    return nF


@jit(inline="always")
def _free_rhs(A, c, bvec, state, u, rf):
    """rf = W w − Σ_{bound j} A_j u_j (6,): what the free thrusts must produce."""
    for r in range(6):
        s = bvec[r]
        for j in range(c):
            if state[j] != 0.0:
                s -= A[r * c + j] * u[j]
        rf[r] = s


@hot
def allocate_bounded_ws(B, n_act, wrench, u_min, u_max, weights, u, warm_start, work):
    """:func:`allocate_bounded` with a caller-provided workspace ``work`` (≥ ALLOC_WORK_SIZE floats)."""
    c = n_act
    A = work[0:6 * c]
    AF = work[6 * c:12 * c]
    G = work[12 * c:12 * c + 36]
    o = 12 * c + 36
    z = work[o:o + c]
    state = work[o + c:o + 2 * c]          # 0 free, −1 at u_min, +1 at u_max
    free = work[o + 2 * c:o + 3 * c]       # free indices (stored as floats)
    o += 3 * c
    bvec = work[o:o + 6]                   # W w
    rf = work[o + 6:o + 12]                # right-hand side of the free-set problem
    res = work[o + 12:o + 18]              # residual W (w − B u)
    y = work[o + 18:o + 24]

    # A = W B, b = W w (a non-finite wrench entry is treated as 0, the error reported as +inf)
    finite = True
    trace = 0.0
    for r in range(6):
        wr = wrench[r]
        if not math.isfinite(wr):
            finite = False
            wr = 0.0
        bvec[r] = weights[r] * wr
        for j in range(c):
            a_rj = weights[r] * B[r, j]
            A[r * c + j] = a_rj
            trace += a_rj * a_rj
    lam = LAMBDA_REL * trace / c if trace > 0.0 else 1.0
    gmax = 0.0
    amax2 = 0.0
    for j in range(c):
        s = 0.0
        s2 = 0.0
        for r in range(6):
            s += A[r * c + j] * bvec[r]
            s2 += A[r * c + j] * A[r * c + j]
        gmax = max(gmax, abs(s))
        amax2 = max(amax2, s2)

    # starting point, always inside the box
    if not warm_start:
        for j in range(c):
            state[j] = 0.0
        nF = _gather_free(A, c, state, free, AF)
        if _factor_free(AF, nF, lam, G):
            _solve_free(AF, nF, G, bvec, y, z)
            for j in range(c):
                u[j] = z[j]
        else:
            for j in range(c):
                u[j] = 0.0
    for j in range(c):
        u[j] = _clip(u[j], u_min[j], u_max[j])
        if u[j] <= u_min[j]:
            state[j] = -1.0
        elif u[j] >= u_max[j]:
            state[j] = 1.0
        else:
            state[j] = 0.0
    # scale of the gradient −Aᵀ(b − A u) + λu near the start (not the bounds, which may be huge)
    umag = 0.0
    for j in range(c):
        umag = max(umag, abs(u[j]))
    gscale = gmax + (amax2 + lam) * umag + 1e-300
    tol = 1e-11 * gscale                   # multiplier tolerance of the active-set loop

    nF = 0
    solved = False
    for it in range(MAX_ITER):
        nF = _gather_free(A, c, state, free, AF)
        solved = False
        if nF > 0:
            # equality-constrained QP on the free set
            _free_rhs(A, c, bvec, state, u, rf)
            if not _factor_free(AF, nF, lam, G):
                break   # cannot happen for λ > 0; keep the feasible iterate
            _solve_free(AF, nF, G, rf, y, z)
            solved = True
            # step towards z, stopping at the first bound met
            alpha = 1.0
            block = -1
            for a in range(nF):
                i = int(free[a])
                step = z[a] - u[i]
                if z[a] < u_min[i] and step < 0.0:
                    t = (u_min[i] - u[i]) / step
                    if t < alpha:
                        alpha = t
                        block = a
                elif z[a] > u_max[i] and step > 0.0:
                    t = (u_max[i] - u[i]) / step
                    if t < alpha:
                        alpha = t
                        block = a
            if block >= 0:
                if alpha < 0.0:
                    alpha = 0.0
                for a in range(nF):
                    i = int(free[a])
                    u[i] = _clip(u[i] + alpha * (z[a] - u[i]), u_min[i], u_max[i])
                i = int(free[block])
                if z[block] < u_min[i]:
                    u[i] = u_min[i]
                    state[i] = -1.0
                else:
                    u[i] = u_max[i]
                    state[i] = 1.0
                continue
            for a in range(nF):
                u[int(free[a])] = z[a]
        # free-set optimum: release the bound with the most negative multiplier
        for r in range(6):
            s = bvec[r]
            for j in range(c):
                s -= A[r * c + j] * u[j]
            res[r] = s
        worst = -1
        worst_val = tol
        for j in range(c):
            if state[j] == 0.0:
                continue
            q = lam * u[j]                  # gradient of (A1)/2: −Aᵀ res + λ u
            for r in range(6):
                q -= A[r * c + j] * res[r]
            mult = q if state[j] < 0.0 else -q     # ≥ 0 at a KKT point
            if -mult > worst_val:
                worst_val = -mult
                worst = j
        if worst < 0:
            break
        state[worst] = 0.0

    # Refinement on the final free set (iterated Tikhonov: removes the λ bias). A free thrust
    # that it would push out of the box (a tiny value the regularisation spread onto it) is
    # put on its bound and the free set refactored.
    if solved and nF > 0:
        rep = 0
        while rep < _REFINE + 2 and nF > 0:
            rep += 1
            _free_rhs(A, c, bvec, state, u, rf)
            for r in range(6):
                s = rf[r]
                for a in range(nF):
                    s -= AF[r * nF + a] * u[int(free[a])]
                rf[r] = s
            _solve_free(AF, nF, G, rf, y, z)
            leaving = 0
            for a in range(nF):
                i = int(free[a])
                v = u[i] + z[a]
                if v < u_min[i]:
                    u[i] = u_min[i]
                    state[i] = -1.0
                    leaving += 1
                elif v > u_max[i]:
                    u[i] = u_max[i]
                    state[i] = 1.0
                    leaving += 1
                else:
                    u[i] = v
            if leaving == 0:
                if rep >= _REFINE:
                    break
                continue
            nF = _gather_free(A, c, state, free, AF)
            if nF > 0 and not _factor_free(AF, nF, lam, G):
                break

    # exact bounds, weighted error, binding bounds
    for j in range(c):
        u[j] = _clip(u[j], u_min[j], u_max[j])
    err2 = 0.0
    for r in range(6):
        s = bvec[r]
        for j in range(c):
            s -= A[r * c + j] * u[j]
        res[r] = s
        err2 += s * s
    n_sat = 0
    sat_tol = 1e-9 * gscale
    for j in range(c):
        if u[j] > u_min[j] and u[j] < u_max[j]:
            continue
        q = 0.0                             # gradient of the un-regularised error
        for r in range(6):
            q -= A[r * c + j] * res[r]
        mult = q if u[j] <= u_min[j] else -q
        if mult > sat_tol:
            n_sat += 1
    err = math.sqrt(err2) if finite else math.inf
    return err, n_sat


@jit
def allocate_bounded(B, n_act, wrench, u_min, u_max, weights, u, warm_start=False):
    """Bounded allocation (A1). Writes thrusts into u[:n_act]; returns (error, n_saturated).

    B: (6, ≥ n_act) allocation matrix, rows [τ (N m); f (N)] in the body frame;
    n_act: number c of actuators used (≤ MAX_ACTUATORS = 12); wrench: (6,) commanded
    [τ_d; f_body]; u_min, u_max: (≥ n_act,) bounds in the actuator unit (N for thrusters),
    u_min ≤ u_max, finite; weights: (6,) row weights W (> 0); u: (≥ n_act,) output, and the
    starting point when ``warm_start`` is true (e.g. the previous period's thrusts).

    Returns ``error`` = ‖W (B u − w)‖ (the weighted wrench error, 0 to round-off when the
    wrench is reachable; +inf if the wrench had a non-finite entry, which is then treated
    as 0) and ``n_saturated`` = the number of actuators resting on a bound that limits the
    wrench (a binding bound: its multiplier for the un-regularised error is positive; a
    thruster that is merely off while the wrench is met does not count). The result always
    satisfies u_min ≤ u ≤ u_max exactly.
    """
    work = np.empty(ALLOC_WORK_SIZE)
    return allocate_bounded_ws(B, n_act, wrench, u_min, u_max, weights, u, warm_start, work)


@jit
def allocate_prioritised(B, n_act, wrench_keep, wrench_torque, wrench_goal, u_min, u_max, weights, u,
                         n_bisect, work):
    """Strict priorities on top of :func:`allocate_bounded_ws`, by bisection on two scalings.

    The commanded wrench is split into three (6,) parts: ``wrench_keep`` (the avoidance force
    Γẋ and the f_ext compensation, in the body frame), ``wrench_torque`` (the attitude torque
    τ_d) and ``wrench_goal`` (the goal terms of f_d). The kernel finds the largest s₀ ∈ [0, 1]
    for which s₀·keep is reachable (1 unless the avoidance force alone is out of reach), then
    the largest s₁ ∈ [0, 1] with s₀ keep + s₁ torque reachable, then the largest s₂ with
    s₀ keep + s₁ torque + s₂ goal reachable, each by ``n_bisect`` halvings (the reachable set
    is convex and contains the previous level, so each scaling is an interval [0, s*]), and
    allocates that wrench. Reachable means an error ≤ 1e-9 (1 + ‖wrench‖) with the weights.
    u: (≥ n_act,) output; work: ≥ ALLOC_WORK_SIZE + 6 floats. Returns (s₀, s₁, s₂, error of
    the full command, n_saturated of the final allocation).
    """
    c = n_act
    wv = work[ALLOC_WORK_SIZE:ALLOC_WORK_SIZE + 6]
    ws = work[:ALLOC_WORK_SIZE]
    scales = np.ones(3)
    # the whole command first: when it is reachable (the common case) one allocation is all
    nrm = 0.0
    for r in range(6):
        wv[r] = wrench_keep[r] + wrench_torque[r] + wrench_goal[r]
        nrm += wv[r] * wv[r]
    err, n_sat = allocate_bounded_ws(B, c, wv, u_min, u_max, weights, u, False, ws)
    if err <= 1e-9 * (1.0 + math.sqrt(nrm)):
        return 1.0, 1.0, 1.0, err, n_sat
    warm = True
    for level in range(3):
        scales[level] = 0.0
    for level in range(3):
        lo_s = 0.0
        hi_s = 1.0
        for attempt in range(n_bisect + 1):
            s = hi_s if attempt == 0 else 0.5 * (lo_s + hi_s)
            scales[level] = s
            nrm = 0.0
            for r in range(6):
                wv[r] = scales[0] * wrench_keep[r] + scales[1] * wrench_torque[r] + scales[2] * wrench_goal[r]
                nrm += wv[r] * wv[r]
            err, _ = allocate_bounded_ws(B, c, wv, u_min, u_max, weights, u, warm, ws)
            ok = err <= 1e-9 * (1.0 + math.sqrt(nrm))
            if attempt == 0:
                if ok:
                    lo_s = 1.0
                    break
                continue
            if ok:
                lo_s = s
            else:
                hi_s = s
        scales[level] = lo_s
    # final allocation with the scalings found, and the error of the full command
    for r in range(6):
        wv[r] = scales[0] * wrench_keep[r] + scales[1] * wrench_torque[r] + scales[2] * wrench_goal[r]
    _, n_sat = allocate_bounded_ws(B, c, wv, u_min, u_max, weights, u, False, ws)
    err2 = 0.0
    for r in range(6):
        s = 0.0
        for j in range(c):
            s += B[r, j] * u[j]
        e = weights[r] * (s - (wrench_keep[r] + wrench_torque[r] + wrench_goal[r]))
        err2 += e * e
    return scales[0], scales[1], scales[2], math.sqrt(err2), n_sat


# ---------------------------------------------------------------------------------------------
# Python-level helpers (validated; not for the hot path)

def _check_inputs(B, wrench, u_min, u_max, weights):
    B = np.ascontiguousarray(B, dtype=float)
    if B.ndim != 2 or B.shape[0] != 6 or not 1 <= B.shape[1] <= MAX_ACTUATORS:
        raise ValueError(f"B: must be a 6 x c matrix with 1 <= c <= {MAX_ACTUATORS}, got shape {B.shape}")
    if not np.all(np.isfinite(B)):
        raise ValueError("B: must contain finite numbers")
    c = B.shape[1]
    wrench = np.asarray(wrench, dtype=float).reshape(-1)
    if wrench.shape != (6,):
        raise ValueError(f"wrench: must have 6 numbers [tau (N m); f (N)], got {wrench.size}")
    lo = np.broadcast_to(np.asarray(u_min, dtype=float), (c,)).copy()
    hi = np.broadcast_to(np.asarray(u_max, dtype=float), (c,)).copy()
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise ValueError("u_min/u_max: must be finite")
    if np.any(lo > hi):
        raise ValueError("u_min: must not exceed u_max")
    w = np.ones(6) if weights is None else np.asarray(weights, dtype=float).reshape(-1)
    if w.shape != (6,) or not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise ValueError("weights: must be 6 finite numbers > 0")
    return B, c, wrench, lo, hi, w


def force_priority_weights(torque_per_newton: float = 0.01) -> np.ndarray:
    """Row weights that trade ``torque_per_newton`` N m of torque error for 1 N of force error.

    (1, 1, 1, 1/t, 1/t, 1/t) with t = torque_per_newton: when the wrench cannot be met, the
    error is shared so that a newton of force is worth t N m of torque (see the module text).
    """
    t = float(torque_per_newton)
    if not math.isfinite(t) or t <= 0:
        raise ValueError(f"torque_per_newton: must be a finite number > 0, got {torque_per_newton!r}")
    return np.array([1.0, 1.0, 1.0, 1.0 / t, 1.0 / t, 1.0 / t])


def bounded_allocation(B, wrench, u_min, u_max, weights=None, u0=None):
    """Validated wrapper of :func:`allocate_bounded`: returns (u (c,), error, n_saturated).

    B (6, c); wrench (6,) [τ N m; f N] body frame; u_min, u_max scalars or (c,); weights (6,)
    or None (all 1); u0 (c,) warm start or None.
    """
    B, c, wrench, lo, hi, w = _check_inputs(B, wrench, u_min, u_max, weights)
    u = np.zeros(c) if u0 is None else np.array(u0, dtype=float).reshape(c)
    err, n_sat = allocate_bounded(B, c, wrench, lo, hi, w, u, u0 is not None)
    return u, float(err), int(n_sat)


def prioritised_allocation(B, wrench_keep, wrench_torque, wrench_goal, u_min, u_max, weights=None,
                           n_bisect: int = 20):
    """Validated wrapper of :func:`allocate_prioritised`: returns (u, (s₀, s₁, s₂), error, n_saturated)."""
    B, c, keep, lo, hi, w = _check_inputs(B, wrench_keep, u_min, u_max, weights)
    tq = np.asarray(wrench_torque, dtype=float).reshape(6)
    gl = np.asarray(wrench_goal, dtype=float).reshape(6)
    if int(n_bisect) != n_bisect or not 1 <= n_bisect <= 60:
        raise ValueError(f"n_bisect: must be an integer in 1..60, got {n_bisect!r}")
    u = np.zeros(c)
    work = np.empty(ALLOC_WORK_SIZE + 6)
    s0, s1, s2, err, n_sat = allocate_prioritised(B, c, keep, tq, gl, lo, hi, w, u, int(n_bisect), work)
    return u, (float(s0), float(s1), float(s2)), float(err), int(n_sat)
