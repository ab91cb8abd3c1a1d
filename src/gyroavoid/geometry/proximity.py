"""prox(A, B) of eq. (5) through coal, the maintained successor of FCL/PQP.

``proximity(shape_a, pose_a, shape_b, pose_b)`` answers one query; :class:`Proximity`
keeps the coal objects of one pair alive for repeated queries in a loop (about 1 µs each).
Results follow coal: signed distance (negative in penetration), nearest points, and the
unit normal from A (the vehicle) towards B (the obstacle) — the ``n`` of eq. (8).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .shapes import Pose, Shape

__all__ = ["ProximityResult", "proximity", "Proximity"]


@dataclass(frozen=True, eq=False)
class ProximityResult:
    """Outcome of one query. Lengths in m; arrays are (3,) world-frame."""

    distance: float          # signed distance; < 0 in penetration
    normal: np.ndarray       # unit vector from A towards B
    point_a: np.ndarray      # nearest point on A
    point_b: np.ndarray      # nearest point on B


def _transform(pose: Pose):
    import coal
    return coal.Transform3s(np.ascontiguousarray(pose.rotation), np.ascontiguousarray(pose.position))


class Proximity:
    """Repeated signed-distance queries between two fixed shapes (coal ``ComputeDistance``)."""

    def __init__(self, shape_a: Shape, shape_b: Shape):
        import coal
        self._coal = coal
        self.shape_a = shape_a
        self.shape_b = shape_b
        self._ga = shape_a.to_coal()
        self._gb = shape_b.to_coal()
        self._cd = coal.ComputeDistance(self._ga, self._gb)
        self._req = coal.DistanceRequest()
        self._req.enable_signed_distance = True
        # nearest points are always computed by coal ≥ 3 (enable_nearest_points is deprecated)
        self._res = coal.DistanceResult()
        self._ta = coal.Transform3s()
        self._tb = coal.Transform3s()

    def query_arrays(self, R_a: np.ndarray, x_a: np.ndarray, R_b: np.ndarray, x_b: np.ndarray):
        """Raw query: returns (distance, normal (3,), point_a (3,), point_b (3,))."""
        self._ta.setRotation(R_a)
        self._ta.setTranslation(x_a)
        self._tb.setRotation(R_b)
        self._tb.setTranslation(x_b)
        self._res.clear()
        d = self._cd(self._ta, self._tb, self._req, self._res)
        normal = np.array(self._res.normal, dtype=float)
        nn = float(np.linalg.norm(normal))
        if not np.isfinite(nn) or nn < 1e-12:
            # Coincident centres of two smooth shapes: any direction is a separating one.
            normal = np.array([1.0, 0.0, 0.0])
        else:
            normal = normal / nn
        return float(d), normal, np.array(self._res.getNearestPoint1()), np.array(self._res.getNearestPoint2())

    def query(self, pose_a: Pose, pose_b: Pose) -> ProximityResult:
        d, n, pa, pb = self.query_arrays(pose_a.rotation, pose_a.position, pose_b.rotation, pose_b.position)
        return ProximityResult(d, n, pa, pb)


def proximity(shape_a: Shape, pose_a: Pose, shape_b: Shape, pose_b: Pose) -> ProximityResult:
    """One signed-distance query between two posed convex shapes through coal."""
    return Proximity(shape_a, shape_b).query(pose_a, pose_b)
