"""Vehicle parameter sets: the §VI-A satellite and the §VI-B quadrotor."""
from .satellite import SatelliteParams, satellite_allocation_matrix
from .quadrotor import QuadrotorParams

MODELS = {"satellite": SatelliteParams, "quadrotor": QuadrotorParams}

__all__ = ["SatelliteParams", "QuadrotorParams", "satellite_allocation_matrix", "MODELS"]
