"""Configuration: controller specs and scenario files (TOML), their validation, and the
plant-model registry."""

from .files import builtin_names, builtin_toml, read_toml
from .plants import PLANT_MODELS, PlantSpec
from .scenario import CASES, Scenario, Simulation, load_scenario, load_spec, parse_scenario
from .spec import ControllerSpec, ReferenceInput

__all__ = [
    "CASES",
    "PLANT_MODELS",
    "ControllerSpec",
    "PlantSpec",
    "ReferenceInput",
    "Scenario",
    "Simulation",
    "builtin_names",
    "builtin_toml",
    "load_scenario",
    "load_spec",
    "parse_scenario",
    "read_toml",
]
