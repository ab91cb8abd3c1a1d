"""Vehicle parameter sets: the §VI-A satellite and the §VI-B quadrotor."""
from .multirotors import PRESETS, from_rotorpy, preset, ring_layout, x_layout
from .quadrotor import QuadrotorParams
from .satellite import SatelliteParams, satellite_allocation_matrix

MODELS = {"satellite": SatelliteParams, "quadrotor": QuadrotorParams}

__all__ = ["SatelliteParams", "QuadrotorParams", "satellite_allocation_matrix", "MODELS", "PRESETS", "preset",
           "from_rotorpy", "ring_layout", "x_layout"]
