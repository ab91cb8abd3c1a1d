"""Multirotor aerodynamics as RotorPy models them (optional; off for the paper's vehicle).

S. Folk et al., RotorPy (2023), ``Multirotor.compute_body_wrench``, with the same
coefficients, body frame, still air (airspeed v_b = Rᵀẋ):

- parasitic drag at the centre of mass, D = −‖v_b‖ diag(c_Dx, c_Dy, c_Dz) v_b;
- per rotor i at r_i, local airspeed v_i = v_b + ω × r_i:
  rotor drag (H force) H_i = −ω_i diag(k_d, k_d, k_z) v_i (k_z: induced inflow along the axis),
  translational lift k_h (v_i,x² + v_i,y²) along e, flapping moment −k_flap ω_i (v_i × e);
- the rotor forces act at the hubs: moment Σ r_i × (H_i + lift_i e).

:func:`aero_wrench` adds these to a body wrench; the simulator evaluates it once per
integration substep (the speeds and state at the substep's start, held over it).
"""
from __future__ import annotations

import math

from .._jit import hot

__all__ = ["aero_wrench"]


@hot
def aero_wrench(n, rpos, c_drag, k_d, k_z, k_h, k_flap, R, v, w, speeds, f, tau):
    """Add the aerodynamic body wrench to ``f`` (3,) N and ``tau`` (3,) N m in place.

    n rotors at rpos (≥ n, 3) m (body); c_drag (3,) N/(m/s)²; k_d, k_z kg/rad (N per rad/s
    per m/s); k_h kg/m; k_flap kg m/rad; R (3, 3) body → world; v (3,) m/s world; w (3,)
    rad/s body; speeds (≥ n,) rad/s.
    """
    vb0 = R[0, 0] * v[0] + R[1, 0] * v[1] + R[2, 0] * v[2]
    vb1 = R[0, 1] * v[0] + R[1, 1] * v[1] + R[2, 1] * v[2]
    vb2 = R[0, 2] * v[0] + R[1, 2] * v[1] + R[2, 2] * v[2]
    sp = math.sqrt(vb0 * vb0 + vb1 * vb1 + vb2 * vb2)
    f[0] -= sp * c_drag[0] * vb0
    f[1] -= sp * c_drag[1] * vb1
    f[2] -= sp * c_drag[2] * vb2
    for i in range(n):
        rx = rpos[i, 0]
        ry = rpos[i, 1]
        rz = rpos[i, 2]
        lx = vb0 + w[1] * rz - w[2] * ry          # v_b + ω × r_i
        ly = vb1 + w[2] * rx - w[0] * rz
        lz = vb2 + w[0] * ry - w[1] * rx
        om = speeds[i]
        hx = -om * k_d * lx
        hy = -om * k_d * ly
        hz = -om * k_z * lz + k_h * (lx * lx + ly * ly)
        f[0] += hx
        f[1] += hy
        f[2] += hz
        tau[0] += ry * hz - rz * hy - k_flap * om * ly      # r × F, and −k_flap ω (v_i × e)
        tau[1] += rz * hx - rx * hz + k_flap * om * lx
        tau[2] += rx * hy - ry * hx
