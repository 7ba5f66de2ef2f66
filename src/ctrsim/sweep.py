"""Monte Carlo sweeps: a grid of scenario variations, many seeded runs per point.

A sweep file names a scenario (or a [generator] table), a [grid] of dotted keys with lists
of values, runs_per_point and a seed. Each run gets its own seed from the sweep seed, the
generator part of its grid point and its repetition through numpy's SeedSequence, so
results never depend on the order or the number of workers, and points that differ only
in scenario keys are compared on the same draws. Results go into DIR/results.sqlite, one
row per run, committed as each run finishes; running the same command again skips
finished runs.
"""

from __future__ import annotations

import functools
import hashlib
import itertools
import json
import math
import sqlite3
import sys
import time
import tomllib
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import CtrsimError, ScenarioError
from .progress import show_progress
from .scenario import (
    Scenario,
    load_scenario,
    loads_scenario,
    packaged_names,
    read_toml_source,
    with_overrides,
)
from .warmup import available_cores, ensure_compiled

METRIC_COLUMNS = (
    "formation_reached", "time_to_formation", "final_radius_error_max", "final_side_error_max",
    "min_interagent_distance", "min_obstacle_clearance", "steps_inside_obstacle", "replans",
    "no_path_events", "deadlocks", "path_length", "ranks", "sim_time", "steps", "wall_time",
    "final_altitude_error_max",
)  # fmt: skip
SWEEP_KEYS = ("scenario", "generator", "runs_per_point", "seed", "grid", "perturb", "name",
              "description")  # fmt: skip
PERTURB_KEYS = ("starts",)


class SweepError(CtrsimError, ValueError):
    """An invalid sweep file or sweep folder."""


@dataclass(frozen=True)
class Sweep:
    """A parsed sweep file."""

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
    """Names of the sweeps shipped with ctrsim."""
    return packaged_names("sweeps")


def load_sweep(path_or_name: str | Path) -> Sweep:
    """Read and check a sweep file (a .toml path or a built-in sweep name)."""
    text_path = str(path_or_name)
    try:
        found = read_toml_source(text_path, "sweeps")
    except FileNotFoundError:
        raise SweepError(f"{text_path}: no such sweep file") from None
    if found is None:
        raise SweepError(f"{text_path!r} is neither a .toml file nor a built-in sweep "
                         f"({', '.join(builtin_sweeps())})")  # fmt: skip
    try:
        raw = found[0].decode("utf-8")
    except UnicodeDecodeError:
        raise SweepError(f"{text_path}: not UTF-8 text") from None
    try:
        data = tomllib.loads(raw)
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(f"{text_path}: not valid TOML: {exc}") from None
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


def sweep_from_dict(data: dict[str, Any], source: str = "sweep") -> Sweep:
    """Check sweep data; raise SweepError listing every problem."""
    problems = [f"{k}: unknown key (known: {', '.join(SWEEP_KEYS)})" for k in data
                if k not in SWEEP_KEYS]  # fmt: skip
    scenario, generator = data.get("scenario"), data.get("generator")
    if (scenario is None) == (generator is None):
        problems.append("give exactly one of scenario = NAME_OR_PATH and a [generator] table")
    if scenario is not None and not isinstance(scenario, str):
        problems.append(f"scenario = {scenario!r} must be a built-in name or a path")
    if generator is not None and not isinstance(generator, dict):
        problems.append("generator must be a table of random_scenario parameters")
    runs = _integer_at_least(data, "runs_per_point", 1, problems)
    seed = _integer_at_least(data, "seed", 0, problems)
    grid = data.get("grid", {})
    if not isinstance(grid, dict):
        problems.append('grid must be a table of "dotted.key" = [values]')
        grid = {}
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            problems.append(f'grid."{key}" = {values!r} must be a non-empty list of values')
        section, _, name = key.partition(".")
        if not name:
            problems.append(f'grid."{key}": a key must be dotted, e.g. "sim.memory"')
        elif section == "generator" and generator is None:
            problems.append(f'grid."{key}": generator keys need a [generator] table')
    perturb = data.get("perturb", {})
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
    for key, values in grid.items():
        if isinstance(values, list) and len({json.dumps(v) for v in values}) < len(values):
            problems.append(f'grid."{key}" = {values!r} repeats a value')
    text = None
    if isinstance(scenario, str):
        try:
            text = load_scenario(scenario).to_toml()
        except ScenarioError as exc:
            problems.append(f"scenario = {scenario!r}: {exc}")
    if problems:
        raise SweepError(f"invalid sweep {source}:\n" + "\n".join(f"  - {p}" for p in problems))
    sweep = Sweep(
        runs_per_point=runs, seed=seed, scenario=text, generator=dict(generator or {}),
        grid=tuple((k, tuple(v)) for k, v in grid.items()), perturb=dict(perturb),
        name=str(data.get("name", Path(source).stem)), description=str(data.get("description", "")),
    )  # fmt: skip
    problems = []
    for point in sweep.points:  # every point must make a valid scenario: fail now, not later
        try:
            build_scenario(sweep, point, np.random.default_rng(0))
        except SweepError as exc:
            problems.append(str(exc))
    if problems:
        shown = "\n".join(f"  - {p}" for p in problems[:20])
        more = f"\n  ... and {len(problems) - 20} more" if len(problems) > 20 else ""
        raise SweepError(f"invalid sweep {source}:\n{shown}{more}")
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
    """The seed of one run: spawned from the sweep seed by (draw index, repetition)."""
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
            from .generate import random_scenario

            s = random_scenario(rng, **{**sweep.generator, **gen})
        if overrides:
            s = with_overrides(s, overrides)
    except (ScenarioError, ValueError) as exc:
        raise SweepError(f"grid point {point}: {exc}") from None
    if sweep.perturb.get("starts"):
        s = _jitter_starts(s, float(sweep.perturb["starts"]), rng)
    return s


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep, small and picklable (sent to workers)."""

    sweep: Sweep
    run_id: int
    point: int
    rep: int
    keep_dir: str | None = None


def run_one(spec: RunSpec) -> dict[str, Any]:
    """Build and simulate one run; return its result row.

    A failure is a row with status "error"; only Ctrl-C (KeyboardInterrupt) propagates.
    """
    from .sim import simulate

    point = spec.sweep.points[spec.point]
    seq = run_seed(spec.sweep, spec.point, spec.rep)
    row: dict[str, Any] = {"run_id": spec.run_id, "point": spec.point, "rep": spec.rep,
                           "seed": f"{seq.entropy}:{':'.join(map(str, seq.spawn_key))}",
                           **point}  # fmt: skip
    try:
        result = simulate(build_scenario(spec.sweep, point, np.random.default_rng(seq)))
        if any(e.detail.get("interrupted") for e in result.events_of("error")):
            raise KeyboardInterrupt  # Ctrl-C stops the sweep; the run is not stored
        if spec.keep_dir is not None:
            result.save(Path(spec.keep_dir) / f"{spec.run_id:06d}")
        row.update(result.metrics())
        errors = result.events_of("error")
        row["status"] = "ok" if not errors else "error"
        row["error"] = errors[0].detail["message"] if errors else None
    except Exception as exc:  # a failing run is a row with its message; the sweep goes on
        row.update(status="error", error=f"{type(exc).__name__}: {exc}")
    return row


def run_batch(specs: list[RunSpec]) -> list[dict[str, Any]]:
    """run_one for each spec, in order: one dask task for several runs."""
    return [run_one(spec) for spec in specs]


DASK_WAIT = 120  # seconds to wait for the first worker of an existing dask cluster
MAX_BATCH = 16  # runs per dask task at most: what a killed sweep can lose per worker


def batches(specs: list[RunSpec], slots: int) -> list[list[RunSpec]]:
    """Split specs into tasks of decreasing size (guided self-scheduling).

    Each batch takes 1 / (4 slots) of the runs still unassigned, between one and
    MAX_BATCH: few tasks while many runs remain (dask's per-task cost on the scheduler,
    which shares the cores with the runs, stays small), single runs at the end (no
    worker waits long for another's last batch), and never more than MAX_BATCH finished
    runs lost per worker when the sweep is killed.
    """
    out, start = [], 0
    while start < len(specs):
        size = min(MAX_BATCH, max(1, (len(specs) - start) // (4 * slots)))
        out.append(specs[start : start + size])
        start += size
    return out


def _quote(name: str) -> str:
    return '"' + name.replace('"', '""') + '"'


class Store:
    """DIR/results.sqlite: one row per run, committed as it arrives."""

    def __init__(self, directory: Path, sweep: Sweep) -> None:
        directory.mkdir(parents=True, exist_ok=True)
        try:
            self.db = sqlite3.connect(directory / "results.sqlite")
            self._open(sweep, directory)
        except sqlite3.Error as exc:
            raise SweepError(f"{directory}: results.sqlite is not a ctrsim sweep ({exc})") from None

    def _open(self, sweep: Sweep, directory: Path) -> None:
        self.keys = sweep.keys
        cols = ["run_id INTEGER PRIMARY KEY", "point INTEGER", "rep INTEGER", "seed TEXT",
                *(f"{_quote(k)}" for k in self.keys), "status TEXT", "error TEXT",
                *(_quote(m) for m in METRIC_COLUMNS)]  # fmt: skip
        self.db.execute(f"CREATE TABLE IF NOT EXISTS runs ({', '.join(cols)})")
        self.db.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
        found = self.db.execute("SELECT value FROM meta WHERE key = 'fingerprint'").fetchone()
        if found is None:
            self.db.execute("INSERT INTO meta VALUES ('fingerprint', ?)", (sweep.fingerprint(),))
            self.db.execute(
                "INSERT INTO meta VALUES ('sweep', ?)", (json.dumps(_sweep_json(sweep)),)
            )
            self.db.commit()
        elif found[0] != sweep.fingerprint():
            raise SweepError(f"{directory} holds the results of a different sweep; choose "
                             "another --out or delete results.sqlite")  # fmt: skip

    def done(self) -> set[int]:
        """run_ids already stored."""
        return {r[0] for r in self.db.execute("SELECT run_id FROM runs")}

    def add(self, row: dict[str, Any]) -> None:
        """Insert one run's row and commit."""
        names = ["run_id", "point", "rep", "seed", *self.keys, "status", "error",
                 *METRIC_COLUMNS]  # fmt: skip
        values = [_sql_value(row.get(n)) for n in names]
        marks = ", ".join("?" * len(names))
        self.db.execute(f"INSERT OR REPLACE INTO runs ({', '.join(map(_quote, names))}) "
                        f"VALUES ({marks})", values)  # fmt: skip
        self.db.commit()

    def close(self) -> None:
        """Close the database."""
        self.db.close()


def _sql_value(v: Any) -> Any:
    """Lists and dicts as JSON; booleans as 0/1; None stays NULL."""
    if isinstance(v, list | dict | tuple):
        return json.dumps(v)
    if isinstance(v, bool):
        return int(v)
    return v


def _sweep_json(sweep: Sweep) -> dict[str, Any]:
    return {"name": sweep.name, "scenario": sweep.scenario, "generator": sweep.generator,
            "runs_per_point": sweep.runs_per_point, "seed": sweep.seed,
            "grid": [[k, list(v)] for k, v in sweep.grid], "perturb": sweep.perturb}  # fmt: skip


def read_rows(directory: str | Path) -> tuple[list[tuple[str, list[Any]]], list[dict[str, Any]]]:
    """The grid ((key, values) pairs) and every stored row of a sweep folder."""
    path = Path(directory) / "results.sqlite"
    if not path.is_file():
        raise SweepError(f"{directory}: no results.sqlite (run ctrsim sweep first)")
    db = sqlite3.connect(path)
    try:
        meta = json.loads(db.execute("SELECT value FROM meta WHERE key = 'sweep'").fetchone()[0])
        cur = db.execute("SELECT * FROM runs ORDER BY run_id")
        names = [d[0] for d in cur.description]
        rows = [dict(zip(names, r, strict=True)) for r in cur.fetchall()]
    except (sqlite3.Error, TypeError) as exc:
        raise SweepError(f"{directory}: not a ctrsim sweep folder ({exc})") from None
    finally:
        db.close()
    for row in rows:
        for key in ("path_length", "ranks"):
            if isinstance(row.get(key), str):
                row[key] = json.loads(row[key])
        if row.get("formation_reached") is not None:
            row["formation_reached"] = bool(row["formation_reached"])
    return [(k, v) for k, v in meta["grid"]], rows


# ---------------------------------------------------------------- running


def _specs(sweep: Sweep, done: set[int], keep_dir: str | None) -> list[RunSpec]:
    out = []
    for p in range(len(sweep.points)):
        for r in range(sweep.runs_per_point):
            run_id = p * sweep.runs_per_point + r
            if run_id not in done:
                out.append(RunSpec(sweep, run_id, p, r, keep_dir))
    return out


def _process_pool(specs: list[RunSpec], workers: int) -> Iterator[dict[str, Any]]:
    """Results as runs finish, with at most 2 runs per worker in flight (flat memory).

    On Ctrl-C (or any exit of the consumer) the runs not started are cancelled.
    """
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    pool = ProcessPoolExecutor(max_workers=workers)
    pending = iter(specs)
    running = {pool.submit(run_one, s) for s in itertools.islice(pending, 2 * workers)}
    try:
        while running:
            done, running = wait(running, return_when=FIRST_COMPLETED)
            for f in done:
                yield f.result()
                nxt = next(pending, None)
                if nxt is not None:
                    running.add(pool.submit(run_one, nxt))
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _dask_modules():
    """dask.config and the distributed names used here, or the install hint."""
    try:
        import dask.config
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise CtrsimError('--dask needs the dask extra: pip install "ctrsim[dask]"') from None
    return dask.config, Client, LocalCluster, as_completed


# A local cluster runs GIL-holding, CPU-bound tasks on as many cores: dask's own periodic
# work (statistical profiler every 10 ms, event-loop ticks every 20 ms, memory and system
# monitors, work stealing) takes cycles and the GIL from the runs. Measured on 2 cores:
# an idle cluster uses 6.4 % of a core with the defaults, 0.6 % with these.
LOCAL_CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "2s",
    "distributed.admin.system-monitor.interval": "10s",
    "distributed.admin.system-monitor.disk": False,
    "distributed.worker.memory.monitor-interval": "10s",
    "distributed.scheduler.work-stealing": False,  # tasks are queued on the scheduler
    "distributed.scheduler.worker-saturation": 2.0,  # the next task waits on the worker
    "distributed.scheduler.active-memory-manager.start": False,  # results are not kept
}
if sys.platform == "linux":
    # workers forked, as the process pool's are, so they start with numba, ctrsim and
    # the loaded kernels instead of a fresh interpreter each (~1 s per worker; spawn is
    # dask's default because fork is unsafe on macOS)
    LOCAL_CLUSTER_CONFIG["distributed.worker.multiprocessing-method"] = "fork"


def _ignore_interrupt_plugin() -> Any:
    """A dask WorkerPlugin making a local cluster's workers ignore SIGINT.

    The terminal's Ctrl-C reaches the workers too (one process group); each would print
    its asyncio runner's tracebacks while the client, interrupted as well, closes them.
    """
    import signal
    import threading

    from distributed.diagnostics.plugin import WorkerPlugin

    class IgnoreInterrupt(WorkerPlugin):
        name = "ctrsim-ignore-sigint"

        def setup(self, worker: Any) -> None:
            if threading.current_thread() is threading.main_thread():
                signal.signal(signal.SIGINT, signal.SIG_IGN)

    return IgnoreInterrupt()


def _dask(specs: list[RunSpec], workers: int, address: str) -> Iterator[dict[str, Any]]:
    dask_config, Client, LocalCluster, as_completed = _dask_modules()
    cluster = None
    if address == "local":
        with dask_config.set(LOCAL_CLUSTER_CONFIG):  # read when the processes start
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None)  # fmt: skip
        client = Client(cluster)
        client.register_plugin(_ignore_interrupt_plugin())
    else:
        client = Client(address)
    try:
        if cluster is None:  # an existing cluster: wait for a worker, size batches by it
            try:
                client.wait_for_workers(1, timeout=DASK_WAIT)
            except TimeoutError:
                raise CtrsimError(f"--dask {address}: no worker joined within {DASK_WAIT} s "
                                  "(start some with: dask worker ADDRESS)") from None  # fmt: skip
        slots = max(workers, sum(client.nthreads().values()))
        futures = client.map(run_batch, batches(specs, max(1, slots)), pure=False)
        for f in as_completed(futures):
            yield from f.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _progress_bar(done: int, total: int, started: float) -> None:
    """Runs done, rate and ETA on one stderr line."""
    elapsed = time.perf_counter() - started
    rate = done / elapsed if elapsed > 0 else 0.0
    eta = (total - done) / rate if rate > 0 else math.inf
    eta_text = f"{eta:6.0f} s" if math.isfinite(eta) else "     ? s"
    show_progress(done, total, suffix=f" runs, {rate:5.2f} runs/s, ETA {eta_text}", width=24)


def run_sweep(
    sweep: Sweep,
    out: str | Path,
    workers: int | None = None,
    dask: str | None = None,
    keep_trajectories: bool = False,
    progress: Callable[[int, int, float], None] | None = _progress_bar,
) -> tuple[int, int]:
    """Run every pending run of sweep into out; return (runs done now, runs skipped)."""
    if workers is not None and workers < 1:
        raise SweepError(f"workers = {workers} must be >= 1")
    if dask is not None:
        _dask_modules()  # the install hint before anything is written
    directory = Path(out)
    store = Store(directory, sweep)
    workers = workers or available_cores()
    try:
        done = store.done()
        keep = str(directory.resolve() / "runs") if keep_trajectories else None
        specs = _specs(sweep, done, keep)
        if specs and dask in (None, "local"):
            ensure_compiled()  # here once (in parallel), not in every worker
        rows: Iterable[dict[str, Any]]
        if dask is not None:
            rows = _dask(specs, workers, dask)
        elif workers == 1:
            rows = map(run_one, specs)
        else:
            rows = _process_pool(specs, workers)
        started = time.perf_counter()
        count = 0
        for row in rows:
            store.add(row)
            count += 1
            if progress is not None:
                progress(count, len(specs), started)
        return count, len(done)
    finally:
        store.close()


# ---------------------------------------------------------------- summaries


def summarise(
    grid: list[tuple[str, list[Any]]], rows: list[dict[str, Any]], by: list[str]
) -> list[dict[str, Any]]:
    """Per value combination of the keys in `by` (in grid order): runs, errors, rates.

    success_rate counts every run (a run that failed did not form); deadlock_rate and the
    mean time to formation are over the runs that completed.
    """
    order = {key: [json.dumps(v) for v in values] for key, values in grid}
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault(tuple(row.get(k) for k in by), []).append(row)

    def rank(item: tuple) -> list[int]:
        return [order[k].index(json.dumps(v)) if json.dumps(v) in order[k] else -1
                for k, v in zip(by, item[0], strict=True)]  # fmt: skip

    out = []
    for values, group in sorted(groups.items(), key=rank):
        ok = [r for r in group if r["status"] == "ok"]
        times = [r["time_to_formation"] for r in ok if r["time_to_formation"] is not None]
        out.append({
            **dict(zip(by, values, strict=True)),
            "runs": len(group),
            "errors": len(group) - len(ok),
            "success_rate": sum(bool(r["formation_reached"]) for r in ok) / len(group),
            "deadlock_rate": sum((r["deadlocks"] or 0) > 0 for r in ok) / len(ok) if ok else None,
            "time_to_formation_mean": float(np.mean(times)) if times else None,
        })  # fmt: skip
    return out


def format_table(table: list[dict[str, Any]]) -> str:
    """A markdown table of summarise() rows."""
    if not table:
        return "(no runs)\n"
    cols = list(table[0])

    def cell(v: Any) -> str:
        if v is None:
            return "-"
        return f"{v:.3g}" if isinstance(v, float) else str(v)

    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(cell(r[c]) for c in cols) + " |" for r in table]
    return "\n".join(lines) + "\n"
