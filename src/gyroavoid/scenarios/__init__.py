"""Scenario files: TOML loading with strict validation, and the built-in scenarios.

>>> from gyroavoid.scenarios import load_scenario, list_builtin
>>> scenario = load_scenario("paper-satellite")       # or a path to a .toml file
"""
from ..errors import ScenarioError
from .loader import SHAPE_TYPES, check_initial_clearance, load_scenario_file, loads_scenario, scenario_from_dict
from .registry import builtin_files, builtin_names, list_builtin, load_builtin, load_scenario

__all__ = [
    "ScenarioError", "SHAPE_TYPES", "check_initial_clearance", "load_scenario_file", "loads_scenario",
    "scenario_from_dict", "builtin_files", "builtin_names", "list_builtin", "load_builtin", "load_scenario",
]
