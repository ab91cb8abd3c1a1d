"""Vehicle parameter sets: the §VI-A satellite and the §VI-B quadrotor."""
from .satellite import SatelliteParams, satellite_allocation_matrix
from .quadrotor import QuadrotorParams
from .multirotors import PRESETS, from_rotorpy, preset, ring_layout, x_layout

MODELS = {"satellite": SatelliteParams, "quadrotor": QuadrotorParams}

__all__ = ["SatelliteParams", "QuadrotorParams", "satellite_allocation_matrix", "MODELS", "PRESETS", "preset",
           "from_rotorpy", "ring_layout", "x_layout"]
