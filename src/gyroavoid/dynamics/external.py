"""External forces f_ext(s) of eq. (3): none, constant gravity, and the paper's orbital model.

The orbital model (§VI-A) is the Hill–Clohessy–Wiltshire approximation written as in the
paper, with x along-track, y cross-track and z radial:

    f_ext = m (2 ω_c ż,  −ω_c² y,  −2 ω_c ẋ + 3 ω_c² z).

External torques are zero in every model (τ_ext = 0 in eq. 2).
"""
from __future__ import annotations

import numpy as np

from .._jit import jit

__all__ = ["ENV_NONE", "ENV_GRAVITY", "ENV_ORBIT", "external_force", "external_force_rate", "cw_closed_form"]

ENV_NONE = 0
ENV_GRAVITY = 1
ENV_ORBIT = 2


@jit(inline="always")
def external_force(env_kind, gravity, orbit_rate, mass, x, v):
    """f_ext in N, world frame, as a 3-tuple.

    env_kind: ENV_*; gravity (3,) in m/s²; orbit_rate ω_c in rad/s; mass in kg;
    x, v (3,) position (m) and velocity (m/s).
    """
    if env_kind == ENV_GRAVITY:
        return (mass * gravity[0], mass * gravity[1], mass * gravity[2])
    if env_kind == ENV_ORBIT:
        w = orbit_rate
        return (mass * (2.0 * w * v[2]), mass * (-w * w * x[1]), mass * (-2.0 * w * v[0] + 3.0 * w * w * x[2]))
    return (0.0, 0.0, 0.0)


@jit(inline="always")
def external_force_rate(env_kind, orbit_rate, mass, v, a):
    """d f_ext / dt along the motion, N/s, as a 3-tuple, given velocity v and acceleration a (3,)."""
    if env_kind == ENV_ORBIT:
        w = orbit_rate
        return (mass * (2.0 * w * a[2]), mass * (-w * w * v[1]), mass * (-2.0 * w * a[0] + 3.0 * w * w * v[2]))
    return (0.0, 0.0, 0.0)


def cw_closed_form(orbit_rate: float, x0: np.ndarray, v0: np.ndarray, t: np.ndarray):
    """Closed-form unforced solution of the paper's HCW equations (same axes as above).

    x0, v0: (3,) initial position (m) and velocity (m/s); t: (T,) times, s.
    Returns positions (T, 3) and velocities (T, 3).
    """
    w = float(orbit_rate)
    t = np.asarray(t, float)
    s, c = np.sin(w * t), np.cos(w * t)
    X0, Y0, Z0 = x0
    U0, V0, W0 = v0
    x = X0 + (6 * w * Z0 - 3 * U0) * t + (4 * U0 / w - 6 * Z0) * s + (2 * W0 / w) * (1 - c)
    y = Y0 * c + (V0 / w) * s
    z = 4 * Z0 - 2 * U0 / w + (2 * U0 / w - 3 * Z0) * c + (W0 / w) * s
    u = (6 * w * Z0 - 3 * U0) + (4 * U0 - 6 * w * Z0) * c + 2 * W0 * s
    vy = -Y0 * w * s + V0 * c
    vz = -(2 * U0 - 3 * w * Z0) * s + W0 * c
    return np.stack([x, y, z], axis=1), np.stack([u, vy, vz], axis=1)
