"""Allocation-free 3-vector algebra for the compiled hot path.

Vectors are 3-tuples of floats (numba keeps them in registers); any of these also accepts a
numpy (3,) array as input. A numpy operation on a 3-vector allocates on the heap, which costs
more than the arithmetic itself, so per-step laws are written with these instead; they read
the same: ``sub(x, xd)``, ``cross(w, e)``, ``matvec(R, e)``.
"""
from __future__ import annotations

import math

import numpy as np

from .._jit import jit

__all__ = ["t3", "add", "sub", "scale", "axpy", "lin2", "mul", "dot", "cross", "norm", "matvec", "matTvec",
           "as_array", "ZERO3"]

ZERO3 = (0.0, 0.0, 0.0)


@jit(inline="always")
def t3(a):
    """A 3-tuple from an array or tuple."""
    return (a[0], a[1], a[2])


@jit(inline="always")
def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@jit(inline="always")
def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@jit(inline="always")
def scale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


@jit(inline="always")
def axpy(a, s, b):
    """a + s b."""
    return (a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2])


@jit(inline="always")
def lin2(sa, a, sb, b):
    """sa a + sb b."""
    return (sa * a[0] + sb * b[0], sa * a[1] + sb * b[1], sa * a[2] + sb * b[2])


@jit(inline="always")
def mul(a, b):
    """Element-wise product (diagonal matrix times vector)."""
    return (a[0] * b[0], a[1] * b[1], a[2] * b[2])


@jit(inline="always")
def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@jit(inline="always")
def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@jit(inline="always")
def norm(a):
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@jit(inline="always")
def matvec(M, v):
    """M v for a (3, 3) array M."""
    return (M[0, 0] * v[0] + M[0, 1] * v[1] + M[0, 2] * v[2],
            M[1, 0] * v[0] + M[1, 1] * v[1] + M[1, 2] * v[2],
            M[2, 0] * v[0] + M[2, 1] * v[1] + M[2, 2] * v[2])


@jit(inline="always")
def matTvec(M, v):
    """Mᵀ v for a (3, 3) array M."""
    return (M[0, 0] * v[0] + M[1, 0] * v[1] + M[2, 0] * v[2],
            M[0, 1] * v[0] + M[1, 1] * v[1] + M[2, 1] * v[2],
            M[0, 2] * v[0] + M[1, 2] * v[1] + M[2, 2] * v[2])


@jit(inline="always")
def as_array(a):
    """A new (3,) numpy array from a tuple (for results returned to callers)."""
    out = np.empty(3)
    out[0] = a[0]
    out[1] = a[1]
    out[2] = a[2]
    return out
