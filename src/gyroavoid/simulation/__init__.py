"""Simulation: scenario data, the compiled closed loop, metrics and results."""
from .spec import Environment, Goal, ObstacleSpec, Scenario, VehicleSpec
from .result import SimulationResult
from .simulator import simulate

__all__ = ["Environment", "Goal", "ObstacleSpec", "Scenario", "VehicleSpec", "SimulationResult", "simulate"]
from .spec import Reference
from .standalone import AvoidanceController, ControlOutput

__all__ += ["Reference", "AvoidanceController", "ControlOutput"]
from .batch import BatchResult, simulate_batch

__all__ += ["BatchResult", "simulate_batch"]
