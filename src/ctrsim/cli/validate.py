"""ctrsim validate: a scenario checked, with its derived values, or a sweep file checked
as a sweep."""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

from ..errors import ScenarioWarning
from ..scenario import builtin_names, load_scenario
from ..terminal import printable
from .output import EXIT_OK

SWEEP_ONLY_KEYS = ("grid", "runs_per_point", "generator", "perturb")  # no scenario has these


def _is_sweep(name: str) -> bool:
    """Is name a sweep file (a regular TOML file with a sweep's own top-level keys), or
    a built-in sweep that no scenario file or built-in of that name hides?"""
    from ..scenario.reader import TomlSourceError, parse_toml, read_toml_text
    from ..sweep.spec import builtin_sweeps

    if not Path(name).is_file():
        return name in builtin_sweeps() and name not in builtin_names()
    try:
        data = parse_toml(read_toml_text(name, "sweeps", "sweep")[0])
    except TomlSourceError:
        return False  # load_scenario says what is wrong with it
    return any(key in data for key in SWEEP_ONLY_KEYS)


def _validate_sweep(name: str) -> int:
    """ctrsim validate on a sweep: check it as ctrsim sweep does, every point's scenario
    built (an invalid one raises SweepError: exit 2)."""
    from ..sweep.spec import load_sweep

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ScenarioWarning)
        sweep = load_sweep(name)
    print(f"{printable(sweep.name)}: a valid sweep ({len(sweep.points)} points x "
          f"{sweep.runs_per_point} runs = {sweep.total} runs; ctrsim sweep runs it)")  # fmt: skip
    if caught:
        print(f"  {len(caught)} warnings from its points' first draws (a sweep keeps each "
              "run's in its warnings column)")  # fmt: skip
    return EXIT_OK


def cmd_validate(args: argparse.Namespace) -> int:
    """ctrsim validate: load and check a scenario file, print its derived values; a
    sweep file is checked as a sweep."""
    if _is_sweep(args.file):
        return _validate_sweep(args.file)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ScenarioWarning)
        s = load_scenario(args.file, outside_files=args.outside_files)
    for w in caught:
        print(f"warning: {printable(str(w.message))}")
    nx, ny = s.world.shape
    print(
        f"{printable(s.name)}: valid ({s.n_agents} agents, grid {nx} x {ny}, "
        f"l = {s.side:.4g}, l_a = {s.l_a:.4g}, D = {s.switch_radius:.4g}, {s.steps} steps)"
    )
    if s.noisy:  # SPEC R22
        n = s.sensing
        print(f"  sensing: position noise {n.position_noise:g} m, own position noise "
              f"{n.own_position_noise:g} m, missed cells {n.miss_probability:g}, missed "
              f"agents {n.agent_miss_probability:g} per step (seed {s.sim.seed})")  # fmt: skip
    if (g := s.world.geo_origin) is not None:  # SPEC R23
        print(f"  on the Earth: origin at {g[0]:g} deg N, {g[1]:g} deg E, {g[2]:g} m")
    return EXIT_OK
