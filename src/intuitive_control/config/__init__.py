"""Configuration: scenario files (TOML), their validation, and the plant-model registry."""

from .files import builtin_names, builtin_toml, read_toml
from .plants import PLANT_MODELS, PlantSpec
from .scenario import CASES, Scenario, load_scenario, parse_scenario

__all__ = [
    "CASES",
    "PLANT_MODELS",
    "PlantSpec",
    "Scenario",
    "builtin_names",
    "builtin_toml",
    "load_scenario",
    "parse_scenario",
    "read_toml",
]
