"""Simulation benchmark: bench-fig1 (both replan policies) against the reference engine,
bench-swarm (20 agents, 1000 x 1000 cells), and the numba compile cost.

Run on demand: python benchmarks/bench_sim.py [--fig1 PATH] [--no-reference] [--no-swarm]
The reference engine (plain-Python A*, whole-map recolouring) runs in the same process
so the speed-up ratios compare like with like.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import ctrsim
from ctrsim.scenario import with_overrides

HERE = Path(__file__).resolve().parent
FIG1 = HERE.parent.parent / "shared" / "bench" / "bench-fig1.toml"

CHILD = """
import json, resource, sys, time
import ctrsim
s = ctrsim.load_scenario(sys.argv[1])
if len(sys.argv) > 2:
    s = ctrsim.scenario.with_overrides(s, {"sim.t_max": float(sys.argv[2])})
began = time.perf_counter()
r = ctrsim.simulate(s)
wall = time.perf_counter() - began
m = r.metrics()
print(json.dumps({"wall": wall, "replans": m["replans"], "steps": m["steps"],
                  "agents": s.n_agents, "timings": r.timings, "formation": m["formation_reached"],
                  "maxrss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def shares(timings: dict[str, float], wall: float) -> str:
    """Percent of the wall time in sensing, planning and laws."""
    return ", ".join(f"{k} {100 * v / wall:4.1f} %" for k, v in timings.items())


def timed_runs(scenario, repeats: int, engine: str = "compiled"):
    """Median wall time and the last result of repeated runs."""
    walls, result = [], None
    for _ in range(repeats):
        began = time.perf_counter()
        result = ctrsim.simulate(scenario, engine=engine)
        walls.append(time.perf_counter() - began)
    return statistics.median(walls), result


def child(scenario: str, *args: str, env: dict | None = None) -> dict:
    """Run CHILD in a fresh process (for peak memory and compile time)."""
    out = subprocess.run([sys.executable, "-c", CHILD, scenario, *args], capture_output=True,
                         text=True, check=True, env=env)  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def bench_fig1(path: Path, reference: bool, repeats: int) -> None:
    """bench-fig1 with both policies, compiled against reference."""
    base = ctrsim.load_scenario(path)
    targets = {"on-change": 50, "on-conflict": 200}
    for policy, target in targets.items():
        s = with_overrides(base, {"sim.replan": policy})
        wall, r = timed_runs(s, repeats)
        m = r.metrics()
        agent_steps = m["steps"] * s.n_agents
        print(
            f"bench-fig1 {policy:11s} compiled  {wall:7.2f} s  {agent_steps / wall:9.0f} "
            f"agent-steps/s  {m['replans']:5d} replans  [{shares(r.timings, r.wall_time)}]"
        )
        if reference:
            ref_wall, ref = timed_runs(s, 1, engine="reference")
            same = ref.positions.tobytes() == r.positions.tobytes()
            print(
                f"bench-fig1 {policy:11s} reference {ref_wall:7.2f} s  speed-up "
                f"{ref_wall / wall:6.1f}x (target >= {target}x); identical trajectory: {same}"
            )


def bench_swarm() -> None:
    """bench-swarm in a fresh process: wall, throughput, shares and peak memory."""
    r = child(str(HERE / "bench-swarm.toml"))
    agent_steps = r["steps"] * r["agents"]
    print(f"bench-swarm 20 agents  {r['wall']:7.2f} s (target < 60 s)  "
          f"{agent_steps / r['wall']:9.0f} agent-steps/s  {r['replans']} replans  "
          f"[{shares(r['timings'], r['wall'])}]  peak RSS {r['maxrss_mib']:.0f} MiB "
          f"(target < 1024); formation reached: {r['formation']}")  # fmt: skip


def _loop_cached(cache: str, timeout: float = 120.0) -> float:
    """Seconds until numba's cache in folder cache holds the step loop kernel."""
    began = time.perf_counter()
    while not list(Path(cache).rglob("stepper.run_steps-*.nbi")):
        if time.perf_counter() - began > timeout:
            return float("nan")
        time.sleep(0.05)
    return time.perf_counter() - began


def bench_compile() -> None:
    """First run with an empty numba cache (parallel, then in one process), then cached."""
    cold, loop = {}, 0.0
    for parallel in ("1", "0"):
        with tempfile.TemporaryDirectory() as cache:
            env = {**os.environ, "NUMBA_CACHE_DIR": cache, "CTRSIM_PARALLEL_COMPILE": parallel}
            began = time.perf_counter()
            child("pocket", "1.0", env=env)
            cold[parallel] = time.perf_counter() - began
            if parallel == "1":  # the step loop kernel, compiled by a helper meanwhile
                loop = cold[parallel] + _loop_cached(cache)
            began = time.perf_counter()
            child("pocket", "1.0", env=env)
            warm = time.perf_counter() - began
    print(
        f"first run, empty numba cache {cold['1']:6.2f} s (target < 10 s; the step loop "
        f"kernel cached {loop:.2f} s after the start; in one process {cold['0']:.2f} s); "
        f"cached {warm:6.2f} s (all include starting Python and importing)"
    )


def main() -> None:
    """Print every figure of the speed issue."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--fig1", type=Path, default=FIG1, help="path to bench-fig1.toml")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--no-reference", action="store_true")
    parser.add_argument("--no-swarm", action="store_true")
    args = parser.parse_args()
    print(f"{os.cpu_count()} CPUs, Python {sys.version.split()[0]}")
    bench_compile()
    ctrsim.simulate(with_overrides(ctrsim.load_scenario("pocket"), {"sim.t_max": 1.0}))
    bench_fig1(args.fig1, not args.no_reference, args.repeats)
    if not args.no_swarm:
        bench_swarm()


if __name__ == "__main__":
    main()
