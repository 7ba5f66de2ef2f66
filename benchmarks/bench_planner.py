"""A* benchmark: ctrsim's planner against nano-astar (C++) and networkx, equal costs asserted.

Run on demand: python benchmarks/bench_planner.py [--seeds N] [--sizes 200 1000]
Needs the bench extra: pip install ".[bench]".
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from ctrsim.planning import astar


def random_rectangles(n: int, density: float, seed: int) -> np.ndarray:
    """An n x n bool grid with about `density` of its cells covered by random rectangles."""
    rng = np.random.default_rng(seed)
    grid = np.zeros((n, n), bool)
    while grid.mean() < density:
        w, h = rng.integers(max(2, n // 100), max(3, n // 12), size=2)
        i, j = rng.integers(0, n - 1, size=2)
        grid[i : i + w, j : j + h] = True
    grid[:3, :3] = False
    grid[-3:, -3:] = False
    return grid


def path_cost(path) -> float:
    """Length of a cell path with unit and sqrt(2) steps."""
    p = np.asarray(path, np.int64)
    steps = np.abs(np.diff(p, axis=0)).sum(axis=1)
    return float(np.count_nonzero(steps == 1) + math.sqrt(2) * np.count_nonzero(steps == 2))


def networkx_cost(grid: np.ndarray, start, goal) -> float:
    """Reference cost from networkx on the same graph (no corner cutting)."""
    import networkx as nx

    free = ~grid
    g = nx.Graph()
    n, m = grid.shape
    for i in range(n):
        for j in range(m):
            if not free[i, j]:
                continue
            for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
                a, b = i + di, j + dj
                if not (0 <= a < n and 0 <= b < m) or not free[a, b]:
                    continue
                if di and dj and not (free[a, j] and free[i, b]):
                    continue
                g.add_edge((i, j), (a, b), weight=math.sqrt(2) if di and dj else 1.0)
    return float(nx.astar_path_length(g, start, goal, weight="weight"))


def timed(fn, repeats: int) -> tuple[float, object]:
    """Median wall time in ms of fn() over repeats, and its last result."""
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times), out


def main() -> None:
    """Print median times, the ratio to nano-astar and check equal costs."""
    import nano_astar

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sizes", type=int, nargs="+", default=[200, 1000])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--density", type=float, default=0.2)
    parser.add_argument("--networkx-max", type=int, default=200, help="largest size for networkx")
    args = parser.parse_args()
    astar(np.zeros((4, 4), bool), (0, 0), (3, 3))  # compile or load the cached kernel
    print(f"{'size':>6} {'seed':>4} {'ctrsim ms':>10} {'nano ms':>8} {'ratio':>6} {'cost':>10}  nx")
    for n in args.sizes:
        ratios = []
        for seed in range(args.seeds):
            grid = random_rectangles(n, args.density, seed)
            start, goal = (0, 0), (n - 1, n - 1)
            ours_ms, ours = timed(lambda g=grid, s=start, e=goal: astar(g, s, e), args.repeats)
            u8 = grid.view(np.uint8)
            nano_ms, theirs = timed(
                lambda u=u8, s=start, e=goal: nano_astar.astar(u, s, e), args.repeats
            )
            if ours is None or theirs is None:
                assert ours is None and theirs is None, "reachability differs"
                print(f"{n:6d} {seed:4d}  unreachable on both")
                continue
            cost = path_cost(ours)
            assert abs(cost - float(theirs[1])) < 1e-6, (cost, theirs[1])
            nx_note = ""
            if n <= args.networkx_max:
                nx_cost = networkx_cost(grid, start, goal)
                assert abs(cost - nx_cost) < 1e-6, (cost, nx_cost)
                nx_note = "equal"
            ratios.append(ours_ms / nano_ms)
            print(f"{n:6d} {seed:4d} {ours_ms:10.2f} {nano_ms:8.2f} {ours_ms / nano_ms:6.2f}"
                  f" {cost:10.3f}  {nx_note}")  # fmt: skip
        if ratios:
            print(f"{n:6d}  median ratio ctrsim / nano-astar = {statistics.median(ratios):.2f}")


if __name__ == "__main__":
    main()
