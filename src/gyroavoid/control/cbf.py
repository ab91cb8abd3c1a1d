"""Baseline: a control barrier function (CBF) safety filter on the desired force.

Barrier per visible obstacle k: h_k = d_k − d_safe (m). Position has relative degree 2 with
respect to the force, so the filter uses the exponential (high-order) CBF condition

    ḧ_k + α₁ ḣ_k + α₀ h_k ≥ 0                                              (C1)

with the approximations (each stated, each conservative or exact for convex obstacles):

- ḣ_k = ∇d_kᵀ ẋ = −n_kᵀ ẋ: the nearest-point gradient of the distance (∇d = −n, n the unit
  vector from the vehicle towards the obstacle); the vehicle's rotation is neglected (exact
  for a sphere-shaped vehicle, and for static obstacles).
- ḧ_k = −n_kᵀ ẍ + ẋᵀ ∇²d_k ẋ ≥ −n_kᵀ ẍ: the curvature term is dropped. The distance to a
  convex set is a convex function, so ∇²d ⪰ 0 and dropping it only tightens (C1)
  (exactly zero for a flat face; ‖ẋ⊥‖²/ρ for a sphere of centre distance ρ).
- ẍ = (f_ext + f) / m (eq. 3) with f the commanded force: exact for Algorithm 1 (the
  thrusters apply f_d), and for Algorithm 2 it neglects the tracking error η = R e u − f_d.

(C1) is then linear in f:  a_kᵀ f ≤ b_k  with

    a_k = n_k,    b_k = −n_kᵀ f_ext + m (α₀ h_k − α₁ n_kᵀ ẋ).                  (C2)

The filter solves the quadratic programme

    f* = argmin ‖f − f_nom‖²   s.t.  a_kᵀ f ≤ b_k (k visible),  ‖f‖ ≤ f_max (if f_max > 0)   (C3)

and returns the correction f* − f_nom, to be added where Algorithm 1/2 add Γẋ.

Solver (all numba, no allocation beyond small arrays):
- one constraint and no bound: the closed form f* = f_nom − max(0, a·f_nom − b)/‖a‖² a;
- several: the Goldfarb–Idnani dual active-set method (Math. Prog. 27, 1983) specialised
  to the identity Hessian — it starts from the unconstrained optimum f_nom, adds the most
  violated constraint, drops constraints whose multiplier would turn negative, keeps the
  active normals linearly independent, ends in finitely many steps (capped, and the cap is
  reported), and proves infeasibility when a violated constraint's normal lies in the span
  of the active ones with no multiplier left to drop;
- the ball ‖f‖ ≤ f_max: the Lagrangian ½‖f − f_nom‖² + ½μ(‖f‖² − f_max²) is minimised over
  the polyhedron by f(μ) = Π_P(f_nom / (1 + μ)) (the same QP, scaled target); ‖f(μ)‖ is
  non-increasing in μ (it is the derivative of the concave dual function), so μ is found by
  bracketing and bisection until ‖f(μ)‖ = f_max.
- infeasible (C3): the flag is raised, never hidden, and the best effort is returned: the
  constraints are softened, min ‖f − f_nom‖² + ρ‖s‖² s.t. a_kᵀ f ≤ b_k + s_k (ρ = SOFT_WEIGHT),
  which is always feasible (solved by the same method in 3 + K variables), then clipped to
  the ball.

Tested against an exact enumeration of active sets and scipy's SLSQP (tests/test_baselines.py).
"""
from __future__ import annotations

import math

import numpy as np

from .._jit import jit

__all__ = ["QP_OK", "QP_INFEASIBLE", "QP_MAX_ITER", "SOFT_WEIGHT", "qp_project", "qp_project_ball",
           "cbf_constraints", "cbf_filter", "cbf_solve"]

QP_OK = 0
QP_INFEASIBLE = 1
QP_MAX_ITER = 2
SOFT_WEIGHT = 1.0e4     # ρ of the softened best-effort problem (dimensionless: N² per N²)
_REL_TOL = 1e-10        # relative feasibility tolerance
_MAX_BISECT = 200


@jit
def _solve_spd(G, rhs, q, L, y, out):
    """Solve G[:q, :q] y = rhs[:q] (symmetric positive definite, tiny) by Cholesky; y → out.
    L (≥q, ≥q) and y (≥q,): scratch."""
    for i in range(q):
        for j in range(i + 1):
            s = G[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            if i == j:
                L[i, i] = math.sqrt(max(s, 1e-300))
            else:
                L[i, j] = s / L[j, j]
    for i in range(q):
        s = rhs[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]
    for i in range(q - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, q):
            s -= L[k, i] * out[k]
        out[i] = s / L[i, i]


# scratch of one active-set solve in n variables with m constraints (_qp_workspace)
@jit
def _qp_workspace(n, m):
    """(floats (5n + 1 + 2n² + 2m,), ints (n,)): the scratch of :func:`_qp_solve`, allocated
    once per filter call and reused by every solve of the ball's bisection."""
    return np.zeros(5 * n + 1 + 2 * n * n + 2 * m), np.zeros(n, np.int64)


@jit
def _qp_solve(A, b, m, x0, div, max_iter, x, lam, ws, iws):
    """argmin ½‖x − x0/div‖² s.t. A[:m] x ≤ b[:m], by the Goldfarb–Idnani dual active-set method,
    into x (n,) and the multipliers into lam (≥m,); ws, iws from :func:`_qp_workspace`.
    Returns (status QP_*, iterations). ``div`` scales the target without allocating it (the
    ball's bisection solves for x0/(1 + μ)); the target is x0[c] / div exactly as written there.
    """
    n = x0.shape[0]
    for c in range(n):
        x[c] = x0[c] / div
    for i in range(m):
        lam[i] = 0.0
    if m == 0:
        return QP_OK, 0
    act = iws                         # active constraint indices (linearly independent, ≤ n)
    u = ws[0:n + 1]                   # their multipliers (+ the one being added)
    rhs = ws[n + 1:2 * n + 1]
    r = ws[2 * n + 1:3 * n + 1]
    z = ws[3 * n + 1:4 * n + 1]
    y = ws[4 * n + 1:5 * n + 1]
    G = ws[5 * n + 1:5 * n + 1 + n * n].reshape((n, n))
    L = ws[5 * n + 1 + n * n:5 * n + 1 + 2 * n * n].reshape((n, n))
    anorm = ws[5 * n + 1 + 2 * n * n:5 * n + 1 + 2 * n * n + m]
    for i in range(n):
        act[i] = 0
        u[i] = 0.0
        rhs[i] = 0.0
        r[i] = 0.0
        z[i] = 0.0
        for j in range(n):
            G[i, j] = 0.0
            L[i, j] = 0.0
    u[n] = 0.0
    q = 0
    for i in range(m):
        s = 0.0
        for c in range(n):
            s += A[i, c] * A[i, c]
        anorm[i] = math.sqrt(s)
    xscale = 0.0
    for c in range(n):
        xscale = max(xscale, abs(x[c]))
    it = 0
    while True:
        # Step 1: the most violated constraint (scaled by its normal's length)
        p = -1
        worst = 0.0
        xn = 0.0
        for c in range(n):
            xn = max(xn, abs(x[c]))
        for i in range(m):
            if anorm[i] == 0.0:
                continue
            s = -b[i]
            for c in range(n):
                s += A[i, c] * x[c]
            tol = _REL_TOL * (1.0 + abs(b[i]) + anorm[i] * max(xn, xscale))
            if s > tol and s / anorm[i] > worst:
                worst = s / anorm[i]
                p = i
        if p < 0:
            for j in range(q):
                lam[act[j]] = u[j]
            return QP_OK, it
        u[q] = 0.0
        while True:      # Step 2
            it += 1
            if it > max_iter:
                for j in range(q):
                    lam[act[j]] = u[j]
                return QP_MAX_ITER, it
            # (a) r = (A_act A_actᵀ)⁻¹ A_act a_p ;  z = −(a_p − A_actᵀ r) (the part ⟂ the active normals)
            if q > 0:
                for i in range(q):
                    s = 0.0
                    for c in range(n):
                        s += A[act[i], c] * A[p, c]
                    rhs[i] = s
                    for j in range(q):
                        g = 0.0
                        for c in range(n):
                            g += A[act[i], c] * A[act[j], c]
                        G[i, j] = g
                _solve_spd(G, rhs, q, L, y, r)
            zz = 0.0
            for c in range(n):
                s = A[p, c]
                for j in range(q):
                    s -= A[act[j], c] * r[j]
                z[c] = -s
                zz += s * s
            # (b) step lengths
            t1 = math.inf
            l = -1
            for j in range(q):
                if r[j] > 1e-14 and u[j] / r[j] < t1:
                    t1 = u[j] / r[j]
                    l = j
            viol = -b[p]
            for c in range(n):
                viol += A[p, c] * x[c]
            t2 = math.inf
            if q < n and zz > 1e-20 * anorm[p] * anorm[p]:
                t2 = viol / zz
            t = min(t1, t2)
            if t == math.inf:   # a_p in the span of the active normals, none to drop: infeasible
                for j in range(q):
                    lam[act[j]] = u[j]
                return QP_INFEASIBLE, it
            for j in range(q):
                u[j] -= t * r[j]
            u[q] += t
            if t2 < math.inf:
                for c in range(n):
                    x[c] += t * z[c]
            if t == t2:          # full step: p becomes active
                act[q] = p
                q += 1
                break
            # partial step: drop constraint l and try again with p
            for j in range(l, q - 1):
                act[j] = act[j + 1]
                u[j] = u[j + 1]
            u[q - 1] = u[q]
            q -= 1


@jit
def qp_project(A, b, m, x0, max_iter):
    """argmin ½‖x − x0‖² s.t. A[:m] x ≤ b[:m], by the Goldfarb–Idnani dual active-set method.

    A (≥m, n), b (≥m,), x0 (n,). Returns (x (n,), multipliers λ (m,) ≥ 0, status QP_*,
    iterations). With status QP_INFEASIBLE or QP_MAX_ITER, x is the last iterate (it
    satisfies the active constraints, not necessarily the others).
    """
    n = x0.shape[0]
    x = np.empty(n)
    lam = np.zeros(m)
    ws, iws = _qp_workspace(n, m)
    st, it = _qp_solve(A, b, m, x0, 1.0, max_iter, x, lam, ws, iws)
    return x, lam, st, it


@jit
def _norm(x):
    s = 0.0
    for c in range(x.shape[0]):
        s += x[c] * x[c]
    return math.sqrt(s)


@jit
def qp_project_ball(A, b, m, x0, f_max, max_iter):
    """argmin ½‖x − x0‖² s.t. A[:m] x ≤ b[:m] and ‖x‖ ≤ f_max (f_max ≤ 0: no ball).

    Returns (x, status QP_*, μ the ball's multiplier, iterations). Infeasible when the
    polyhedron is empty or does not meet the ball. One workspace serves every solve.
    """
    n = x0.shape[0]
    ws, iws = _qp_workspace(n, m)
    lam = np.zeros(max(m, 1))
    x = np.empty(n)
    st, it = _qp_solve(A, b, m, x0, 1.0, max_iter, x, lam, ws, iws)
    if st != QP_OK or f_max <= 0.0:
        return x, st, 0.0, it
    nx = _norm(x)
    if nx <= f_max * (1.0 + 1e-12):
        return x, QP_OK, 0.0, it
    # the ball is active: μ > 0 with ‖Π_P(x0/(1+μ))‖ = f_max
    zero = np.zeros(n)
    xinf = np.empty(n)
    st, k = _qp_solve(A, b, m, zero, 1.0, max_iter, xinf, lam, ws, iws)
    it += k
    if st != QP_OK:
        return x, st, 0.0, it
    if _norm(xinf) > f_max * (1.0 + 1e-9):
        return xinf, QP_INFEASIBLE, math.inf, it
    lo = 0.0
    hi = 1.0
    xhi = x                # the iterate at hi (the unconstrained-ball solution until bracketed)
    xm = np.empty(n)
    bracketed = False
    for _ in range(80):   # bracket: ‖x(hi)‖ ≤ f_max
        xhi = xm
        st, k = _qp_solve(A, b, m, x0, 1.0 + hi, max_iter, xhi, lam, ws, iws)
        it += k
        if _norm(xhi) <= f_max:
            bracketed = True
            break
        lo = hi
        hi *= 4.0
    if not bracketed:     # ‖Π_P(0)‖ = f_max to rounding: μ = ∞
        return xinf, QP_OK, math.inf, it
    xbest = x              # xhi's values move here, so xm is free for the bisection
    for c in range(n):
        xbest[c] = xhi[c]
    for _ in range(_MAX_BISECT):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        st, k = _qp_solve(A, b, m, x0, 1.0 + mid, max_iter, xm, lam, ws, iws)
        it += k
        nm = _norm(xm)
        if nm <= f_max:
            hi = mid
            for c in range(n):
                xbest[c] = xm[c]
            if f_max - nm <= 1e-13 * f_max:
                break
        else:
            lo = mid
    return xbest, QP_OK, hi, it


@jit
def cbf_constraints(mass, f_ext, v, normals, distances, visible, count, alpha0, alpha1, d_safe, A, b):
    """Rows a_k, b_k of (C2) for the visible obstacles into A (≥K, 3), b (≥K,); returns their number."""
    m = 0
    for k in range(count):
        if not visible[k]:
            continue
        nf = 0.0
        nv = 0.0
        for c in range(3):
            A[m, c] = normals[k, c]
            nf += normals[k, c] * f_ext[c]
            nv += normals[k, c] * v[c]
        b[m] = -nf + mass * (alpha0 * (distances[k] - d_safe) - alpha1 * nv)
        m += 1
    return m


@jit
def cbf_solve(A, b, m, f_nom, f_max):
    """(C3) for given rows: returns (f* (3,), infeasible, number of active obstacle constraints)."""
    max_iter = 20 * (m + 3) + 50
    if m == 1 and f_max <= 0.0:     # closed form for one half-space
        viol = -b[0]
        aa = 0.0
        for c in range(3):
            viol += A[0, c] * f_nom[c]
            aa += A[0, c] * A[0, c]
        f = f_nom.copy()
        if viol > 0.0 and aa > 0.0:
            for c in range(3):
                f[c] -= viol / aa * A[0, c]
            return f, False, 1
        return f, False, 0
    f, st, mu, it = qp_project_ball(A, b, m, f_nom, f_max, max_iter)
    if st == QP_OK:
        n_act = 0
        for i in range(m):
            s = -b[i]
            for c in range(3):
                s += A[i, c] * f[c]
            if s > -_REL_TOL * (1.0 + abs(b[i]) + _norm(f)):
                n_act += 1
        return f, False, n_act
    # best effort: softened constraints in (f, s') with s = s'/√ρ, always feasible
    n = 3 + m
    As = np.zeros((m, n))
    y0 = np.zeros(n)
    for c in range(3):
        y0[c] = f_nom[c]
    inv = 1.0 / math.sqrt(SOFT_WEIGHT)
    for i in range(m):
        for c in range(3):
            As[i, c] = A[i, c]
        As[i, 3 + i] = -inv
    y, _, _, _ = qp_project(As, b, m, y0, 20 * (m + n) + 50)
    f = y[:3].copy()
    if f_max > 0.0:
        nf = _norm(f)
        if nf > f_max:
            f *= f_max / nf
    return f, True, m


@jit
def cbf_filter(mass, f_nom, f_ext, v, normals, distances, visible, count, alpha0, alpha1, d_safe, f_max):
    """The CBF safety filter (C1)–(C3) for one vehicle.

    mass kg; f_nom (3,) N the nominal desired force (eq. 6/19 without the avoidance term);
    f_ext (3,) N; v (3,) m/s; normals (K, 3) unit vectors towards the obstacles, distances
    (K,) m, visible (K,) bool, first ``count`` entries read; alpha0 1/s², alpha1 1/s;
    d_safe m (barrier h = d − d_safe); f_max N (bound ‖f‖ ≤ f_max on the filtered force;
    0: none). Returns (f_correction = f* − f_nom (3,) N, infeasible flag, active weight: 1.0
    when a barrier constraint is active, else 0.0).
    """
    A = np.empty((max(count, 1), 3))
    b = np.empty(max(count, 1))
    m = cbf_constraints(mass, f_ext, v, normals, distances, visible, count, alpha0, alpha1, d_safe, A, b)
    f, infeasible, n_act = cbf_solve(A, b, m, f_nom, f_max)
    corr = f - f_nom
    return corr, infeasible, 1.0 if n_act > 0 else 0.0
