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
FARTHEST = 100  # area diagonals from the area's centre: no position of a run lies beyond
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


def _read_member(
    data: zipfile.ZipFile, key: str, shape: tuple[int, ...] | None, longest: int, path: Path
) -> np.ndarray:
    """Array key of the npz data, its .npy header checked before any data is read: real
    numbers, of shape (or, shape None, one-dimensional of at most longest rows), so that
    a header declaring a huge array (a zip bomb) allocates nothing."""
    fmt = np.lib.format
    with data.open(f"{key}.npy") as f:
        version = fmt.read_magic(f)
        read = fmt.read_array_header_1_0 if version == (1, 0) else fmt.read_array_header_2_0
        declared, _, dtype = read(f)
        ok = (np.issubdtype(dtype, np.number) and not np.issubdtype(dtype, np.complexfloating)
              and (declared == shape if shape is not None
                   else len(declared) == 1 and declared[0] <= longest))  # fmt: skip
        if not ok:
            need = f"shape {shape}" if shape is not None else f"at most {longest} rows, 1D"
            raise RunFolderError(f"{path}: {key} has shape {declared} ({dtype}); the scenario "
                                 f"needs an array of real numbers of {need}")  # fmt: skip
        f.seek(0)
        return fmt.read_array(f, allow_pickle=False)


def _arrays(folder: Path, s: Scenario) -> dict[str, np.ndarray]:
    """The arrays of trajectory.npz (heading, turn_rate and estimate where written),
    their shapes checked against the scenario before they are read, positions within
    FARTHEST area diagonals of the area's centre."""
    path = folder / "trajectory.npz"
    try:
        with zipfile.ZipFile(path) as data:
            names = {n[:-4] for n in data.namelist() if n.endswith(".npy")}
            absent = [k for k in ARRAYS if k not in names]
            if absent:
                raise RunFolderError(f"{path}: has no {', '.join(map(repr, absent))} array")
            t = _read_member(data, "t", None, s.steps + 1, path)
            shapes = {c.name: c.shape(s, len(t)) for c in COLUMNS} | {"rank": (s.n_agents,)}
            arrays = {"t": t} | {k: _read_member(data, k, shapes[k], 0, path)
                                 for k in (*ARRAYS, *OPTIONAL)
                                 if k in names and k != "t"}  # fmt: skip
    except RunFolderError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        raise RunFolderError(f"{path}: cannot be read ({type(exc).__name__}: truncated, "
                             "empty or not written by ctrsim)") from None  # fmt: skip
    if len(t) == 0:
        raise RunFolderError(f"{path}: holds no time step")
    positions = arrays["positions"]
    if not (np.isfinite(t).all() and np.isfinite(positions).all()):
        raise RunFolderError(f"{path}: t or positions hold NaN or infinite values")
    w = s.world
    centre = np.array(w.origin) + 0.5 * np.array(w.size)
    reach = FARTHEST * math.hypot(*w.size)
    if np.abs(positions[..., :2] - centre).max() > reach:
        raise RunFolderError(f"{path}: a position lies more than {FARTHEST} area diagonals "
                             f"({reach:.4g} m) from the area's centre: no run goes "
                             "there")  # fmt: skip
    return arrays


def _number(v: Any) -> bool:
    return is_finite_number(v)


def _integer(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _rows(width: int) -> Any:
    """A check of a list of lists of width finite numbers each."""
    return lambda v: (
        isinstance(v, list)
        and all(
            isinstance(r, list) and len(r) == width and all(map(is_finite_number, r)) for r in v
        )
    )


# what the readers take from an event's detail, by kind: key -> check of its value
DETAILS: dict[str, dict[str, Any]] = {
    "phase_switch": {"rank": _integer},
    "replan": {"reason": lambda v: isinstance(v, str), "waypoints": _rows(2)},
    "no_path": {"fallback": lambda v: isinstance(v, str)},
    "deadlock": {"best_distance": _number, "window": _number},
    "loiter": {"at": lambda v: _rows(2)([v])},
    "avoid": {"state": lambda v: isinstance(v, str),
              "predicted_distance": lambda v: v is None or _number(v)},
    "rank_conflict": {"rank": _integer, "other": _integer},
    "rank_change": {"rank": _integer, "previous_rank": _integer},
    "error": {"message": lambda v: isinstance(v, str)},
    "flight_end": {"reason": lambda v: isinstance(v, str)},
}  # fmt: skip


def _detail_problem(kind: str, detail: dict[str, Any]) -> str | None:
    """What is wrong with an event's detail for what the readers take from it, or None."""
    for key, ok in DETAILS.get(kind, {}).items():
        if key not in detail or not ok(detail[key]):
            return f"a {kind} event needs a valid {key!r} in its detail"
    arcs = detail.get("arcs")
    if kind == "replan" and arcs is not None and not (
            _rows(3)(arcs) and len(arcs) == len(detail["waypoints"])):  # fmt: skip
        return "a replan event's 'arcs' must be one [psi, curvature, length] per waypoint"
    return None


def _event(path: Path, number: int, line: str) -> dict[str, Any]:
    """One line of events.jsonl, checked (DETAILS)."""
    try:
        e = json.loads(line)
    except (json.JSONDecodeError, RecursionError):
        raise RunFolderError(f"{path}: line {number} is not JSON (or nested too deep)") from None
    time, agent = (e.get("time"), e.get("agent")) if isinstance(e, dict) else (None, None)
    ok = (isinstance(time, int | float) and not isinstance(time, bool) and math.isfinite(time)
          and isinstance(agent, int) and not isinstance(agent, bool)
          and isinstance(e.get("kind"), str) and isinstance(e.get("detail"), dict))  # fmt: skip
    if not ok:
        raise RunFolderError(
            f"{path}: line {number} is not an event (an object with a number 'time', an "
            "integer 'agent', a string 'kind' and an object 'detail')"
        )
    problem = _detail_problem(e["kind"], e["detail"])
    if problem:
        raise RunFolderError(f"{path}: line {number}: {problem}")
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
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError):
        raise RunFolderError(f"{path}: not JSON (or nested too deep)") from None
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
