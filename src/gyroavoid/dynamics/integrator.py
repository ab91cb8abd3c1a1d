"""A Runge–Kutta–Munthe-Kaas integrator of order 4 on SE(3) × R⁶ (eqs. 1–3).

Positions, velocities and body rates use classical RK4; the attitude is advanced in the Lie
algebra, R(t) = R₀ exp(θ̂(t)) with θ̇ = dexp⁻¹_{-θ}(ω), so every stage and the result stay on
SO(3) to round-off without any re-orthonormalisation. The control wrench is held constant
over the step (zero-order hold) in the body frame, as thrusters and rotors apply it.

The stages are written on scalars (numba keeps tuples in registers): this step runs millions
of times, and a heap allocation per small vector would cost more than the arithmetic.
"""
from __future__ import annotations

import math

from .._jit import hot, jit
from .external import ENV_GRAVITY, ENV_ORBIT

__all__ = ["rkmk4_step"]


@jit(inline="always")
def _expm(a, b, c):
    """Rodrigues: exp of the rotation vector (a, b, c) as a row-major 9-tuple."""
    t2 = a * a + b * b + c * c
    if t2 < 1e-8:
        s = 1.0 - t2 / 6.0 + t2 * t2 / 120.0
        k = 0.5 - t2 / 24.0 + t2 * t2 / 720.0
    else:
        t = math.sqrt(t2)
        s = math.sin(t) / t
        k = (1.0 - math.cos(t)) / t2
    return (1.0 - k * (b * b + c * c), -s * c + k * a * b, s * b + k * a * c,
            s * c + k * a * b, 1.0 - k * (a * a + c * c), -s * a + k * b * c,
            -s * b + k * a * c, s * a + k * b * c, 1.0 - k * (a * a + b * b))


@jit(inline="always")
def _mul(A, B):
    """Product of two row-major 3x3 9-tuples."""
    return (A[0] * B[0] + A[1] * B[3] + A[2] * B[6], A[0] * B[1] + A[1] * B[4] + A[2] * B[7],
            A[0] * B[2] + A[1] * B[5] + A[2] * B[8],
            A[3] * B[0] + A[4] * B[3] + A[5] * B[6], A[3] * B[1] + A[4] * B[4] + A[5] * B[7],
            A[3] * B[2] + A[4] * B[5] + A[5] * B[8],
            A[6] * B[0] + A[7] * B[3] + A[8] * B[6], A[6] * B[1] + A[7] * B[4] + A[8] * B[7],
            A[6] * B[2] + A[7] * B[5] + A[8] * B[8])


@jit(inline="always")
def _stage(x, v, R0, th, w, mass, J, f_body, tau_body, env_kind, gravity, orbit_rate):
    """Rates (ẋ, v̇, θ̇, ω̇) of eqs. (1)–(3) at a stage, each a 3-tuple."""
    R = _mul(R0, _expm(th[0], th[1], th[2]))
    fx = R[0] * f_body[0] + R[1] * f_body[1] + R[2] * f_body[2]
    fy = R[3] * f_body[0] + R[4] * f_body[1] + R[5] * f_body[2]
    fz = R[6] * f_body[0] + R[7] * f_body[1] + R[8] * f_body[2]
    if env_kind == ENV_GRAVITY:
        fx += mass * gravity[0]
        fy += mass * gravity[1]
        fz += mass * gravity[2]
    elif env_kind == ENV_ORBIT:
        oc = orbit_rate
        fx += mass * (2.0 * oc * v[2])
        fy += mass * (-oc * oc * x[1])
        fz += mass * (-2.0 * oc * v[0] + 3.0 * oc * oc * x[2])
    a = (fx / mass, fy / mass, fz / mass)
    # eq. (2): J ω̇ = J ω × ω + τ
    j0 = J[0] * w[0]
    j1 = J[1] * w[1]
    j2 = J[2] * w[2]
    wd = ((j1 * w[2] - j2 * w[1] + tau_body[0]) / J[0],
          (j2 * w[0] - j0 * w[2] + tau_body[1]) / J[1],
          (j0 * w[1] - j1 * w[0] + tau_body[2]) / J[2])
    # θ̇ = dexp⁻¹_{−θ}(ω) = ω + ½ θ × ω + g θ × (θ × ω)
    t2 = th[0] * th[0] + th[1] * th[1] + th[2] * th[2]
    if t2 < 1e-8:
        g = 1.0 / 12.0 + t2 / 720.0
    else:
        t = math.sqrt(t2)
        g = (1.0 - 0.5 * t / math.tan(0.5 * t)) / t2
    c0 = th[1] * w[2] - th[2] * w[1]
    c1 = th[2] * w[0] - th[0] * w[2]
    c2 = th[0] * w[1] - th[1] * w[0]
    cc0 = th[1] * c2 - th[2] * c1
    cc1 = th[2] * c0 - th[0] * c2
    cc2 = th[0] * c1 - th[1] * c0
    thd = (w[0] + 0.5 * c0 + g * cc0, w[1] + 0.5 * c1 + g * cc1, w[2] + 0.5 * c2 + g * cc2)
    return v, a, thd, wd


@jit(inline="always")
def _axpy(y, h, k):
    return (y[0] + h * k[0], y[1] + h * k[1], y[2] + h * k[2])


@hot
def rkmk4_step(x, v, R, w, h, mass, J, f_body, tau_body, env_kind, gravity, orbit_rate):
    """Advance the state by h seconds in place.

    x, v (3,) world position (m) and velocity (m/s); R (3, 3) attitude; w (3,) body rate
    (rad/s); f_body (3,) control force in the body frame (N); tau_body (3,) control torque
    (N m); env_kind, gravity, orbit_rate: see :func:`gyroavoid.dynamics.external_force`.
    """
    x0 = (x[0], x[1], x[2])
    v0 = (v[0], v[1], v[2])
    w0 = (w[0], w[1], w[2])
    R0 = (R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2], R[2, 0], R[2, 1], R[2, 2])
    z = (0.0, 0.0, 0.0)
    hh = 0.5 * h
    k1x, k1v, k1t, k1w = _stage(x0, v0, R0, z, w0, mass, J, f_body, tau_body, env_kind, gravity, orbit_rate)
    k2x, k2v, k2t, k2w = _stage(_axpy(x0, hh, k1x), _axpy(v0, hh, k1v), R0, _axpy(z, hh, k1t), _axpy(w0, hh, k1w),
                                mass, J, f_body, tau_body, env_kind, gravity, orbit_rate)
    k3x, k3v, k3t, k3w = _stage(_axpy(x0, hh, k2x), _axpy(v0, hh, k2v), R0, _axpy(z, hh, k2t), _axpy(w0, hh, k2w),
                                mass, J, f_body, tau_body, env_kind, gravity, orbit_rate)
    k4x, k4v, k4t, k4w = _stage(_axpy(x0, h, k3x), _axpy(v0, h, k3v), R0, _axpy(z, h, k3t), _axpy(w0, h, k3w),
                                mass, J, f_body, tau_body, env_kind, gravity, orbit_rate)
    s = h / 6.0
    for i in range(3):
        x[i] = x0[i] + s * (k1x[i] + 2.0 * k2x[i] + 2.0 * k3x[i] + k4x[i])
        v[i] = v0[i] + s * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i])
        w[i] = w0[i] + s * (k1w[i] + 2.0 * k2w[i] + 2.0 * k3w[i] + k4w[i])
    th0 = s * (k1t[0] + 2.0 * k2t[0] + 2.0 * k3t[0] + k4t[0])
    th1 = s * (k1t[1] + 2.0 * k2t[1] + 2.0 * k3t[1] + k4t[1])
    th2 = s * (k1t[2] + 2.0 * k2t[2] + 2.0 * k3t[2] + k4t[2])
    Rn = _mul(R0, _expm(th0, th1, th2))
    for i in range(3):
        for j in range(3):
            R[i, j] = Rn[3 * i + j]
