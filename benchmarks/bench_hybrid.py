"""Hybrid A* benchmark (SPEC R25): plan times against the grid A* on the same maps and
endpoints, and bench-fig1 flown by fixed-wings with hybrid plans against the point
model's grid plans, measured in the same run.

Run on demand: python benchmarks/bench_hybrid.py [--maps 20] [--repeats 5] [--runs 3]

Plans: maps of 200 x 200 cells of 1 m (random rectangles covering 10 % and 20 %, each
grown by a gray margin of 3 cells, as an agent's map colours them), a start in one
corner and the goal ball (D = 5 m) in the other; the grid A* of the same colours (R4-R5:
A* and Algorithm 1) from the start's cell to the goal's. Targets: median hybrid plan
time at most 20 ms and at most 5x the grid's.

bench-fig1: the project's copy of the benchmark scenario (benchmarks/bench-fig1.toml) as
given (the point model), and with fixed-wings of R_min = 3 m and hybrid planning; the
best of --runs wall times each, alternating. Target: at most 3x.
"""

from __future__ import annotations

import argparse
import math
import statistics
from pathlib import Path

import numpy as np
from scipy.ndimage import binary_dilation

import ctrsim
from bench_planner import random_rectangles, timed
from ctrsim.geometry import BLACK, GRAY
from ctrsim.planning.hybrid import HybridWorkspace
from ctrsim.planning.plan import Planner
from ctrsim.scenario import with_overrides

HERE = Path(__file__).parent
FIG1 = HERE / "bench-fig1.toml"
N, MARGIN, D, R_PLAN = 200, 3, 5.0, 3.0


def coloured_map(seed: int, density: float = 0.2) -> np.ndarray:
    """An N x N map: bench_planner's random black rectangles covering about density of
    it, a gray margin of MARGIN cells around them, the corners' 8 x 8 cells left white."""
    black = random_rectangles(N, density, seed)
    near = binary_dilation(black, np.ones((2 * MARGIN + 1, 2 * MARGIN + 1), bool))
    colour = np.where(black, BLACK, np.where(near, GRAY, 0)).astype(np.uint8)
    colour[:8, :8] = 0
    colour[-8:, -8:] = 0
    return colour


def bench_plans(maps: int, repeats: int, density: float) -> None:
    """Per map (black rectangles covering density of it): the hybrid and the grid plan
    times (ms), their ratio and lengths (m)."""
    goal = np.array([N - 4.5, N - 4.5])
    world = np.array([0.0, 0.0, 1.0, *goal, D])
    conf = np.array([*world, 1.5 * math.sqrt(2.0), 1.0 / R_PLAN, 72, 3])
    hybrid, grid = HybridWorkspace((N, N), 72), Planner((N, N), world, (N - 5, N - 5))
    start = np.array([3.5, 3.5, math.pi / 4])
    hybrid.search(coloured_map(0), conf, start)  # compile or load the kernels
    grid.plan(coloured_map(0), (3, 3))
    ours, ratios = [], []
    print(f"{'map':>4} {'hybrid ms':>10} {'grid ms':>8} {'ratio':>6} {'hybrid m':>9} {'grid m':>7}")
    for seed in range(maps):
        colour = coloured_map(seed, density)
        h_ms, path = timed(lambda c=colour: hybrid.search(c, conf, start), repeats)
        g_ms, plan = timed(lambda c=colour: grid.plan(c, (3, 3)), repeats)
        if path is None or plan is None:
            print(f"{seed:4d}  no path (hybrid {path is not None}, grid {plan is not None})")
            continue
        grid_m = float(np.hypot(*np.diff(plan.targets, axis=0).T).sum())
        ours.append(h_ms)
        ratios.append(h_ms / g_ms)
        print(f"{seed:4d} {h_ms:10.2f} {g_ms:8.2f} {h_ms / g_ms:6.1f} {path[:, 4].sum():9.1f} "
              f"{grid_m:7.1f}")  # fmt: skip
    print(f"median hybrid plan {statistics.median(ours):.2f} ms (target <= 20 ms), median "
          f"ratio to the grid A* {statistics.median(ratios):.1f}x (target <= 5x)")  # fmt: skip


def bench_fig1(runs: int) -> None:
    """bench-fig1: the point model against fixed-wings with hybrid plans (best of runs)."""
    point = ctrsim.load_scenario(FIG1)
    wing = with_overrides(point, {"vehicle.model": "fixed-wing", "vehicle.min_turn_radius": 3.0,
                                  "planning.method": "hybrid"})  # fmt: skip
    ctrsim.simulate(with_overrides(wing, {"sim.t_max": 1.0}))  # compile or load the kernels
    best = {"point": math.inf, "hybrid": math.inf}
    plans = {}
    for _ in range(runs):
        for name, s in (("point", point), ("hybrid", wing)):
            r = ctrsim.simulate(s)
            best[name] = min(best[name], r.wall_time)
            plans[name] = r.metrics()["replans"]
    ratio = best["hybrid"] / best["point"]
    print(f"bench-fig1 point model, grid plans {best['point']:7.3f} s ({plans['point']} plans); "
          f"fixed-wing R_min 3 m, hybrid plans {best['hybrid']:7.3f} s ({plans['hybrid']} "
          f"plans): {ratio:.1f}x (target <= 3x)")  # fmt: skip


def main() -> None:
    """Run both parts and print their figures."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--maps", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--density", type=float, nargs="+", default=[0.1, 0.2])
    args = parser.parse_args()
    for density in args.density:
        print(f"maps with {density:.0%} black, a margin of {MARGIN} cells around it:")
        bench_plans(args.maps, args.repeats, density)
    bench_fig1(args.runs)


if __name__ == "__main__":
    main()
