"""Running a sweep: one run, batches, a process pool or dask, progress, resume."""

from __future__ import annotations

import itertools
import math
import multiprocessing
import os
import sys
import time
import warnings
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..engine.processes import end_with_parent
from ..engine.warmup import available_cores, ensure_compiled
from ..errors import CtrsimError, ScenarioWarning
from ..extras import require
from ..terminal import show_progress
from .spec import Sweep, SweepError, build_scenario, run_seed
from .store import Store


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
    from ..engine.simulate import simulate

    point = spec.sweep.points[spec.point]
    seq = run_seed(spec.sweep, spec.point, spec.rep)
    row: dict[str, Any] = {"run_id": spec.run_id, "point": spec.point, "rep": spec.rep,
                           "seed": f"{seq.entropy}:{':'.join(map(str, seq.spawn_key))}",
                           **point}  # fmt: skip
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ScenarioWarning)
            s = build_scenario(spec.sweep, point, np.random.default_rng(seq))
        row["warnings"] = " | ".join(str(w.message) for w in caught) or None
        result = simulate(s)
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

    context = multiprocessing.get_context()
    forked = context.get_start_method() == "fork"  # else a fork server's or spawned child
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=end_with_parent,
                               initargs=(os.getpid() if forked else 0,))  # fmt: skip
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
    distributed = require("distributed", "dask", "--dask")
    config = require("dask.config", "dask", "--dask")
    return config, distributed.Client, distributed.LocalCluster, distributed.as_completed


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


def _quiet_workers_plugin() -> Any:
    """A dask WorkerPlugin for a local cluster's workers: they ignore SIGINT, and a worker
    that is closing does not log the heartbeat its closing cut short.

    The terminal's Ctrl-C reaches the workers too (one process group); each would print
    its asyncio runner's tracebacks while the client, interrupted as well, closes them.
    A heartbeat in flight while the cluster closes fails with CommClosedError, which the
    worker logs with a traceback although nothing is wrong, and a task the client
    cancelled ends with CancelledError, which its state machine logs as a warning.
    """
    import logging
    import signal
    import threading

    from distributed.core import Status
    from distributed.diagnostics.plugin import WorkerPlugin

    class QuietWorkers(WorkerPlugin):
        name = "ctrsim-quiet-workers"

        def setup(self, worker: Any) -> None:
            if threading.current_thread() is threading.main_thread():
                signal.signal(signal.SIGINT, signal.SIG_IGN)

            def open_or_other(record: logging.LogRecord) -> bool:
                closing = worker.status in (Status.closing, Status.closed)
                return not (closing and "during heartbeat" in record.getMessage())

            def not_cancelled(record: logging.LogRecord) -> bool:  # a task the client gave up
                return "ended with CancelledError" not in record.getMessage()

            logging.getLogger("distributed.worker").addFilter(open_or_other)
            logging.getLogger("distributed.worker.state_machine").addFilter(not_cancelled)

    return QuietWorkers()


def _dask(specs: list[RunSpec], workers: int, address: str) -> Iterator[dict[str, Any]]:
    dask_config, Client, LocalCluster, as_completed = _dask_modules()
    cluster = None
    if address == "local":
        with dask_config.set(LOCAL_CLUSTER_CONFIG):  # read when the processes start
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None)  # fmt: skip
        client = Client(cluster)
        client.register_plugin(_quiet_workers_plugin())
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
    """Run every pending run of sweep into the folder out (out/results.sqlite, a row per
    run as it finishes), skipping the runs stored already: the same call resumes, or
    grows, a sweep. workers: processes (default all CPUs; 1 runs in this process); dask:
    "local" or a scheduler address (the dask extra); keep_trajectories: each run's folder
    under out/runs/; progress(done, total, started) after each run, None for none.
    Returns (runs done now, runs stored already); raises SweepError for a bad workers or
    a folder that holds another sweep.

    Examples
    --------
    >>> import tempfile
    >>> from ctrsim.sweep import run_sweep, sweep_from_dict
    >>> sweep = sweep_from_dict({"scenario": "paper-fig1", "runs_per_point": 1, "seed": 0,
    ...                          "grid": {"sim.t_max": [20.0, 40.0]}})
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     first = run_sweep(sweep, tmp, workers=1, progress=None)
    ...     again = run_sweep(sweep, tmp, workers=1, progress=None)  # nothing left to run
    >>> first, again
    ((2, 0), (0, 2))
    """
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
