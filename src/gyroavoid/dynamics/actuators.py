"""Actuator models: thruster allocation (eq. 13) for fully actuated bodies.

A fully actuated vehicle produces the body wrench [τ; f_body] = B u with a constant
6 × c matrix B of rank 6 (§IV). The paper writes the least-squares inverse as
(BᵀB)⁻¹Bᵀ; for a wide B (c > 6) BᵀB is singular, so the inverse meant is the
Moore–Penrose pseudo-inverse B⁺ = Bᵀ(BBᵀ)⁻¹, which gives the minimum-norm u with B u
equal to the commanded wrench exactly.
"""
from __future__ import annotations

import numpy as np

from .._jit import jit

__all__ = ["MAX_ACTUATORS", "AllocationError", "allocation_pseudo_inverse", "allocate_pinv", "quadrotor_mix"]

MAX_ACTUATORS = 12  # largest c the compiled kernels hold


class AllocationError(ValueError):
    """The allocation matrix cannot produce every wrench."""


def allocation_pseudo_inverse(B: np.ndarray, name: str = "allocation") -> np.ndarray:
    """Validate B (6, c) and return B⁺ (c, 6). Raises AllocationError when rank(B) < 6."""
    B = np.asarray(B, dtype=float)
    if B.ndim != 2 or B.shape[0] != 6:
        raise AllocationError(f"{name}: must be a 6 x c matrix, got shape {B.shape}")
    if B.shape[1] > MAX_ACTUATORS:
        raise AllocationError(f"{name}: at most {MAX_ACTUATORS} actuators are supported, got {B.shape[1]}")
    if not np.all(np.isfinite(B)):
        raise AllocationError(f"{name}: must contain finite numbers")
    sv = np.linalg.svd(B, compute_uv=False)
    tol = max(B.shape) * np.finfo(float).eps * (sv[0] if sv.size else 0.0) * 1e3
    rank = int(np.sum(sv > tol))
    if rank < 6:
        raise AllocationError(
            f"{name}: matrix B has rank {rank}, needs rank 6 to produce every force and torque")
    return np.linalg.pinv(B)


@jit(inline="always")
def allocate_pinv(B_pinv, n_act, tau_body, f_body, u):
    """u = B⁺ [τ; f_body] (eq. 13) into ``u`` (first n_act entries); τ, f: (3,) arrays or tuples."""
    for i in range(n_act):
        u[i] = (B_pinv[i, 0] * tau_body[0] + B_pinv[i, 1] * tau_body[1] + B_pinv[i, 2] * tau_body[2]
                + B_pinv[i, 3] * f_body[0] + B_pinv[i, 4] * f_body[1] + B_pinv[i, 5] * f_body[2])


@jit
def quadrotor_mix(k_t, k_m, arm, thrust, tau, speed_min, speed_max, speeds):
    """Rotor speeds from (u, τ) through eqs. (15)–(16), clipped to [speed_min, speed_max].

    Rotors 1 and 3 sit on the body ±x axis, 2 and 4 on ±y ("+" layout of eq. 15):
    τ_x = l k_t (u₄² − u₂²), τ_y = l k_t (u₃² − u₁²), τ_z = k_m (u₁² − u₂² + u₃² − u₄²),
    u = k_t Σ uᵢ². Writes rotor speeds (rad/s) into ``speeds`` (4,) and returns
    (saturated, thrust applied (N), torque applied (3,) N m): when a squared speed would
    leave its range it is clipped and the wrench actually produced is returned.
    """
    A = thrust / k_t
    X = tau[0] / (arm * k_t)
    Y = tau[1] / (arm * k_t)
    Z = tau[2] / k_m
    s = np.empty(4)
    s[0] = 0.5 * (0.5 * (A + Z) - Y)
    s[2] = 0.5 * (0.5 * (A + Z) + Y)
    s[1] = 0.5 * (0.5 * (A - Z) - X)
    s[3] = 0.5 * (0.5 * (A - Z) + X)
    lo = speed_min * speed_min
    hi = speed_max * speed_max
    saturated = False
    for i in range(4):
        if not (s[i] >= lo):     # also catches NaN
            s[i] = lo
            saturated = True
        elif s[i] > hi:
            s[i] = hi
            saturated = True
        speeds[i] = np.sqrt(s[i])
    out_tau = np.empty(3)
    out_tau[0] = arm * k_t * (s[3] - s[1])
    out_tau[1] = arm * k_t * (s[2] - s[0])
    out_tau[2] = k_m * (s[0] - s[1] + s[2] - s[3])
    return saturated, k_t * (s[0] + s[1] + s[2] + s[3]), out_tau
