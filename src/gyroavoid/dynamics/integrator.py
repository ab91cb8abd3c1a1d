"""A Runge–Kutta–Munthe-Kaas integrator of order 4 on SE(3) × R⁶ (eqs. 1–3).

Positions, velocities and body rates use classical RK4; the attitude is advanced in the Lie
algebra, R(t) = R₀ exp(θ̂(t)) with θ̇ = dexp⁻¹_{-θ}(ω), so every stage and the result stay on
SO(3) to round-off without any re-orthonormalisation. The control wrench is held constant
over the step (zero-order hold) in the body frame, as thrusters and rotors apply it.
"""
from __future__ import annotations

import numpy as np

from .._jit import jit
from ..geometry.so3 import dexpinv_so3, expm_so3, matvec3
from .external import external_force
from .rigid_body import rigid_body_rates

__all__ = ["rkmk4_step"]


@jit
def _stage(x, v, R0, th, w, mass, J, f_body, tau_body, env_kind, gravity, orbit_rate):
    R = R0 @ expm_so3(th)
    f = matvec3(R, f_body) + external_force(env_kind, gravity, orbit_rate, mass, x, v)
    a, wd = rigid_body_rates(mass, J, w, f, tau_body)
    thd = dexpinv_so3(-th, w)
    return v.copy(), a, thd, wd


@jit
def rkmk4_step(x, v, R, w, h, mass, J, f_body, tau_body, env_kind, gravity, orbit_rate):
    """Advance the state by h seconds in place.

    x, v (3,) world position (m) and velocity (m/s); R (3, 3) attitude; w (3,) body rate
    (rad/s); f_body (3,) control force in the body frame (N); tau_body (3,) control torque
    (N m); env_kind, gravity, orbit_rate: see :func:`gyroavoid.dynamics.external_force`.
    """
    z = np.zeros(3)
    k1x, k1v, k1t, k1w = _stage(x, v, R, z, w, mass, J, f_body, tau_body, env_kind, gravity, orbit_rate)
    hh = 0.5 * h
    k2x, k2v, k2t, k2w = _stage(x + hh * k1x, v + hh * k1v, R, hh * k1t, w + hh * k1w,
                                mass, J, f_body, tau_body, env_kind, gravity, orbit_rate)
    k3x, k3v, k3t, k3w = _stage(x + hh * k2x, v + hh * k2v, R, hh * k2t, w + hh * k2w,
                                mass, J, f_body, tau_body, env_kind, gravity, orbit_rate)
    k4x, k4v, k4t, k4w = _stage(x + h * k3x, v + h * k3v, R, h * k3t, w + h * k3w,
                                mass, J, f_body, tau_body, env_kind, gravity, orbit_rate)
    s = h / 6.0
    th = s * (k1t + 2.0 * k2t + 2.0 * k3t + k4t)
    for i in range(3):
        x[i] += s * (k1x[i] + 2.0 * k2x[i] + 2.0 * k3x[i] + k4x[i])
        v[i] += s * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i])
        w[i] += s * (k1w[i] + 2.0 * k2w[i] + 2.0 * k3w[i] + k4w[i])
    R[:, :] = R @ expm_so3(th)
