"""Sweep benchmark: parallel efficiency, per-run overhead, dask against the process pool.

Run on demand: python benchmarks/bench_sweep.py [--runs 200] [--t-max 300]
Generated 200 x 200 scenarios; needs the dask extra for the dask line.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ctrsim.engine.simulate import simulate
from ctrsim.sweep import build_scenario, run_seed, run_sweep, sweep_from_dict


def make_sweep(runs: int, t_max: float):
    """runs generated scenarios: one grid point, `runs` repetitions."""
    return sweep_from_dict({"runs_per_point": runs, "seed": 1,
                            "generator": {"t_max": t_max, "obstacle_density": 0.1}})  # fmt: skip


def bare_time(sweep) -> float:
    """Seconds to build and simulate every run in this process, with no sweep machinery."""
    started = time.perf_counter()
    for rep in range(sweep.runs_per_point):
        rng = np.random.default_rng(run_seed(sweep, 0, rep))
        simulate(build_scenario(sweep, sweep.points[0], rng)).metrics()
    return time.perf_counter() - started


def sweep_time(sweep, **kwargs) -> float:
    """Seconds for run_sweep into a fresh folder."""
    with tempfile.TemporaryDirectory() as folder:
        started = time.perf_counter()
        run_sweep(sweep, Path(folder) / "out", progress=None, **kwargs)
        return time.perf_counter() - started


def cli_time(runs: int, t_max: float, *args: str) -> float:
    """Seconds for `ctrsim sweep` in a fresh process (both cold, as a user runs it)."""
    text = (f"runs_per_point = {runs}\nseed = 1\n[generator]\nt_max = {t_max}\n"
            "obstacle_density = 0.1\n")  # fmt: skip
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "sweep.toml"
        path.write_text(text)
        command = [sys.executable, "-m", "ctrsim", "sweep", str(path), "--out",
                   str(Path(folder) / "out"), *args]  # fmt: skip
        started = time.perf_counter()
        subprocess.run(command, check=True, capture_output=True)
        return time.perf_counter() - started


def main() -> None:
    """Print the figures and the ratios against the targets."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--t-max", type=float, default=300.0)
    args = parser.parse_args()
    sweep = make_sweep(args.runs, args.t_max)
    bare_time(make_sweep(2, 10.0))  # load the compiled kernels before timing
    bare = bare_time(sweep)
    one = sweep_time(sweep, workers=1)
    two = sweep_time(sweep, workers=2)
    print(f"{args.runs} generated 200 x 200 runs, t_max = {args.t_max:g} s, "
          f"{os.cpu_count()} CPUs")  # fmt: skip
    print(f"bare simulate loop        {bare:8.2f} s   {bare / args.runs * 1e3:7.1f} ms/run")
    print(f"sweep, 1 worker           {one:8.2f} s   overhead {100 * (one / bare - 1):+5.1f} %"
          "  (target < 5 %)")  # fmt: skip
    print(f"sweep, 2 workers          {two:8.2f} s   parallel efficiency "
          f"{100 * one / (2 * two):5.1f} %  (target >= 85 %)")  # fmt: skip
    try:
        import distributed  # noqa: F401
    except ImportError:
        print('dask LocalCluster         skipped: pip install "ctrsim[dask]"')
        return
    dask = sweep_time(sweep, workers=2, dask="local")
    print(f"dask LocalCluster, 2      {dask:8.2f} s   {100 * (dask / two - 1):+5.1f} % against "
          "the process pool  (target within 15 %)")  # fmt: skip
    pool_cli = cli_time(args.runs, args.t_max, "--workers", "2")
    dask_cli = cli_time(args.runs, args.t_max, "--workers", "2", "--dask", "local")
    print(f"ctrsim sweep from a shell {pool_cli:8.2f} s; --dask local {dask_cli:6.2f} s   "
          f"{100 * (dask_cli / pool_cli - 1):+5.1f} %  (both start cold)")  # fmt: skip


if __name__ == "__main__":
    main()
