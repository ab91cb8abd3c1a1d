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

__all__ = ["MAX_ACTUATORS", "AllocationError", "allocation_pseudo_inverse", "allocate_pinv"]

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


@jit
def allocate_pinv(B_pinv, n_act, tau_body, f_body, u):
    """u = B⁺ [τ; f_body] (eq. 13) into ``u`` (first n_act entries)."""
    for i in range(n_act):
        s = 0.0
        for j in range(3):
            s += B_pinv[i, j] * tau_body[j] + B_pinv[i, 3 + j] * f_body[j]
        u[i] = s
