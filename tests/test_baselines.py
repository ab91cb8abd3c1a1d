"""Baselines: the APF repulsion (control/apf.py) and the CBF safety filter (control/cbf.py).

The QP solver is checked against an exact enumeration of active sets (the optimum of a
strictly convex QP in 3 variables is the unique KKT point of some set of ≤ 3 independent
constraints) and, with the norm bound, against scipy's SLSQP and the KKT conditions.
The trap scene (tests at the end): APF stops at the local minimum in front of a wide
wall while gyroscopic avoidance reaches the goal, in a point-mass model of Algorithm 1's
translational loop (m ẍ = f_d, exact for the fully actuated satellite without saturation),
and for gyroscopic avoidance also in the full simulator.
"""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from gyroavoid.control import ControllerConfig
from gyroavoid.control.apf import apf_force, apf_magnitude, apf_potential
from gyroavoid.control.cbf import (QP_INFEASIBLE, QP_OK, cbf_constraints, cbf_filter, cbf_solve, qp_project,
                                   qp_project_ball)
from gyroavoid.control.gyroscopic import D_MIN

# ----------------------------------------------------------------------------- APF


def _one(n, d, visible=True):
    return np.array([n], float), np.array([d], float), np.array([visible])


def test_apf_direction_and_magnitude():
    n = np.array([0.6, 0.8, 0.0])
    k, d0, d = 0.5, 1.5, 0.4
    f, w = apf_force(*_one(n, d), 1, k, d0)
    expected = k * (1 / d - 1 / d0) / d**2
    assert np.allclose(f, -expected * n, rtol=1e-14)
    assert w == 1.0
    assert f @ n < 0.0            # away from the obstacle


def test_apf_zero_beyond_range_and_when_not_visible():
    n = np.array([1.0, 0.0, 0.0])
    for d in (1.5, 1.6, 10.0):
        f, w = apf_force(*_one(n, d), 1, 0.5, 1.5)
        assert np.all(f == 0.0) and w == 0.0
    f, w = apf_force(*_one(n, 0.3, visible=False), 1, 0.5, 1.5)
    assert np.all(f == 0.0) and w == 0.0
    f, w = apf_force(*_one(n, 0.3), 0, 0.5, 1.5)      # count = 0
    assert np.all(f == 0.0) and w == 0.0


@pytest.mark.parametrize("d", [0.0, -0.1, -5.0, 1e-12, D_MIN])
def test_apf_finite_in_contact(d):
    f, w = apf_force(*_one(np.array([0.0, 0.0, 1.0]), d), 1, 0.5, 1.5)
    assert np.all(np.isfinite(f))
    expected = 0.5 * (1 / D_MIN - 1 / 1.5) / D_MIN**2
    assert f[2] == pytest.approx(-expected, rel=1e-12)


def test_apf_sums_over_obstacles():
    normals = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]])
    dists = np.array([0.5, 0.7, 3.0])
    vis = np.array([True, True, True])
    f, w = apf_force(normals, dists, vis, 3, 0.5, 1.5)
    m0, _ = apf_magnitude(0.5, 0.5, 1.5, 0.0)
    m1, _ = apf_magnitude(0.7, 0.5, 1.5, 0.0)
    assert np.allclose(f, [-m0, -m1, 0.0])


def test_apf_is_the_gradient_of_its_potential():
    k, d0 = 0.5, 1.5
    for d in np.linspace(0.05, 1.45, 29):
        h = 1e-6
        dU = (apf_potential(d + h, k, d0) - apf_potential(d - h, k, d0)) / (2 * h)
        mag, _ = apf_magnitude(d, k, d0, 0.0)
        assert mag == pytest.approx(-dU, rel=1e-6)     # f = −∇U, ∇d = −n


def test_apf_smooth_variant():
    k, d0, band = 0.5, 1.5, 0.5
    # equal to FIRAS inside (1 − band) d0
    for d in (0.1, 0.5, 0.75):
        assert apf_magnitude(d, k, d0, band)[0] == apf_magnitude(d, k, d0, 0.0)[0]
    # C² at d0: value and first two one-sided derivatives vanish (classic law: slope −k/d0⁴)
    h = 1e-4
    m = [apf_magnitude(d0 - i * h, k, d0, band)[0] for i in range(3)]
    assert abs(m[1]) < 1e-9
    assert abs((m[1] - m[0]) / h) < 1e-5
    assert abs((m[2] - 2 * m[1] + m[0]) / h**2) < 1e-2
    classic_slope = (apf_magnitude(d0 - h, k, d0, 0.0)[0]) / h
    assert classic_slope == pytest.approx(k / d0**4, rel=1e-3)
    # weight in (0, 1) in the band
    _, w = apf_magnitude(1.2, k, d0, band)
    assert 0.0 < w < 1.0


# ----------------------------------------------------------------------------- QP solver


def _enumerate(A, b, x0):
    """Exact optimum of min ½‖x − x0‖² s.t. Ax ≤ b by enumerating active sets (None: infeasible)."""
    m, n = A.shape
    best = None
    scale = 1.0 + np.abs(b).max(initial=0.0) + np.abs(x0).max()
    for q in range(0, min(m, n) + 1):
        for S in itertools.combinations(range(m), q):
            S = list(S)
            if q == 0:
                x, lam = x0.copy(), np.zeros(0)
            else:
                As = A[S]
                G = As @ As.T
                if np.linalg.matrix_rank(G, tol=1e-10) < q:
                    continue
                lam = np.linalg.solve(G, As @ x0 - b[S])
                x = x0 - As.T @ lam
            if np.all(lam >= -1e-12 * scale) and np.all(A @ x - b <= 1e-10 * (scale + np.abs(x).max())):
                val = float(np.sum((x - x0) ** 2))
                if best is None or val < best[0]:
                    best = (val, x)
    return None if best is None else best[1]


def _random_problem(rng, m, feasible):
    A = rng.normal(size=(m, 3))
    A /= np.linalg.norm(A, axis=1)[:, None]
    x0 = rng.normal(size=3) * 3.0
    if feasible:   # half-spaces that all contain a point within 2 of the origin (bounded solutions)
        xf = rng.normal(size=3)
        b = A @ xf + rng.exponential(1.0, size=m) * rng.choice([0.0, 1.0], size=m, p=[0.3, 0.7])
    else:
        b = rng.normal(size=m) * 2.0
    return A, b, x0


def test_qp_matches_active_set_enumeration_on_random_feasible_problems():
    rng = np.random.default_rng(7)
    worst = 0.0
    n_active = set()
    for _ in range(1500):
        m = int(rng.integers(1, 9))
        A, b, x0 = _random_problem(rng, m, feasible=True)
        x, lam, st, it = qp_project(A, b, m, x0, 1000)
        xe = _enumerate(A, b, x0)
        assert xe is not None and st == QP_OK
        worst = max(worst, float(np.abs(x - xe).max()))
        n_active.add(int(np.sum(lam > 0)))
        # KKT: stationarity and complementarity
        assert np.all(lam >= 0.0)
        assert np.allclose(x - x0 + A.T @ lam, 0.0, atol=1e-9)
        assert np.all(np.abs(lam * (A @ x - b)) < 1e-8)
    assert worst < 1e-8
    assert n_active >= {0, 1, 2, 3}     # the set exercised every size of active set


def test_qp_flags_infeasible_problems_and_agrees_on_the_rest():
    rng = np.random.default_rng(11)
    n_inf = 0
    for _ in range(1500):
        m = int(rng.integers(2, 9))
        A, b, x0 = _random_problem(rng, m, feasible=False)
        x, lam, st, it = qp_project(A, b, m, x0, 1000)
        xe = _enumerate(A, b, x0)
        if xe is None:
            n_inf += 1
            assert st == QP_INFEASIBLE
        elif np.abs(xe).max() < 1e3:            # leave out near-infeasible, badly conditioned ones
            assert st == QP_OK
            assert np.abs(x - xe).max() < 1e-8 * (1 + np.abs(xe).max())
    assert n_inf > 100


def test_qp_with_norm_bound_matches_slsqp_and_kkt():
    from scipy.optimize import minimize
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(300):
        m = int(rng.integers(1, 6))
        A, b, x0 = _random_problem(rng, m, feasible=True)
        xf_norm = np.linalg.norm(_enumerate(A, b, np.zeros(3)))
        F = xf_norm + rng.uniform(0.05, 3.0)           # the ball meets the polyhedron
        x, st, mu, it = qp_project_ball(A, b, m, x0, F, 1000)
        assert st == QP_OK
        assert np.linalg.norm(x) <= F * (1 + 1e-12)
        assert np.all(A @ x - b <= 1e-9)
        cons = [{"type": "ineq", "fun": lambda y: b - A @ y, "jac": lambda y: -A},
                {"type": "ineq", "fun": lambda y: F * F - y @ y, "jac": lambda y: -2 * y}]
        best = None
        for start in (x0, np.zeros(3), x):
            r = minimize(lambda y: 0.5 * np.sum((y - x0) ** 2), start, jac=lambda y: y - x0, constraints=cons,
                         method="SLSQP", options=dict(ftol=1e-14, maxiter=1000))
            feasible = np.all(A @ r.x - b <= 1e-8) and r.x @ r.x <= F * F + 1e-8
            if feasible and (best is None or r.fun < best.fun):
                best = r
        assert best is not None
        assert np.abs(x - best.x).max() < 1e-6
        assert 0.5 * np.sum((x - x0) ** 2) <= best.fun + 1e-7   # SLSQP may sit 1e-8 outside
        # KKT of the ball problem: x − x0 + Aᵀλ + μx = 0 with λ ≥ 0 on the active rows
        if mu > 0:
            assert np.linalg.norm(x) == pytest.approx(F, rel=1e-9)
            act = np.flatnonzero(A @ x - b > -1e-9)
            M = np.column_stack([A[act].T, x]) if act.size else x[:, None]
            coef, *_ = np.linalg.lstsq(M, x0 - x, rcond=None)
            assert np.allclose(M @ coef, x0 - x, atol=1e-8)
            assert np.all(coef >= -1e-8)
            checked += 1
    assert checked > 50


# ----------------------------------------------------------------------------- CBF filter

def _scene(normals, dists, visible=None):
    N = np.array(normals, float)
    N /= np.linalg.norm(N, axis=1)[:, None]
    D = np.array(dists, float)
    V = np.ones(len(D), bool) if visible is None else np.array(visible)
    return N, D, V


def test_cbf_inactive_returns_nominal():
    N, D, V = _scene([[1, 0, 0]], [1.5])
    f_nom = np.array([0.3, -0.2, 0.1])
    corr, bad, w = cbf_filter(5.0, f_nom, np.zeros(3), np.array([0.1, 0, 0]), N, D, V, 1, 0.25, 1.0, 0.1, 0.0)
    assert np.all(corr == 0.0) and not bad and w == 0.0
    # not visible: ignored even if violated
    corr, bad, w = cbf_filter(5.0, np.array([50.0, 0, 0]), np.zeros(3), np.array([2.0, 0, 0]), N,
                              np.array([0.2]), np.array([False]), 1, 0.25, 1.0, 0.1, 0.0)
    assert np.all(corr == 0.0) and w == 0.0


def test_cbf_constraints_hold_at_the_solution():
    rng = np.random.default_rng(5)
    for _ in range(500):
        K = int(rng.integers(1, 6))
        N, D, V = _scene(rng.normal(size=(K, 3)), rng.uniform(0.05, 2.0, size=K), rng.random(K) < 0.8)
        mass = rng.uniform(0.5, 5.0)
        f_nom, f_ext, v = rng.normal(size=3) * 3, rng.normal(size=3), rng.normal(size=3)
        a0, a1, ds = 0.5, 1.5, 0.1
        corr, bad, w = cbf_filter(mass, f_nom, f_ext, v, N, D, V, K, a0, a1, ds, 0.0)
        f = f_nom + corr
        if bad:
            continue
        # (C1) with ḣ = −nᵀẋ, ḧ = −nᵀ(f_ext + f)/m
        for k in range(K):
            if V[k]:
                h, hd, hdd = D[k] - ds, -N[k] @ v, -N[k] @ (f_ext + f) / mass
                assert hdd + a1 * hd + a0 * h >= -1e-9
        A = np.zeros((K, 3))
        b = np.zeros(K)
        m = cbf_constraints(mass, f_ext, v, N, D, V, K, a0, a1, ds, A, b)
        xe = _enumerate(A[:m], b[:m], f_nom)
        assert np.abs(f - xe).max() < 1e-8 * (1 + np.abs(xe).max())
        assert (w > 0) == (np.linalg.norm(corr) > 0)


def test_cbf_closed_form_equals_qp_for_one_constraint():
    rng = np.random.default_rng(9)
    for _ in range(500):
        A = rng.normal(size=(1, 3))
        b = rng.normal(size=1)
        f_nom = rng.normal(size=3) * 2
        f_cf, bad, n_act = cbf_solve(A, b, 1, f_nom, 0.0)          # closed form
        x, lam, st, _ = qp_project(A, b, 1, f_nom, 100)             # active-set QP
        assert not bad and st == QP_OK
        assert np.allclose(f_cf, x, atol=1e-12)
        assert n_act == int(lam[0] > 0)


def test_cbf_flags_a_contradictory_set_and_returns_a_best_effort():
    # squeezed between two obstacles that both demand a push: a₁ = +x, a₂ = −x, b₁ + b₂ < 0
    N, D, V = _scene([[1, 0, 0], [-1, 0, 0]], [0.0, 0.0])
    v = np.array([0.0, 0.0, 0.0])
    f_nom = np.array([0.0, 1.0, 0.0])
    corr, bad, w = cbf_filter(1.0, f_nom, np.zeros(3), v, N, D, V, 2, 1.0, 2.0, 0.2, 0.0)
    assert bad
    assert np.all(np.isfinite(corr))
    assert abs(corr[0]) < 1e-6 and abs(corr[1]) < 1e-6      # the compromise: x-push cancels, y kept
    # a bound the barrier cannot respect: needs |f| ≥ 2 m α₁ |ẋ| ... with f_max = 0.1 N
    N, D, V = _scene([[1, 0, 0]], [0.15])
    corr, bad, w = cbf_filter(1.0, np.zeros(3), np.zeros(3), np.array([2.0, 0, 0]), N, D, V, 1, 1.0, 2.0, 0.1, 0.1)
    assert bad and np.linalg.norm(corr) <= 0.1 + 1e-12
    # the same without the bound is feasible
    corr, bad, w = cbf_filter(1.0, np.zeros(3), np.zeros(3), np.array([2.0, 0, 0]), N, D, V, 1, 1.0, 2.0, 0.1, 0.0)
    assert not bad and w == 1.0 and corr[0] < -3.9


def test_cbf_never_nan_in_contact():
    N, D, V = _scene([[0, 0, 1], [0, 1, 0]], [-0.2, 0.0])
    corr, bad, w = cbf_filter(0.5, np.array([0, 0, 4.9]), np.array([0, 0, -4.9]), np.array([0, 0.5, 0.5]),
                              N, D, V, 2, 1.0, 2.0, 0.1, 9.81)
    assert np.all(np.isfinite(corr))


# ----------------------------------------------------------------------------- configuration

def test_config_accepts_baselines_and_validates_their_fields():
    for t in ("apf", "cbf"):
        assert ControllerConfig(type=t).validated().type == t
    with pytest.raises(ValueError, match="controller.apf_gain"):
        ControllerConfig(apf_gain=-1.0).validated()
    with pytest.raises(ValueError, match="controller.cbf_alpha0"):
        ControllerConfig(cbf_alpha0=0.0).validated()
    with pytest.raises(ValueError, match="controller.cbf_force_limit"):
        ControllerConfig(cbf_force_limit=math.nan).validated()
    with pytest.raises(ValueError, match="controller.apf_range: must not exceed detection_range"):
        ControllerConfig(type="apf", apf_range=3.0, detection_range=2.0).validated()
    assert ControllerConfig(cbf_margin=0.0).validated().cbf_margin == 0.0


# ----------------------------------------------------------------------------- the trap scene

def point_mass_run(scene, method, dt=0.01, duration=None):
    """Algorithm 1's translational loop on a point mass: m ẍ = −k_x Δx − k_v ẋ + f_avoid
    (f_ext cancelled by f_d), the vehicle as its bounding sphere, closed-form distances.

    Stands in for the kernel until the baselines are wired into ``vehicle_control``.
    Returns (min clearance m, final position error m, final speed m/s, CBF infeasible steps).
    """
    from gyroavoid.control.activation import ACTIVATION_ON_OFF, ACTIVATION_SMOOTH
    from gyroavoid.control.gyroscopic import total_gyroscopic_force
    from gyroavoid.geometry.distance_kernels import pair_signed_distance
    from gyroavoid.geometry.shapes import SHAPE_SPHERE

    sc = scene.scenario
    veh = sc.vehicles[0]
    cfg, m = veh.controller, veh.params.mass
    obs = sc.obstacles
    K = len(obs)
    x, v, g = veh.position.copy(), np.zeros(3), veh.goal.position
    N, D, vis = np.zeros((K, 3)), np.zeros(K), np.zeros(K, bool)
    pa, pb, n = np.zeros(3), np.zeros(3), np.zeros(3)
    prm = np.array([veh.shape.bounding_radius, 0.0, 0.0, 0.0])
    smooth = cfg.activation == "smooth"
    min_clear, n_infeasible = np.inf, 0
    for _ in range(int(round((duration or sc.duration) / dt))):
        for k, o in enumerate(obs):
            D[k] = pair_signed_distance(SHAPE_SPHERE, prm, x, np.eye(3), o.shape.kind, o.shape.params(),
                                        o.position, o.attitude, pa, pb, n)
            N[k] = n
            vis[k] = D[k] < cfg.detection_range
        min_clear = min(min_clear, D.min())
        f_nom = -cfg.k_x * (x - g) - cfg.k_v * v
        if method == "gyroscopic":
            fa, _ = total_gyroscopic_force(v, N, D, vis, K, cfg.k_g, cfg.v_max, cfg.detection_range,
                                           ACTIVATION_SMOOTH if smooth else ACTIVATION_ON_OFF,
                                           cfg.distance_band, cfg.heading_band, cfg.gyro_force_limit)
        elif method == "apf":
            fa, _ = apf_force(N, D, vis, K, cfg.apf_gain, cfg.apf_range, cfg.apf_band if smooth else 0.0)
        else:
            fa, bad, _ = cbf_filter(m, f_nom, np.zeros(3), v, N, D, vis, K, cfg.cbf_alpha0, cfg.cbf_alpha1,
                                    cfg.cbf_margin, cfg.cbf_force_limit)
            n_infeasible += bool(bad)
        v = v + dt * (f_nom + fa) / m      # semi-implicit Euler
        x = x + dt * v
    return min_clear, float(np.linalg.norm(x - g)), float(np.linalg.norm(v)), n_infeasible


@pytest.mark.parametrize("model", ["quadrotor", "satellite"])
@pytest.mark.parametrize("seed", [0, 1])
def test_trap_apf_gets_stuck_and_gyroscopic_does_not_point_mass(model, seed):
    from gyroavoid.scenarios.generators import generate
    scene = generate("trap", seed, model, controller={"profile": "paper"})   # the point-mass loop is the paper law
    clear, err, speed, _ = point_mass_run(scene, "apf")
    assert clear > 0.0                      # APF does not collide ...
    assert err > 1.0 and speed < 0.01       # ... it stops in front of the wall: a local minimum
    clear, err, speed, _ = point_mass_run(scene, "gyroscopic")
    assert clear > 0.0 and err < scene.scenario.vehicles[0].goal.tolerance


@pytest.mark.parametrize("model", ["quadrotor", "satellite"])
def test_trap_gyroscopic_reaches_the_goal_in_the_simulator(model):
    from gyroavoid.scenarios.generators import generate
    from gyroavoid.simulation import simulate
    m = simulate(generate("trap", 0, model).scenario).metrics["vehicles"][0]
    assert not m["collided"] and m["time_to_goal_s"] is not None


@pytest.mark.parametrize("model", ["quadrotor", "satellite"])
def test_trap_apf_gets_stuck_in_the_simulator(model):
    from gyroavoid.scenarios.generators import generate
    from gyroavoid.simulation import simulate
    from gyroavoid.simulation import world
    assert hasattr(world, "CTRL_APF"), "APF is not wired into the kernel"
    m = simulate(generate("trap", 0, model, controller={"type": "apf"}).scenario).metrics["vehicles"][0]
    assert not m["collided"] and m["time_to_goal_s"] is None
    assert m["final_position_error_m"] > 1.0 and m["final_speed_m_s"] < 0.01


def test_cbf_infeasibility_is_counted_in_the_simulator():
    """A fast approach with a weak force bound: the barrier cannot be kept; the metric says so."""
    from gyroavoid.geometry import Sphere
    from gyroavoid.simulation import Goal, ObstacleSpec, Scenario, VehicleSpec, simulate
    from gyroavoid.vehicles import SatelliteParams

    def run(limit):
        p = SatelliteParams()
        ctrl = p.default_controller().with_overrides(type="cbf", cbf_force_limit=limit)
        v = VehicleSpec(name="s", params=p, goal=Goal([3.0, 0.0, 0.0]), position=[-3.0, 0.0, 0.0],
                        velocity=[1.5, 0.0, 0.0], controller=ctrl)
        sc = Scenario(name="cbf-squeeze", vehicles=[v], obstacles=[ObstacleSpec(Sphere(0.8), [0.0, 0.02, 0.0])],
                      duration=8.0, dt=0.01)
        return simulate(sc).metrics["vehicles"][0]

    weak, free = run(0.05), run(0.0)
    assert weak["cbf_infeasible_fraction"] > 0.0
    assert free["cbf_infeasible_fraction"] == 0.0
    assert run(0.05)["cbf_infeasible_fraction"] == weak["cbf_infeasible_fraction"]   # deterministic
