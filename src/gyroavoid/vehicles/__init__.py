"""Vehicle parameter sets: the §VI-A satellite and the §VI-B quadrotor, each a vehicle model of
:mod:`gyroavoid.vehicles.model` (ThrusterModel, RotorModel), registered in :data:`MODELS`."""
from typing import TYPE_CHECKING

from .model import RotorModel, ThrusterModel, VehicleModel, VehicleParams
from .multirotors import PRESETS, from_rotorpy, preset, ring_layout, x_layout
from .quadrotor import QuadrotorParams
from .satellite import SatelliteParams, satellite_allocation_matrix

#: model name (a scenario's ``model``) → parameter-set class; the one registry of vehicle models
MODELS: dict[str, type[SatelliteParams] | type[QuadrotorParams]] = {"satellite": SatelliteParams,
                                                                    "quadrotor": QuadrotorParams}

__all__ = ["SatelliteParams", "QuadrotorParams", "satellite_allocation_matrix", "MODELS", "PRESETS", "preset",
           "from_rotorpy", "ring_layout", "x_layout", "VehicleModel", "ThrusterModel", "RotorModel", "VehicleParams"]

if TYPE_CHECKING:   # each model satisfies its protocol (mypy checks these two lines; ``mypy`` in tests/test_lint.py)
    _satellite_is_a_thruster_model: ThrusterModel = SatelliteParams()
    _quadrotor_is_a_rotor_model: RotorModel = QuadrotorParams()
