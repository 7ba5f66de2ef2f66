"""Reading a run folder back, checked: a folder that is not what Result.save wrote gives
one RunFolderError naming the file and what is wrong, never a traceback from numpy."""

from __future__ import annotations

import json
import math
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import RunFolderError, ScenarioError
from ..scenario import Scenario
from ..scenario.load import scenario_from_dict
from ..scenario.reader import TomlSourceError, parse_toml
from ..values import is_finite_number
from .comms import LINK_FIGURES
from .metric_table import STREAMED
from .trajectory import COLUMNS, REQUIRED

FILES = ("scenario.toml", "trajectory.npz", "events.jsonl", "metrics.json")
ARRAYS = ("t", *REQUIRED, "rank")
OPTIONAL = tuple(c.name for c in COLUMNS if c.name not in REQUIRED)  # heading: since the
# vehicle models (SPEC R16); the others where the run records them


def _scenario(folder: Path) -> Scenario:
    """The folder's scenario as it was run: a bound this version added or tightened
    since it was written is a ScenarioWarning, not a refusal (scenario_from_dict)."""
    path = folder / "scenario.toml"
    try:
        data = parse_toml(path.read_text(encoding="utf-8"))
        return scenario_from_dict(data, str(path), bounds=False)
    except UnicodeDecodeError:
        raise RunFolderError(f"{path}: not UTF-8 text") from None
    except TomlSourceError as exc:
        raise RunFolderError(f"{path}: not a valid scenario ({exc})") from None
    except ScenarioError as exc:
        raise RunFolderError(f"{path}: not a valid scenario ({exc.problems[0]})") from None


def _arrays(folder: Path, s: Scenario) -> dict[str, np.ndarray]:
    """The arrays of trajectory.npz (heading, turn_rate and estimate where written),
    their shapes checked against the scenario."""
    path = folder / "trajectory.npz"
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in (*ARRAYS, *OPTIONAL) if k in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        raise RunFolderError(f"{path}: cannot be read ({type(exc).__name__}: truncated, "
                             "empty or not written by ctrsim)") from None  # fmt: skip
    absent = [k for k in ARRAYS if k not in arrays]
    if absent:
        raise RunFolderError(f"{path}: has no {', '.join(map(repr, absent))} array")
    t, positions = arrays["t"], arrays["positions"]
    n, dim = s.n_agents, s.dim
    if t.ndim != 1:
        raise RunFolderError(f"{path}: t has shape {t.shape}; it must be one-dimensional")
    shapes = {c.name: c.shape(s, len(t)) for c in COLUMNS} | {"t": (len(t),), "rank": (n,)}
    wants = {k: (arrays[k], shapes[k]) for k in (*ARRAYS, *OPTIONAL) if k in arrays}
    for key, (a, shape) in wants.items():
        if a.shape != shape or not np.issubdtype(a.dtype, np.number):
            raise RunFolderError(
                f"{path}: {key} has shape {a.shape} ({a.dtype}); the scenario's {n} agents in "
                f"{dim}D over {len(t)} times need a numeric array of shape {shape}"
            )
    if len(t) == 0:
        raise RunFolderError(f"{path}: holds no time step")
    if not (np.isfinite(t).all() and np.isfinite(positions).all()):
        raise RunFolderError(f"{path}: t or positions hold NaN or infinite values")
    return arrays


def _event(path: Path, number: int, line: str) -> dict[str, Any]:
    """One line of events.jsonl, checked."""
    try:
        e = json.loads(line)
    except json.JSONDecodeError:
        raise RunFolderError(f"{path}: line {number} is not JSON") from None
    time, agent = (e.get("time"), e.get("agent")) if isinstance(e, dict) else (None, None)
    ok = (isinstance(time, int | float) and not isinstance(time, bool) and math.isfinite(time)
          and isinstance(agent, int) and not isinstance(agent, bool)
          and isinstance(e.get("kind"), str) and isinstance(e.get("detail"), dict))  # fmt: skip
    if not ok:
        raise RunFolderError(
            f"{path}: line {number} is not an event (an object with a number 'time', an "
            "integer 'agent', a string 'kind' and an object 'detail')"
        )
    return e


def _events(folder: Path) -> list[dict[str, Any]]:
    path = folder / "events.jsonl"
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except UnicodeDecodeError:
        raise RunFolderError(f"{path}: not UTF-8 text") from None
    return [_event(path, k + 1, line) for k, line in enumerate(lines) if line.strip()]


def _metrics(folder: Path, s: Scenario) -> dict[str, Any]:
    """wall_time (s), the radio's figures (link, SPEC R29) and with sim.record_every > 1
    the figures over every step that the recorded steps cannot give again
    (metric_table.STREAMED), from metrics.json."""
    path = folder / "metrics.json"
    try:
        metrics = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise RunFolderError(f"{path}: not JSON") from None
    wall = metrics.get("wall_time") if isinstance(metrics, dict) else None
    if not is_finite_number(wall):
        raise RunFolderError(f"{path}: needs an object with a finite number 'wall_time'")
    out: dict[str, Any] = {"wall_time": float(wall)}
    if s.has("hears"):  # the radio's figures (SPEC R29), which no recorded step gives again
        link = {k: metrics.get(k) for k in LINK_FIGURES}
        if not all(k in metrics for k in LINK_FIGURES) or not all(
                v is None or is_finite_number(v) for v in link.values()):  # fmt: skip
            raise RunFolderError(f"{path}: a run with a [comms] table needs "
                                 f"{', '.join(LINK_FIGURES)}: numbers or null")  # fmt: skip
        out["link"] = link
    if s.sim.record_every == 1:
        return out
    streamed = {k: metrics.get(k) for k in STREAMED}
    lengths = streamed["path_length"]
    ok = (all(is_finite_number(streamed[k]) for k in ("min_interagent_distance", "steps"))
          and isinstance(streamed["steps_inside_obstacle"], int)
          and all(streamed[k] is None or is_finite_number(streamed[k])
                  for k in ("time_to_formation", "formation_time_1pct", "min_obstacle_clearance",
                            "max_turn_rate", "turn_saturation_fraction", "ground_speed_min",
                            "ground_speed_max"))
          and isinstance(lengths, list) and len(lengths) == s.n_agents
          and all(map(is_finite_number, lengths)))  # fmt: skip
    if not ok:
        raise RunFolderError(
            f"{path}: a run recorded every {s.sim.record_every} steps needs "
            f"{', '.join(STREAMED)} (its figures over every step), as ctrsim writes them"
        )
    return out | {"streamed": streamed}


def read_run_folder(directory: str | Path) -> dict[str, Any]:
    """The parts of a run folder: scenario, arrays t (T,), positions (T, n, dim), phase
    (T, n), rank (n,), events (dicts), wall_time (s) and, for a run recorded every k > 1
    steps, streamed (metrics over every step); RunFolderError if anything is
    missing, unreadable or inconsistent with the scenario."""
    folder = Path(directory)
    missing = [f for f in FILES if not (folder / f).is_file()]
    if missing:
        raise RunFolderError(f"{folder}: not a run folder (missing {', '.join(missing)})")
    s = _scenario(folder)
    return {"scenario": s, **_arrays(folder, s), "events": _events(folder),
            **_metrics(folder, s)}  # fmt: skip
