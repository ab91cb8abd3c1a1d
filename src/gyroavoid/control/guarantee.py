"""Guarantee-aware activation: the detection range, speed or gain that leaves room to turn.

With a bounded lateral acceleration a_max the gyroscopic term turns the velocity at a rate of
at most a_max / v, so a vehicle moving at speed v needs a turn radius r = v² / a_max and has
to start turning early enough. The derivation (docs/control-bounds.md) gives the distance
D_turn at which the full turn must begin:

- obstacle locally a plane (a wall; the worst case of a convex obstacle met head-on):
  D_turn = r + d_s — after a quarter circle the vehicle is moving parallel to the wall,
  r closer to it;
- a sphere of effective radius ρ_e = ρ + r_v (obstacle radius plus vehicle radius, since
  prox measures surface to surface), met head-on: with P = ρ_e + d_s,
  D_turn = √(P² + 2 r P) − ρ_e (≤ r + d_s; it tends to it as ρ → ∞);

and the detection range must cover D_turn plus what is travelled before the full turn is
under way — the response delay δ (zero-order hold, actuator or backstepping lag) and the
activation ramp, over which the weight rises from 0 at R to 1 at (1 − f) R and the turn is
conservatively not counted:

    R = (D_turn(v) + v δ) / (1 − f).

Assumptions, each stated in the docs: constant speed at most v (the gyroscopic force does no
work; braking only shrinks r); the avoidance term delivers a_max perpendicular to ẋ, away
from n, once fully engaged (the gain is high enough: :func:`gain_for`), and the other force
terms do not oppose the turn (subtract their lateral share from a_max otherwise); a point
vehicle with fixed attitude (r_v folds a spherical vehicle into ρ_e).

All functions here are plain Python (planning-time, not hot path); SI units; a bad argument
raises ValueError naming it.
"""
from __future__ import annotations

import math

from ..checks import above, at_least, in_interval, number

__all__ = ["turn_radius", "turn_distance", "detection_range_for", "max_speed_for", "gain_for",
           "backstepping_delay", "guaranteed_config"]


def _num(name: str, x, *, low: float = 0.0, strict: bool = False, allow_inf: bool = False) -> float:
    """An argument: a number (+inf only with ``allow_inf``) > low (``strict``) or >= low."""
    v = number(x, name, allow_inf=allow_inf)
    return above(v, name, low) if strict else at_least(v, name, low)


def _fraction(name: str, f) -> float:
    return in_interval(_num(name, f), name, 0.0, 1.0, closed="[)")


def turn_radius(a_max: float, speed: float) -> float:
    """r = v² / a_max (m): the radius of the tightest turn at speed v (m/s) with a_max (m/s²)."""
    a_max = _num("a_max", a_max, strict=True)
    speed = _num("speed", speed)
    return speed * speed / a_max


def turn_distance(a_max: float, speed: float, d_safe: float, radius: float = math.inf,
                  vehicle_radius: float = 0.0) -> float:
    """D_turn (m): the clearance at which a full turn must begin to stay ≥ d_safe away.

    a_max m/s²; speed m/s; d_safe m (≥ 0); radius: obstacle radius ρ (m, > 0; inf: a plane);
    vehicle_radius r_v (m, ≥ 0; only for a sphere: the vehicle's bounding sphere).
    """
    r = turn_radius(a_max, speed)
    d_safe = _num("d_safe", d_safe)
    radius = _num("radius", radius, strict=True, allow_inf=True)
    vehicle_radius = _num("vehicle_radius", vehicle_radius)
    if math.isinf(radius):
        return r + d_safe
    rho = radius + vehicle_radius
    P = rho + d_safe
    # √(P² + 2rP) − ρ written as d_s + 2rP / (√(P² + 2rP) + P), exact for large ρ
    return d_safe + 2.0 * r * P / (math.sqrt(P * P + 2.0 * r * P) + P)


def _smoothstep5(x):
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    return x * x * x * (x * (6.0 * x - 15.0) + 10.0)


def _required_force(mass, a_max, force_limit):
    """Unbounded term (N) whose smoothly bounded value is m a_max (see :func:`gain_for`)."""
    F_req = mass * a_max
    if force_limit is not None and force_limit != 0.0:
        F_lim = _num("force_limit", force_limit, strict=True)
        if F_lim <= F_req:
            raise ValueError(f"force_limit: must exceed mass * a_max = {F_req:g} N (the smooth bound never "
                             f"reaches its limit), got {force_limit!r}")
        F_req = F_req / math.sqrt(1.0 - (F_req / F_lim) ** 2)
    return F_req


def detection_range_for(a_max: float, speed: float, d_safe: float, ramp_fraction: float = 0.0,
                        delay: float = 0.0, radius: float = math.inf, vehicle_radius: float = 0.0, *,
                        mass: float | None = None, k_g: float | None = None, v_max: float = 1.0,
                        force_limit: float | None = None) -> float:
    """Detection range R (m) that keeps a head-on approach at ``speed`` outside ``d_safe``.

    a_max: lateral acceleration the avoidance term can deliver (m/s², > 0); speed v (m/s,
    ≥ 0); d_safe (m, ≥ 0); ramp_fraction f ∈ [0, 1): ``distance_band`` of the smooth
    activation (0 for on/off); delay δ (s, ≥ 0): response delay (:func:`backstepping_delay`,
    or the controller period for a fully actuated vehicle); radius, vehicle_radius: see
    :func:`turn_distance`.

    Without a gain: R = (D_turn + v δ)/(1 − f), no turn counted during the ramp. With the
    gain (``mass`` kg, ``k_g`` kg, ``v_max`` m/s, ``force_limit`` N or None): the ramp is
    credited up to the point where the weighted, bounded term first delivers m·a_max, i.e.
    R = d*/(1 − f s*) with d* = D_turn + v δ and S(s*) = F_req d*/(k_g v_max v) (S the quintic
    smoothstep of the activation; F_req as in :func:`gain_for`). Raises ValueError naming
    ``k_g`` when the gain cannot deliver a_max at d* even at full weight.
    """
    f = _fraction("ramp_fraction", ramp_fraction)
    delay = _num("delay", delay)
    D = turn_distance(a_max, speed, d_safe, radius, vehicle_radius)
    d_star = D + float(speed) * delay
    if k_g is None or float(speed) == 0.0:
        return d_star / (1.0 - f)
    if mass is None:
        raise ValueError("mass: needed with k_g")
    mass = _num("mass", mass, strict=True)
    k_g = _num("k_g", k_g, strict=True)
    v_max = _num("v_max", v_max, strict=True)
    w_req = _required_force(mass, float(a_max), force_limit) * d_star / (k_g * v_max * float(speed))
    if w_req > 1.0 + 1e-9:          # (round-off: the gain of gain_for gives w_req = 1)
        need = gain_for(mass, a_max, speed, d_safe, v_max, force_limit, delay, radius, vehicle_radius)
        raise ValueError(f"k_g: {k_g:g} cannot deliver a_max = {a_max:g} m/s² at {d_star:.4g} m; "
                         f"needs at least {need:.4g}")
    if f == 0.0:
        return d_star
    lo, hi = 0.0, 1.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if _smoothstep5(mid) < w_req:
            lo = mid
        else:
            hi = mid
    return d_star / (1.0 - f * hi)


def max_speed_for(a_max: float, detection_range: float, d_safe: float, ramp_fraction: float = 0.0,
                  delay: float = 0.0, radius: float = math.inf, vehicle_radius: float = 0.0) -> float:
    """Largest approach speed (m/s) for which ``detection_range`` is enough (inverse of the above).

    Returns 0.0 when even a vehicle at rest is too close (R (1 − f) < d_safe). Units and
    arguments as :func:`detection_range_for`.
    """
    R = _num("detection_range", detection_range, strict=True)
    f = _fraction("ramp_fraction", ramp_fraction)
    delay = _num("delay", delay)
    a = _num("a_max", a_max, strict=True)
    d_safe = _num("d_safe", d_safe)
    radius = _num("radius", radius, strict=True, allow_inf=True)
    _num("vehicle_radius", vehicle_radius)
    room = R * (1.0 - f)
    if room <= d_safe:
        return 0.0
    if math.isinf(radius):
        # v²/a + δ v − (room − d_s) = 0
        c = room - d_safe
        return 2.0 * c / (delay + math.sqrt(delay * delay + 4.0 * c / a))
    # monotone: D_turn(v) + v δ increases with v; bisection on [0, v_hi]
    lo = 0.0
    hi = math.sqrt(a * room) + 1.0
    while turn_distance(a, hi, d_safe, radius, vehicle_radius) + hi * delay < room:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if turn_distance(a, mid, d_safe, radius, vehicle_radius) + mid * delay <= room:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-12 * hi:
            break
    return lo


def gain_for(mass: float, a_max: float, speed: float, d_safe: float, v_max: float,
             force_limit: float | None = None, delay: float = 0.0, radius: float = math.inf,
             vehicle_radius: float = 0.0) -> float:
    """k_g (kg) such that the gyroscopic term delivers m·a_max where the full turn must be commanded.

    The term's magnitude at clearance d is F = k_g v_max v / d (eq. 7 with c ⟂ ẋ), growing as
    d shrinks, so it suffices that it delivers m a_max at d* = D_turn + v δ (the turn command
    then reaches the vehicle at D_turn). With the smooth bound F ← F/√(1 + (F/F_lim)²)
    (``gyro_force_limit`` = F_lim > m a_max) the unbounded F must be
    m a_max / √(1 − (m a_max/F_lim)²) there. mass kg; a_max m/s²; speed m/s (> 0); d_safe m;
    v_max m/s (the speed scale of eq. 7); force_limit N or None (no bound); delay s.
    """
    mass = _num("mass", mass, strict=True)
    a = _num("a_max", a_max, strict=True)
    v = _num("speed", speed, strict=True)
    v_max = _num("v_max", v_max, strict=True)
    delay = _num("delay", delay)
    F_req = _required_force(mass, a, force_limit)
    d_star = turn_distance(a, v, d_safe, radius, vehicle_radius) + v * delay
    return F_req * d_star / (v_max * v)


def backstepping_delay(k_eta: float, k_zeta: float, dt: float, smooth: bool = True) -> float:
    """Response delay of Algorithm 2's applied force to a change of f_d, s.

    With a smooth (C²) activation, f_d is smooth and Algorithm 2 carries ḟ_d and ċ as
    feed-forward (lines 2 and 6): η and ζ stay near zero and the applied force tracks f_d up to
    the lag of the two backward differences and the zero-order hold, about 2h (measured in
    tests/test_guarantee.py: the quadrotor clears at the range derived with 2h). With the
    on/off switch, f_d jumps and the jump is absorbed by the two loops η̇ = −k_η η (eq. 22) and
    ζ̇ = −k_ζ ζ (eq. 27); a cascade of first-order lags delays the displacement it produces by
    the sum of the time constants: 1/k_η + 1/k_ζ + h.
    """
    k_eta = _num("k_eta", k_eta, strict=True)
    k_zeta = _num("k_zeta", k_zeta, strict=True)
    dt = _num("dt", dt)
    if smooth:
        return 2.0 * dt
    return 1.0 / k_eta + 1.0 / k_zeta + dt


def guaranteed_config(config, *, mass: float, a_max: float, speed: float, d_safe: float, dt: float,
                      solve_for: str = "detection_range", fully_actuated: bool = True,
                      radius: float = math.inf, vehicle_radius: float = 0.0):
    """A :class:`~gyroavoid.control.config.ControllerConfig` with the missing parameter set.

    ``solve_for="detection_range"``: raises ``k_g`` to :func:`gain_for` if it is lower (the
    term must be able to deliver a_max where the turn starts) and sets ``detection_range`` to
    :func:`detection_range_for` with that gain (the activation ramp credited).
    ``solve_for="gain"``: keeps the detection range and sets ``k_g`` to the smallest gain whose
    weighted term delivers m a_max at d* = D_turn + v δ, inside the activation ramp
    (k_g = gain_for / S((1 − d*/R)/f); gain_for itself for on/off); ValueError naming ``speed``
    when R < d* (no gain is enough; the message gives the largest safe speed). The ramp fraction
    is ``distance_band`` for the smooth activation and 0 for on/off; the delay is ``dt`` (fully
    actuated) or :func:`backstepping_delay`; the force
    bound is ``gyro_force_limit`` (0: none). mass kg, a_max m/s², speed m/s, d_safe m, dt s.
    """
    if solve_for not in ("detection_range", "gain"):
        raise ValueError(f"solve_for: must be 'detection_range' or 'gain', got {solve_for!r}")
    f = config.distance_band if config.activation == "smooth" else 0.0
    delay = _num("dt", dt) if fully_actuated else backstepping_delay(config.k_eta, config.k_zeta, dt,
                                                                      config.activation == "smooth")
    F_lim = config.gyro_force_limit if config.gyro_force_limit > 0 else None
    k_g = gain_for(mass, a_max, speed, d_safe, config.v_max, F_lim, delay, radius, vehicle_radius)
    if solve_for == "detection_range":
        k_g = max(config.k_g, k_g)
        R = detection_range_for(a_max, speed, d_safe, f, delay, radius, vehicle_radius, mass=mass, k_g=k_g,
                                v_max=config.v_max, force_limit=F_lim)
        return config.with_overrides(detection_range=R, k_g=k_g)
    # "gain": the range is given; the weight must deliver m a_max by d* inside the ramp
    R = config.detection_range
    d_star = turn_distance(a_max, speed, d_safe, radius, vehicle_radius) + float(speed) * delay
    if d_star > R * (1.0 + 1e-9):
        v_safe = max_speed_for(a_max, R, d_safe, 0.0, delay, radius, vehicle_radius)
        raise ValueError(f"speed: detection_range {R:g} m allows at most {v_safe:.4g} m/s with a_max {a_max:g} m/s² "
                         f"(even with an unbounded gain), got {speed!r}")
    w_allowed = _smoothstep5((1.0 - d_star / R) / f) if f > 0.0 else 1.0
    if w_allowed <= 0.0:
        raise ValueError(f"speed: detection_range {R:g} m leaves no room for the activation ramp at {speed!r} m/s")
    return config.with_overrides(k_g=k_g / w_allowed)
