"""The sweep file: its keys, the grid points, the seed of each run and its scenario."""

from __future__ import annotations

import functools
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import CtrsimError, ScenarioError
from ..scenario import (
    OPTIONAL_TABLES,
    Scenario,
    load_scenario,
    loads_scenario,
    packaged_names,
    with_overrides,
)
from ..scenario.reader import TomlSourceError, parse_toml, read_toml_text

SWEEP_KEYS = ("scenario", "generator", "runs_per_point", "seed", "grid", "perturb", "name",
              "description")  # fmt: skip
PERTURB_KEYS = ("starts",)


class SweepError(CtrsimError, ValueError):
    """An invalid sweep file or sweep folder."""


@dataclass(frozen=True)
class Sweep:
    """A parsed sweep file (:func:`load_sweep`, :func:`sweep_from_dict`).

    Attributes
    ----------
    runs_per_point : int
    seed : int
    grid : tuple of (str, tuple)
        (dotted key, its values) pairs; the cartesian product is run.
    scenario : str or None
        The scenario's TOML text (read once, when loading), or None with a generator.
    generator : dict
        The parameters of :func:`ctrsim.generate.random_scenario`.
    perturb : dict of str to float
        What to jitter in a fixed scenario (``starts``: within this many m).
    name, description : str
    """

    runs_per_point: int
    seed: int
    grid: tuple[tuple[str, tuple[Any, ...]], ...]
    scenario: str | None = None  # the scenario's TOML text (read once, when loading)
    generator: dict[str, Any] = field(default_factory=dict)
    perturb: dict[str, float] = field(default_factory=dict)
    name: str = "sweep"
    description: str = ""

    @property
    def keys(self) -> list[str]:
        """The grid's dotted keys, in file order."""
        return [k for k, _ in self.grid]

    @functools.cached_property
    def points(self) -> list[dict[str, Any]]:
        """Every grid point (the cartesian product), as {dotted key: value}."""
        values = [v for _, v in self.grid]
        return [dict(zip(self.keys, combo, strict=True)) for combo in itertools.product(*values)]

    @property
    def total(self) -> int:
        """Number of runs."""
        return len(self.points) * self.runs_per_point

    def fingerprint(self) -> str:
        """A hash of everything that decides the runs (a resumed sweep must match it)."""
        data = json.dumps([self.scenario, self.generator, self.runs_per_point, self.seed,
                           self.grid, self.perturb], sort_keys=True, default=list)  # fmt: skip
        return hashlib.sha256(data.encode()).hexdigest()[:16]


def builtin_sweeps() -> list[str]:
    """Names of the sweeps shipped with ctrsim.

    Returns
    -------
    list of str
        Sorted names, each loadable by :func:`load_sweep`.
    """
    return packaged_names("sweeps")


def load_sweep(path_or_name: str | Path) -> Sweep:
    """Read and check a sweep file.

    Parameters
    ----------
    path_or_name : str or path-like
        A ``.toml`` path or the name of a built-in sweep (:func:`builtin_sweeps`). A
        relative ``scenario`` path in the file is taken beside the file.

    Returns
    -------
    ctrsim.sweep.Sweep

    Raises
    ------
    ctrsim.sweep.SweepError
        Listing every problem, every grid point's scenario included.
    """
    text_path = str(path_or_name)
    try:
        text, _ = read_toml_text(text_path, "sweeps", "sweep")
    except TomlSourceError as exc:
        raise SweepError(str(exc)) from None
    try:
        data = parse_toml(text)
    except TomlSourceError as exc:
        raise SweepError(f"{text_path}: {exc}") from None
    scenario = data.get("scenario")
    if isinstance(scenario, str) and scenario.endswith(".toml") and Path(text_path).is_file():
        data["scenario"] = str(Path(text_path).resolve().parent / scenario)  # beside the sweep
    return sweep_from_dict(data, text_path)


def _integer_at_least(data: dict[str, Any], key: str, low: int, problems: list[str]) -> Any:
    """data[key] (default low); a problem is recorded unless it is an integer >= low."""
    value = data.get(key, low)
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        problems.append(f"{key} = {value!r} must be an integer >= {low}")
    return value


def _check_source(scenario: Any, generator: Any, problems: list[str]) -> None:
    """Exactly one of a scenario name or path and a [generator] table, each of its type."""
    if (scenario is None) == (generator is None):
        problems.append("give exactly one of scenario = NAME_OR_PATH and a [generator] table")
    if scenario is not None and not isinstance(scenario, str):
        problems.append(f"scenario = {scenario!r} must be a built-in name or a path")
    if generator is not None and not isinstance(generator, dict):
        problems.append("generator must be a table of random_scenario parameters")


def _grid_table(grid: Any, generator: Any, problems: list[str]) -> dict[str, Any]:
    """The [grid] table ({} when it is not a table); records each malformed key."""
    if not isinstance(grid, dict):
        problems.append('grid must be a table of "dotted.key" = [values]')
        grid = {}
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            problems.append(f'grid."{key}" = {values!r} must be a non-empty list of values')
        section, _, name = key.partition(".")
        if not name and key in OPTIONAL_TABLES:
            if isinstance(values, list) and not all(isinstance(v, dict) for v in values):
                problems.append(f'grid."{key}" = {values!r}: each value must be a table, '
                                'e.g. {model = "fixed-wing", min_turn_radius = 3.0}')  # fmt: skip
        elif not name:
            problems.append(f'grid."{key}": a key must be dotted, e.g. "sim.memory", or name '
                            f"a whole optional table ({', '.join(OPTIONAL_TABLES)})")  # fmt: skip
        elif section == "generator" and generator is None:
            problems.append(f'grid."{key}": generator keys need a [generator] table')
    return grid


def _perturb_table(perturb: Any, scenario: Any, problems: list[str]) -> dict[str, Any]:
    """The [perturb] table ({} when it is not a table); records each bad key or radius."""
    if not isinstance(perturb, dict):
        problems.append("perturb must be a table, e.g. starts = 5.0")
        perturb = {}
    for key, value in perturb.items():
        if key not in PERTURB_KEYS:
            problems.append(f"perturb.{key}: unknown key (known: {', '.join(PERTURB_KEYS)})")
        elif isinstance(value, bool) or not isinstance(value, int | float) or value < 0:
            problems.append(f"perturb.{key} = {value!r} must be a radius >= 0")
    if perturb and scenario is None:
        problems.append("perturb applies to a fixed scenario; a generator draws anew each run")
    return perturb


def _check_repeats(grid: dict[str, Any], problems: list[str]) -> None:
    """A grid key whose list holds a value twice."""
    for key, values in grid.items():
        if isinstance(values, list) and len({json.dumps(v) for v in values}) < len(values):
            problems.append(f'grid."{key}" = {values!r} repeats a value')


def _scenario_text(scenario: Any, problems: list[str]) -> str | None:
    """The TOML text of the named scenario, read once; None for a generator or a failure."""
    text = None
    if isinstance(scenario, str):
        try:
            text = load_scenario(scenario).to_toml()
        except ScenarioError as exc:
            problems.append(f"scenario = {scenario!r}: {exc}")
    return text


def _check_points(sweep: Sweep, source: str) -> None:
    """Every point must make a valid scenario: fail now, not later (20 problems shown)."""
    problems = []
    for point in sweep.points:
        try:
            build_scenario(sweep, point, np.random.default_rng(0))
        except SweepError as exc:
            problems.append(str(exc))
    if problems:  # a point's own problems indented under it
        shown = "\n".join("  - " + p.replace("\n", "\n    ") for p in problems[:20])
        more = f"\n  ... and {len(problems) - 20} more" if len(problems) > 20 else ""
        raise SweepError(f"invalid sweep {source}:\n{shown}{more}")


def sweep_from_dict(data: dict[str, Any], source: str = "sweep") -> Sweep:
    """A sweep from the data of a sweep file, checked.

    Parameters
    ----------
    data : dict
        The file's tables: ``scenario`` (a built-in name or a path) or ``generator``
        (the parameters of :func:`ctrsim.generate.random_scenario`), ``grid`` (dotted
        key -> list of values; the cartesian product is run), ``runs_per_point``,
        ``seed``, and optionally ``perturb``, ``name``, ``description``.
    source : str, optional
        Where the data came from, for the messages.

    Returns
    -------
    ctrsim.sweep.Sweep

    Raises
    ------
    ctrsim.sweep.SweepError
        Listing every problem; every grid point's scenario is built and checked.

    Examples
    --------
    >>> from ctrsim.sweep import run_seed, sweep_from_dict
    >>> sweep = sweep_from_dict({"scenario": "paper-fig1", "runs_per_point": 2, "seed": 7,
    ...                          "grid": {"sim.memory": ["none", "static"]}})
    >>> sweep.total, sweep.points
    (4, [{'sim.memory': 'none'}, {'sim.memory': 'static'}])
    >>> run_seed(sweep, 1, 0).spawn_key  # the same draw for both memory modes
    (0, 0)
    """
    problems = [f"{k}: unknown key (known: {', '.join(SWEEP_KEYS)})" for k in data
                if k not in SWEEP_KEYS]  # fmt: skip
    scenario, generator = data.get("scenario"), data.get("generator")
    _check_source(scenario, generator, problems)
    runs = _integer_at_least(data, "runs_per_point", 1, problems)
    seed = _integer_at_least(data, "seed", 0, problems)
    grid = _grid_table(data.get("grid", {}), generator, problems)
    perturb = _perturb_table(data.get("perturb", {}), scenario, problems)
    _check_repeats(grid, problems)
    text = _scenario_text(scenario, problems)
    if problems:
        raise SweepError(f"invalid sweep {source}:\n" + "\n".join(f"  - {p}" for p in problems))
    sweep = Sweep(
        runs_per_point=runs, seed=seed, scenario=text, generator=dict(generator or {}),
        grid=tuple((k, tuple(v)) for k, v in grid.items()), perturb=dict(perturb),
        name=str(data.get("name", Path(source).stem)), description=str(data.get("description", "")),
    )  # fmt: skip
    _check_points(sweep, source)
    return sweep


def draw_index(sweep: Sweep, point: int) -> int:
    """Index of a grid point's random draw: its place among the generator keys' values.

    Points that differ only in keys outside [generator] share the draw, so they run on
    the same scenarios (common random numbers: a paired comparison).
    """
    values = sweep.points[point]
    index = 0
    for key, options in sweep.grid:
        if key.startswith("generator."):
            index = index * len(options) + options.index(values[key])
    return index


def run_seed(sweep: Sweep, point: int, rep: int) -> np.random.SeedSequence:
    """The seed of one run: spawned from the sweep seed by (draw index, repetition).

    Parameters
    ----------
    sweep : ctrsim.sweep.Sweep
    point : int
        The grid point's index.
    rep : int
        The repetition.

    Returns
    -------
    numpy.random.SeedSequence
        ``SeedSequence(sweep.seed, spawn_key=(draw_index(sweep, point), rep))``: points
        that differ only in keys outside ``[generator]`` share their draws.
    """
    return np.random.SeedSequence(sweep.seed, spawn_key=(draw_index(sweep, point), rep))


def _jitter_starts(s: Scenario, radius: float, rng: np.random.Generator) -> Scenario:
    """Move every start uniformly within radius, keeping the scenario valid (retries)."""
    for _ in range(100):
        angle = rng.uniform(0.0, 2.0 * math.pi, s.n_agents)
        r = radius * np.sqrt(rng.uniform(0.0, 1.0, s.n_agents))
        starts = np.asarray(s.agents.starts) + np.stack([r * np.cos(angle), r * np.sin(angle)], 1)
        try:
            return with_overrides(s, {"agents.starts": np.round(starts, 6).tolist()})
        except ScenarioError:
            continue
    raise SweepError(f"perturb.starts = {radius:g}: no valid jitter found in 100 tries")


def build_scenario(sweep: Sweep, point: dict[str, Any], rng: np.random.Generator) -> Scenario:
    """The scenario of one run at a grid point, drawn with rng."""
    gen = {k.partition(".")[2]: v for k, v in point.items() if k.startswith("generator.")}
    overrides = {k: v for k, v in point.items() if not k.startswith("generator.")}
    try:
        if sweep.scenario is not None:
            s = loads_scenario(sweep.scenario, "the sweep's scenario")
        else:
            from ..generate import random_scenario

            s = random_scenario(rng, **{**sweep.generator, **gen})
        if overrides:
            s = with_overrides(s, overrides)
    except (ScenarioError, ValueError) as exc:
        raise SweepError(f"grid point {point}: {exc}") from None
    if sweep.perturb.get("starts"):
        s = _jitter_starts(s, float(sweep.perturb["starts"]), rng)
    draws = s.wind.gust > 0 or s.noisy or s.has("hears")  # gusts, noise, a radio's losses
    if draws and "sim.seed" not in point:  # each run its own draws
        s = with_overrides(s, {"sim.seed": int(rng.integers(2**63))})
    return s
