"""Loading scenarios: from parsed TOML data, text, a file or a built-in name; overrides."""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

from ..errors import ScenarioError, ScenarioWarning
from . import geo_obstacles
from .checks import MAX_CELLS, _check_bounds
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
from .reader import (
    TomlSourceError,
    _Reader,
    did_you_mean,
    packaged_names,
    parse_toml,
    read_toml_text,
)
from .vehicle_checks import origin_problems
from .warn import warn_scenario

_SECTIONS: dict[str, type] = {
    "world": World,
    "target": Target,
    "formation": Formation,
    "agents": Agents,
    "sim": Sim,
}


def scenario_from_dict(data: dict[str, Any], source: str | None = None, *,
                       outside_files: bool = False, bounds: bool = True) -> Scenario:  # fmt: skip
    """Build and validate a Scenario from parsed TOML data; raise ScenarioError on any
    problem. Files it names (an obstacle's geojson) must lie in the folder of source (a
    file; else the working directory) unless outside_files. With bounds False, a
    scenario that reads whole but breaks a bound (one an older version did not have) is
    returned with a ScenarioWarning listing what it breaks: what a run folder holds."""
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
    tables = geo_obstacles.expand(raw_obstacles, world, base, reader.problems, outside_files)
    obstacles = tuple(reader.table(Obstacle, name, o) for name, o in tables)
    scenario = Scenario(name=name if isinstance(name, str) and name else "unnamed",
                        description=description if isinstance(description, str) else "",
                        obstacles=obstacles, **optional, **sections)  # fmt: skip
    # bounds of everything that could be read; those involving an unreadable key are moot
    broken = [p for p in _check_bounds(scenario) if not any(key in p for key in reader.failed)]
    if reader.problems or (broken and bounds):
        raise ScenarioError(reader.problems + broken, source)
    if broken:
        warnings.warn(f"{source or name}: read as written, though it breaks a bound of this "
                      f"version: {'; '.join(broken)}", ScenarioWarning, stacklevel=2)  # fmt: skip
        return scenario
    warn_scenario(scenario)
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
    """Names of the scenarios shipped with ctrsim.

    Returns
    -------
    list of str
        Sorted names, each loadable by :func:`load_scenario`.

    Examples
    --------
    >>> import ctrsim
    >>> "paper-fig1" in ctrsim.builtin_names()
    True
    """
    return packaged_names("scenarios")


def load_scenario(path_or_name: str | Path, *, outside_files: bool = False) -> Scenario:
    """Load and validate a scenario from a TOML file or a built-in name.

    Parameters
    ----------
    path_or_name : str or path-like
        A path to a ``.toml`` file, or the name of a built-in scenario
        (:func:`builtin_names`). A file of that name wins over a built-in; a folder
        does not.
    outside_files : bool, default False
        Let the scenario name files (an obstacle's ``geojson``) outside its own folder:
        an absolute path, one through ``..`` or a link out of it. By default such a
        reference is refused, as is any file that is not a regular file of at most
        64 MiB.

    Returns
    -------
    ctrsim.Scenario
        The validated scenario (frozen dataclasses; derived values are properties).

    Raises
    ------
    ctrsim.ScenarioError
        Listing every problem: no such file or name, not UTF-8, not TOML, unknown or
        missing keys, wrong types, and every bound of SPEC section 6, each naming the
        key path, the value and the bound.

    Warns
    -----
    ctrsim.ScenarioWarning
        For a valid scenario that breaks an assumption of the paper (an obstacle whose
        inflated rectangle meets ``B(p_g, D)``, SPEC R14).

    Examples
    --------
    >>> import ctrsim
    >>> s = ctrsim.load_scenario("paper-fig1")
    >>> s.n_agents, s.dim, s.steps
    (3, 2, 8000)
    >>> round(s.side, 3), round(s.switch_radius, 3)  # l = sqrt(3) L_g and D = 2 l + L_g (m)
    (17.321, 44.641)
    """
    text_path = str(path_or_name)
    try:
        text, source = read_toml_text(text_path, "scenarios", "scenario")
    except TomlSourceError as exc:
        raise ScenarioError([str(exc)], text_path) from None
    return loads_scenario(text, source, outside_files=outside_files)


def loads_scenario(text: str, source: str | None = None, *,
                   outside_files: bool = False) -> Scenario:  # fmt: skip
    """Parse and validate scenario TOML text.

    Parameters
    ----------
    text : str
        The TOML text of a scenario file.
    source : str, optional
        Where the text came from, for the messages; a file's folder is where the files
        the scenario names are looked for (else the working directory).
    outside_files : bool, default False
        As for :func:`load_scenario`.

    Returns
    -------
    ctrsim.Scenario

    Raises
    ------
    ctrsim.ScenarioError
        Listing every problem, as :func:`load_scenario` does.

    Examples
    --------
    >>> import ctrsim
    >>> text = ctrsim.load_scenario("paper-fig1").to_toml()
    >>> ctrsim.loads_scenario(text) == ctrsim.load_scenario("paper-fig1")
    True
    >>> try:
    ...     ctrsim.loads_scenario(text.replace("detection_radius", "detection_raduis"))
    ... except ctrsim.ScenarioError as exc:
    ...     print(exc.problems[0][:60])
    agents.detection_raduis: unknown key; did you mean detection
    """
    try:
        data = parse_toml(text)
    except TomlSourceError as exc:
        raise ScenarioError([str(exc)], source) from None
    return scenario_from_dict(data, source, outside_files=outside_files)


def with_overrides(scenario: Scenario, overrides: dict[str, Any]) -> Scenario:
    """A copy of a scenario with some keys set, validated again: what ``--set`` does.

    Parameters
    ----------
    scenario : ctrsim.Scenario
        The scenario to start from (unchanged).
    overrides : dict of str to object
        Dotted key (``"sim.memory"``, ``"formation.law"``) -> its new value, as TOML
        would give it (numbers, strings, lists). A key of an optional table
        (``vehicle``, ``wind``, ``sensing``) creates the table.

    Returns
    -------
    ctrsim.Scenario

    Raises
    ------
    ctrsim.ScenarioError
        For a table that does not exist, and every problem of the new scenario.

    Examples
    --------
    >>> import ctrsim
    >>> from ctrsim.scenario import with_overrides
    >>> s = with_overrides(ctrsim.load_scenario("pocket"), {"sim.memory": "static"})
    >>> s.sim.memory, s.name
    ('static', 'pocket')
    """
    data = scenario.to_dict()
    problems = []
    for dotted, value in overrides.items():
        section, _, key = dotted.partition(".")
        if not key:  # a whole table: a copy, which the keys after it may change
            data[section] = dict(value) if isinstance(value, dict) else value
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
