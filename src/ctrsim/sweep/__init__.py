"""Monte Carlo sweeps: a grid of scenario variations, many seeded runs per point.

A sweep file names a scenario (or a [generator] table), a [grid] of dotted keys with lists
of values, runs_per_point and a seed. Each run gets its own seed from the sweep seed, the
generator part of its grid point and its repetition through numpy's SeedSequence, so
results never depend on the order or the number of workers, and points that differ only
in scenario keys are compared on the same draws. Results go into DIR/results.sqlite, one
row per run, committed as each run finishes; running the same command again skips
finished runs.

spec: the sweep file and the scenario of each run; store: the results database;
summary: rates per grid value; runners: running the runs. The names of runners are
imported on first use (PEP 562): it imports the simulator and numba, which reading a
finished sweep (ctrsim sweep-report) does not need.
"""

from __future__ import annotations

import importlib
from typing import Any

from .spec import (
    PERTURB_KEYS,
    SWEEP_KEYS,
    Sweep,
    SweepError,
    build_scenario,
    builtin_sweeps,
    draw_index,
    load_sweep,
    run_seed,
    sweep_from_dict,
)
from .store import METRIC_COLUMNS, Store, read_rows
from .summary import format_table, summarise

_RUNNERS = ("DASK_WAIT", "LOCAL_CLUSTER_CONFIG", "MAX_BATCH", "RunSpec", "batches",
            "run_batch", "run_one", "run_sweep")  # fmt: skip

__all__ = [
    "METRIC_COLUMNS",
    "PERTURB_KEYS",
    "SWEEP_KEYS",
    "Store",
    "Sweep",
    "SweepError",
    "build_scenario",
    "builtin_sweeps",
    "draw_index",
    "format_table",
    "load_sweep",
    "read_rows",
    "run_seed",
    "summarise",
    "sweep_from_dict",
    *_RUNNERS,
]


def __getattr__(name: str) -> Any:
    """The names of runners, imported when first asked for."""
    if name in _RUNNERS:
        return getattr(importlib.import_module(".runners", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
