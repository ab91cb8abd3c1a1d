"""The rigid body of eqs. (1)–(3): Ṙ = R ω̂, J ω̇ = J ω × ω + τ_ext + τ, m ẍ = f_ext + f."""
from __future__ import annotations

import numpy as np

from .._jit import jit
from ..geometry.so3 import cross3, matvec3

__all__ = ["rigid_body_rates", "kinetic_energy", "angular_momentum_world"]


@jit
def rigid_body_rates(mass, J, w, f_world, tau_body):
    """Accelerations of eqs. (2)–(3).

    mass (kg); J (3,) principal inertias (kg m²); w (3,) body angular velocity (rad/s);
    f_world (3,) total force, world frame (N); tau_body (3,) total torque, body frame (N m).
    Returns (a (3,) m/s², w_dot (3,) rad/s²).
    """
    a = np.empty(3)
    for i in range(3):
        a[i] = f_world[i] / mass
    Jw = np.empty(3)
    for i in range(3):
        Jw[i] = J[i] * w[i]
    g = cross3(Jw, w)  # eq. (2): J ω × ω
    wd = np.empty(3)
    for i in range(3):
        wd[i] = (g[i] + tau_body[i]) / J[i]
    return a, wd


@jit
def kinetic_energy(mass, J, v, w):
    """Translational plus rotational kinetic energy, J."""
    return 0.5 * mass * (v[0] ** 2 + v[1] ** 2 + v[2] ** 2) + 0.5 * (
        J[0] * w[0] ** 2 + J[1] * w[1] ** 2 + J[2] * w[2] ** 2)


@jit
def angular_momentum_world(J, R, w):
    """Spatial angular momentum R J ω (3,), kg m²/s: conserved when torque-free."""
    Jw = np.empty(3)
    for i in range(3):
        Jw[i] = J[i] * w[i]
    return matvec3(R, Jw)
