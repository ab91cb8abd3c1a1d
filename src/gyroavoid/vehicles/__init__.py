"""Vehicle parameter sets: the §VI-A satellite and (later) the §VI-B quadrotor."""
from .satellite import SatelliteParams, satellite_allocation_matrix

MODELS = {"satellite": SatelliteParams}

__all__ = ["SatelliteParams", "satellite_allocation_matrix", "MODELS"]
