"""Geometry: SO(3) tools, convex shapes with poses, the registry of shape types, and proximity
queries (eq. 5)."""
from .proximity import Proximity, ProximityResult, proximity
from .shape_registry import ShapeType, register_shape, shape_from_dict, shape_to_dict, shape_type, shape_types, unregister_shape
from .shapes import SHAPE_COAL, Box, Capsule, ConvexHull, Cylinder, Ellipsoid, HalfSpace, Pose, Shape, Sphere, hexagonal_prism
from .so3 import expm_so3, hat, logm_so3, matrix_to_quat, quat_to_matrix, rotation_angle_deg, vee
from .surface import Mesh

__all__ = [
    "hat", "vee", "expm_so3", "logm_so3", "quat_to_matrix", "matrix_to_quat", "rotation_angle_deg",
    "Shape", "Sphere", "Box", "Cylinder", "Capsule", "Ellipsoid", "ConvexHull", "HalfSpace", "Pose", "hexagonal_prism",
    "ProximityResult", "proximity", "Proximity", "SHAPE_COAL", "Mesh",
    "ShapeType", "register_shape", "unregister_shape", "shape_type", "shape_types", "shape_to_dict", "shape_from_dict",
]
