"""Simulation: scenario data, the compiled closed loop, metrics and results."""
from .batch import BatchResult, simulate_batch
from .result import SimulationResult
from .simulator import simulate
from .spec import Environment, Goal, ObstacleSpec, Reference, Scenario, VehicleSpec
from .standalone import AvoidanceController, ControlOutput

__all__ = ["Environment", "Goal", "ObstacleSpec", "Scenario", "VehicleSpec", "SimulationResult", "simulate",
           "Reference", "AvoidanceController", "ControlOutput", "BatchResult", "simulate_batch"]
