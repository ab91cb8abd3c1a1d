"""Geometry: SO(3) tools, convex shapes with poses, and proximity queries (eq. 5)."""
from .proximity import Proximity, ProximityResult, proximity
from .shapes import Box, Capsule, ConvexHull, Cylinder, Ellipsoid, HalfSpace, Pose, Shape, Sphere, hexagonal_prism
from .so3 import expm_so3, hat, logm_so3, matrix_to_quat, quat_to_matrix, rotation_angle_deg, vee

__all__ = [
    "hat", "vee", "expm_so3", "logm_so3", "quat_to_matrix", "matrix_to_quat", "rotation_angle_deg",
    "Shape", "Sphere", "Box", "Cylinder", "Capsule", "Ellipsoid", "ConvexHull", "HalfSpace", "Pose", "hexagonal_prism",
    "ProximityResult", "proximity", "Proximity",
]
