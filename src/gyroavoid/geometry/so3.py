"""SO(3) tools: the hat map of eq. (4), its inverse (vee), exponential, logarithm, dexp^-1.

The kernels (``hat``, ``vee``, ``expm_so3``, ``logm_so3``, ``dexpinv_so3`` and the scalar
helpers) are numba-compiled and callable from Python with numpy arrays. Quaternion
conversions are not on the hot path and use :mod:`scipy.spatial.transform`; gyroavoid's
quaternions are scalar-first ``(w, x, y, z)``.
"""
from __future__ import annotations

import math

import numpy as np

from .._jit import jit

__all__ = [
    "hat", "vee", "expm_so3", "logm_so3", "dexpinv_so3", "quat_to_matrix", "matrix_to_quat",
    "rotation_angle_deg", "cross3", "dot3", "norm3", "matvec3", "matTvec3",
]


@jit
def cross3(a, b):
    """a × b for 3-vectors; returns a new (3,) array."""
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@jit
def dot3(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@jit
def norm3(a):
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@jit
def matvec3(M, v):
    """M v for a 3x3 matrix."""
    out = np.empty(3)
    for i in range(3):
        out[i] = M[i, 0] * v[0] + M[i, 1] * v[1] + M[i, 2] * v[2]
    return out


@jit
def matTvec3(M, v):
    """Mᵀ v for a 3x3 matrix."""
    out = np.empty(3)
    for i in range(3):
        out[i] = M[0, i] * v[0] + M[1, i] * v[1] + M[2, i] * v[2]
    return out


@jit
def hat(w):
    """Eq. (4): the skew matrix ŵ with ŵ v = w × v. w: (3,) → (3, 3)."""
    W = np.zeros((3, 3))
    W[0, 1] = -w[2]
    W[0, 2] = w[1]
    W[1, 0] = w[2]
    W[1, 2] = -w[0]
    W[2, 0] = -w[1]
    W[2, 1] = w[0]
    return W


@jit
def vee(W):
    """Inverse of :func:`hat` (the paper's ˇ operator) for a skew 3x3 matrix → (3,)."""
    out = np.empty(3)
    out[0] = W[2, 1]
    out[1] = W[0, 2]
    out[2] = W[1, 0]
    return out


@jit
def expm_so3(theta):
    """Rodrigues' formula: exp(θ̂) for a rotation vector θ (3,) in rad → (3, 3) rotation.

    Uses the Taylor series below 1e-4 rad so that it is exact to round-off near zero.
    """
    t2 = theta[0] * theta[0] + theta[1] * theta[1] + theta[2] * theta[2]
    t = math.sqrt(t2)
    if t < 1e-4:
        a = 1.0 - t2 / 6.0 + t2 * t2 / 120.0
        b = 0.5 - t2 / 24.0 + t2 * t2 / 720.0
    else:
        a = math.sin(t) / t
        b = (1.0 - math.cos(t)) / t2
    K = hat(theta)
    R = np.eye(3) + a * K + b * (K @ K)
    return R


@jit
def logm_so3(R):
    """Rotation vector θ (3,) with exp(θ̂) = R, |θ| ≤ π; robust near 0 and near π.

    The angle is atan2(sin, cos) from the skew part and the trace (well conditioned
    everywhere, unlike acos near π); the axis comes from the skew part below π/2 and from
    the symmetric part above it, where the skew part (2 sin θ a) loses relative accuracy.
    """
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    w = np.empty(3)
    w[0] = R[2, 1] - R[1, 2]
    w[1] = R[0, 2] - R[2, 0]
    w[2] = R[1, 0] - R[0, 1]
    s = 0.5 * math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])  # sin θ
    angle = math.atan2(s, c)
    if angle < 1e-6:
        # θ / (2 sin θ) = 1/2 + θ²/12 + O(θ⁴)
        return (0.5 + angle * angle / 12.0) * w
    if angle < 0.5 * math.pi:
        return (0.5 * angle / s) * w
    # Symmetric part: (R + Rᵀ)/2 = cos θ I + (1 − cos θ) a aᵀ, with 1 − cos θ ≥ 1 here.
    k = 0
    if R[1, 1] > R[k, k]:
        k = 1
    if R[2, 2] > R[k, k]:
        k = 2
    axis = np.empty(3)
    for i in range(3):
        axis[i] = 0.5 * (R[i, k] + R[k, i])
    axis[k] -= c
    # column k of (1 − cos θ) a aᵀ is (1 − cos θ) a_k a, with a_k² ≥ 1/3 for the largest diagonal
    if axis[0] * w[0] + axis[1] * w[1] + axis[2] * w[2] < 0.0:
        axis = -axis
    m = math.sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2])
    return (angle / m) * axis


@jit
def dexpinv_so3(theta, w):
    """dexp⁻¹_θ(w) on so(3) (right-trivialised inverse differential of exp), (3,), (3,) → (3,).

    Used by the Munthe-Kaas integrator: for R = R₀ exp(θ̂) and Ṙ = R ŵ, θ̇ = dexp⁻¹_{-θ}(w).
    """
    t2 = theta[0] ** 2 + theta[1] ** 2 + theta[2] ** 2
    if t2 < 1e-8:
        g = 1.0 / 12.0 + t2 / 720.0
    else:
        t = math.sqrt(t2)
        g = (1.0 - 0.5 * t / math.tan(0.5 * t)) / t2
    tw = cross3(theta, w)
    ttw = cross3(theta, tw)
    return w - 0.5 * tw + g * ttw


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Unit quaternion(s) (w, x, y, z), shape (..., 4), → rotation matrices (..., 3, 3).

    The quaternion is normalised first; a zero quaternion raises ``ValueError``.
    """
    q = np.asarray(q, dtype=float)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(n < 1e-12) or not np.all(np.isfinite(q)):
        raise ValueError("quaternion must be finite and non-zero")
    q = q / n
    xyzw = np.concatenate([q[..., 1:], q[..., :1]], axis=-1)
    from scipy.spatial.transform import Rotation  # imported when used: 0.2 s at start-up otherwise
    return Rotation.from_quat(xyzw.reshape(-1, 4)).as_matrix().reshape(q.shape[:-1] + (3, 3))


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) → unit quaternions (w, x, y, z), (..., 4), with w ≥ 0."""
    R = np.asarray(R, dtype=float)
    from scipy.spatial.transform import Rotation
    xyzw = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat()
    q = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=-1)
    q *= np.where(q[:, :1] < 0.0, -1.0, 1.0)
    return q.reshape(R.shape[:-2] + (4,))


def rotation_angle_deg(R_a: np.ndarray, R_b: np.ndarray) -> np.ndarray:
    """Geodesic angle between rotations, degrees: |log(R_aᵀ R_b)|; shapes (..., 3, 3) → (...)."""
    R_a = np.asarray(R_a, dtype=float)
    R_b = np.asarray(R_b, dtype=float)
    M = np.einsum("...ji,...jk->...ik", R_a, R_b)  # R_aᵀ R_b
    cos = 0.5 * (np.einsum("...ii->...", M) - 1.0)
    skew = np.stack([M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0],
                     M[..., 1, 0] - M[..., 0, 1]], axis=-1)
    sin = 0.5 * np.linalg.norm(skew, axis=-1)
    # atan2 keeps full precision near 0 and π, where arccos of the trace loses half the digits
    return np.degrees(np.arctan2(sin, cos))
