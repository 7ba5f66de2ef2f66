"""Large-map benchmark (issue 29): a generated 1000 x 1000 world (8 % obstacles), n = 25
agents, 10,000 steps, grid plans. Prints the wall time (the fastest of --repeats runs in
each of --rounds fresh processes, after one untimed), the stage shares and the fresh
searches; with --baseline TREE (a checkout of another version, `git worktree add ../old
REV`) the same runs of TREE/src alternate with these, and the ratio of the wall times
and whether the trajectories and events agree bit for bit are printed.

Run on demand: python benchmarks/bench_large.py [--agents N] [--seed S] [--baseline TREE]
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from bench_sim import alternate  # the same fresh processes, alternating with a baseline

# builds the world of argv[1] agents from seed argv[2], runs it argv[3] times after one
# short untimed run (kernels loaded); prints the fastest run's figures and a digest
CHILD = """
import hashlib, json, sys, time
import numpy as np
import ctrsim
from ctrsim.generate import random_scenario
from ctrsim.planning import Planner
from ctrsim.scenario import with_overrides
n, seed, repeats = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
s = random_scenario(np.random.default_rng(seed), size=(1000.0, 1000.0), n_agents=n,
                    obstacle_density=0.08, t_max=1000.0)
ctrsim.simulate(with_overrides(s, {"sim.t_max": 1.0}))
fresh = [0]
plan = Planner.plan
def counted(*args, **kwargs):
    fresh[0] += 1
    return plan(*args, **kwargs)
Planner.plan = counted
best = None
for _ in range(repeats):
    fresh[0] = 0
    began = time.perf_counter()
    r = ctrsim.simulate(s)
    wall = time.perf_counter() - began
    if best is None or wall < best[0]:
        best = (wall, r, fresh[0])
wall, r, searches = best
events = json.dumps([json.loads(e.to_json()) for e in r.events]).encode()
digest = hashlib.sha256(np.ascontiguousarray(r.positions).tobytes() + events).hexdigest()
print(json.dumps({"wall": wall, "timings": r.timings, "searches": searches,
                  "replans": sum(e.kind == "replan" for e in r.events),
                  "digest": digest[:16]}))
"""


def report(label: str, r: dict) -> str:
    """One line of figures of a CHILD's result."""
    shares = ", ".join(f"{k} {100 * v / r['wall']:4.1f} %" for k, v in r["timings"].items())
    return (f"{label} {r['wall']:7.3f} s  {r['replans']} replans, {r['searches']} fresh "
            f"searches  [{shares}]  digest {r['digest']}")  # fmt: skip


def main() -> None:
    """Print the large-map figures, and the ratio against a baseline tree."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--agents", type=int, default=25)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=1, help="runs timed in each process")
    parser.add_argument("--rounds", type=int, default=3,
                        help="processes on each side, alternating with the baseline's")  # fmt: skip
    parser.add_argument("--baseline", type=Path, metavar="TREE")
    args = parser.parse_args()
    print(f"{os.cpu_count()} CPUs, Python {sys.version.split()[0]}; 1000 x 1000, "
          f"{args.agents} agents, 10,000 steps, seed {args.seed}")  # fmt: skip
    argv = [str(args.agents), str(args.seed), str(args.repeats)]
    best, base = alternate(CHILD, argv, args.baseline, args.rounds)
    print(report("this tree", best))
    if base is not None:
        same = "identical" if base["digest"] == best["digest"] else "DIFFERENT"
        print(report("baseline ", base))
        print(f"ratio {best['wall'] / base['wall']:.3f}x the baseline's wall time (target "
              f"<= 0.5x); results {same}")  # fmt: skip


if __name__ == "__main__":
    main()
