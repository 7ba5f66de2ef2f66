"""Loading scenarios: from parsed TOML data, text, a file or a built-in name; overrides."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

from ..errors import ScenarioError
from . import geo_obstacles
from .checks import MAX_CELLS, _check_bounds, _warn_obstacles_near_target
from .model import (
    OPTIONAL_TABLES,
    Agents,
    Formation,
    Obstacle,
    Scenario,
    Sim,
    Target,
    World,
)
from .reader import _Reader, did_you_mean, packaged_names, read_toml_source
from .vehicle_checks import origin_problems

_SECTIONS: dict[str, type] = {
    "world": World,
    "target": Target,
    "formation": Formation,
    "agents": Agents,
    "sim": Sim,
}


def scenario_from_dict(data: dict[str, Any], source: str | None = None) -> Scenario:
    """Build and validate a Scenario from parsed TOML data; raise ScenarioError on any problem."""
    reader = _Reader()
    known = ("name", "description", *_SECTIONS, *OPTIONAL_TABLES, "obstacles")
    for key in data:
        if key not in known:
            reader.problems.append(f"{key}: unknown top-level key{did_you_mean(key, known)} "
                                   f"(known: {', '.join(known)})")  # fmt: skip
    name = data.get("name")
    if name is None:
        reader.problems.append("name: missing required key")
    elif not isinstance(name, str) or not name:
        reader.problems.append(f"name = {name!r} must be a non-empty string")
    description = data.get("description", "")
    if not isinstance(description, str):
        reader.problems.append(f"description = {description!r} must be a string")
    sections = {key: reader.table(cls, key, data.get(key)) for key, cls in _SECTIONS.items()}
    optional = {key: reader.table(cls, key, data.get(key, {}))
                for key, cls in OPTIONAL_TABLES.items()}  # fmt: skip
    raw_obstacles = data.get("obstacles", [])
    if not isinstance(raw_obstacles, list):
        reader.problems.append("obstacles must be an array of tables [[obstacles]]")
        raw_obstacles = []
    world = sections["world"] if _usable(sections["world"], reader.failed) else None
    base = Path(source).parent if source and Path(source).is_file() else Path.cwd()
    tables = geo_obstacles.expand(raw_obstacles, world, base, reader.problems)
    obstacles = tuple(reader.table(Obstacle, name, o) for name, o in tables)
    scenario = Scenario(name=name if isinstance(name, str) and name else "unnamed",
                        description=description if isinstance(description, str) else "",
                        obstacles=obstacles, **optional, **sections)  # fmt: skip
    # bounds of everything that could be read; those involving an unreadable key are moot
    problems = reader.problems + [
        p for p in _check_bounds(scenario) if not any(key in p for key in reader.failed)
    ]
    if problems:
        raise ScenarioError(problems, source)
    _warn_obstacles_near_target(scenario)
    return scenario


def _usable(w: World, failed: list[str]) -> bool:
    """Whether world was read whole and spans a bounded grid on a valid geo_origin (the
    geographic obstacles need it; its problems are reported by the bounds checks)."""
    if any(key.startswith("world.") for key in failed) or not w.resolution > 0:
        return False
    cells = (w.size[0] / w.resolution) * (w.size[1] / w.resolution)
    if not (min(w.size) > 0 and math.isfinite(cells) and cells <= MAX_CELLS):
        return False
    if not all(math.isfinite(v) for v in w.origin):
        return False
    return w.geo_origin is None or not origin_problems(w.geo_origin, "world.geo_origin")


def builtin_names() -> list[str]:
    """Names of the scenarios shipped with ctrsim."""
    return packaged_names("scenarios")


def load_scenario(path_or_name: str | Path) -> Scenario:
    """Load a scenario from a .toml path or a built-in name (see builtin_names())."""
    text_path = str(path_or_name)
    try:
        found = read_toml_source(text_path, "scenarios")
    except FileNotFoundError:
        raise ScenarioError([f"{text_path}: no such scenario file"], text_path) from None
    if found is None:
        names = ", ".join(builtin_names())
        raise ScenarioError(
            [f"{text_path!r} is neither a .toml file nor a built-in scenario ({names})"],
            text_path,
        )
    raw, source = found
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError([f"{text_path}: not UTF-8 text ({exc.reason} at byte {exc.start})"],
                            text_path) from None  # fmt: skip
    return loads_scenario(text, source)


def loads_scenario(text: str, source: str | None = None) -> Scenario:
    """Parse scenario TOML text."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError([f"not valid TOML: {exc}"], source) from None
    except RecursionError:  # tomllib recurses once per level of nesting
        raise ScenarioError(["not valid TOML: arrays or tables nested too deeply"],
                            source) from None  # fmt: skip
    return scenario_from_dict(data, source)


def with_overrides(scenario: Scenario, overrides: dict[str, Any]) -> Scenario:
    """A copy of scenario with dotted keys (e.g. "sim.memory") set, validated again."""
    data = scenario.to_dict()
    problems = []
    for dotted, value in overrides.items():
        section, _, key = dotted.partition(".")
        if not key:
            data[section] = value
        elif isinstance(data.get(section), dict):
            data[section][key] = value
        elif section in OPTIONAL_TABLES:  # absent from to_dict() at their defaults
            data[section] = {key: value}
        else:
            tables = (*_SECTIONS, *OPTIONAL_TABLES)
            problems.append(f"{dotted}: no such table [{section}] to set a key in"
                            f"{did_you_mean(section, tables)}")  # fmt: skip
    if problems:
        raise ScenarioError(problems, scenario.name)
    return scenario_from_dict(data, f"{scenario.name} with overrides")
