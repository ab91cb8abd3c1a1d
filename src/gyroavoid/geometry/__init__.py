"""Geometry: SO(3) tools, convex shapes with poses, and proximity queries (eq. 5)."""
from .so3 import hat, vee, expm_so3, logm_so3, quat_to_matrix, matrix_to_quat, rotation_angle_deg
from .shapes import Shape, Sphere, Box, Cylinder, Capsule, Ellipsoid, ConvexHull, HalfSpace, Pose, hexagonal_prism
from .proximity import ProximityResult, proximity, Proximity

__all__ = [
    "hat", "vee", "expm_so3", "logm_so3", "quat_to_matrix", "matrix_to_quat", "rotation_angle_deg",
    "Shape", "Sphere", "Box", "Cylinder", "Capsule", "Ellipsoid", "ConvexHull", "HalfSpace", "Pose", "hexagonal_prism",
    "ProximityResult", "proximity", "Proximity",
]
