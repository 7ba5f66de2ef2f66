"""Scenarios: frozen dataclasses, TOML load and dump, validation (SPEC sections 1 and 6).

model: the dataclasses and their derived values; reader: the strict TOML reader and
writer, shared with the sweep loader; checks: the bounds of SPEC section 6 and the
warnings; load: scenarios from data, text, files and built-in names.
"""

from .checks import MAX_AGENTS, MAX_BYTES, MAX_CELLS, MAX_MARGIN_CELLS, MAX_STEPS
from .load import builtin_names, load_scenario, loads_scenario, scenario_from_dict, with_overrides
from .model import (
    DEADLOCK_MODES,
    MEMORY_MODES,
    OBSTACLE_KINDS,
    OPTIONAL_TABLES,
    REPLAN_POLICIES,
    Agents,
    Formation,
    Obstacle,
    Scenario,
    Sensing,
    Sim,
    Target,
    Vec2,
    Vehicle,
    Wind,
    World,
)
from .planning import Planning
from .reader import dump_toml, packaged_names, read_toml_source

__all__ = [
    "DEADLOCK_MODES",
    "MAX_AGENTS",
    "MAX_BYTES",
    "MAX_CELLS",
    "MAX_MARGIN_CELLS",
    "MAX_STEPS",
    "MEMORY_MODES",
    "OBSTACLE_KINDS",
    "OPTIONAL_TABLES",
    "REPLAN_POLICIES",
    "Agents",
    "Formation",
    "Obstacle",
    "Planning",
    "Scenario",
    "Sensing",
    "Sim",
    "Target",
    "Vec2",
    "Vehicle",
    "Wind",
    "World",
    "builtin_names",
    "dump_toml",
    "load_scenario",
    "loads_scenario",
    "packaged_names",
    "read_toml_source",
    "scenario_from_dict",
    "with_overrides",
]
