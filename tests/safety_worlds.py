"""Safety over random valid worlds: no step inside an obstacle, no error, agents apart.

The property test (tests/test_safety.py) runs a few dozen of these worlds in CI; run the
long version on demand, resumable (the results are a sweep folder):

    python tests/safety_worlds.py --worlds 10000 --workers 2 --out /tmp/safety

It prints, per team size, how many runs broke each invariant and how often the least
inter-agent distance fell below l_a - eps_a (Lemma 2's bound, which the paper's phase-2
law does not always keep for n > 3, SPEC R5).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import defaultdict
from typing import Any

from ctrsim.sweep import Sweep, read_rows, run_sweep, sweep_from_dict

MIN_SEPARATION = 0.5  # m: two agents never come closer than this
TEAMS = (3, 4, 6)
DENSITIES = (0.05, 0.15, 0.25)
RADIUS = 10.0  # L_g of every world


def safety_sweep(worlds: int, t_max: float = 600.0, seed: int = 2026) -> Sweep:
    """Generated 200 x 200 worlds over team sizes, obstacle densities, memory modes and
    replan policies: at least `worlds` runs, as many per combination."""
    points = len(TEAMS) * len(DENSITIES) * 4
    return sweep_from_dict({
        "name": "safety-worlds", "seed": seed, "runs_per_point": max(1, math.ceil(worlds / points)),
        "generator": {"t_max": t_max, "radius": RADIUS},
        "grid": {"generator.n_agents": list(TEAMS),
                 "generator.obstacle_density": list(DENSITIES),
                 "sim.memory": ["none", "static"], "sim.replan": ["on-change", "on-conflict"]},
    })  # fmt: skip


def least_formation_distance(n: int) -> float:
    """l_a - eps_a for n agents on the circle of RADIUS, eps_a the generator's min(2, l/4)."""
    side = 2.0 * RADIUS * math.sin(math.pi / n)
    eps_a = min(2.0, side / 4.0)
    return side / 2.0 - 2.0 * eps_a


def broken(row: dict[str, Any]) -> list[str]:
    """The safety invariants one stored run breaks (empty when it keeps them all)."""
    out = []
    if row["status"] != "ok":
        out.append(f"status {row['status']}: {row['error']}")
    elif row["steps_inside_obstacle"] != 0:
        out.append(f"{row['steps_inside_obstacle']} steps inside an obstacle")
    elif not row["min_interagent_distance"] > MIN_SEPARATION:
        out.append(f"agents {row['min_interagent_distance']:.3f} m apart")
    return out


def summary(rows: list[dict[str, Any]]) -> list[str]:
    """Lines of figures per team size: runs, broken invariants, formation rate, and the
    share of runs whose least inter-agent distance fell below l_a - eps_a."""
    by_team: dict[int, list[dict[str, Any]]] = defaultdict(list)
    for row in rows:
        by_team[int(row["generator.n_agents"])].append(row)
    lines = ["n  runs  errors  inside  closer-0.5m  formed  below-l_a-eps_a  least-distance"]
    for n, group in sorted(by_team.items()):
        ok = [r for r in group if r["status"] == "ok"]
        bound = least_formation_distance(n)
        below = sum(r["min_interagent_distance"] < bound for r in ok)
        least = min((r["min_interagent_distance"] for r in ok), default=math.nan)
        lines.append(
            f"{n}  {len(group):4d}  {len(group) - len(ok):6d}  "
            f"{sum(r['steps_inside_obstacle'] > 0 for r in ok):6d}  "
            f"{sum(not r['min_interagent_distance'] > MIN_SEPARATION for r in ok):11d}  "
            f"{sum(bool(r['formation_reached']) for r in ok) / max(len(ok), 1):6.1%}  "
            f"{below:5d} ({below / max(len(ok), 1):5.1%}) < {bound:.2f}  {least:12.3f}"
        )
    return lines


def main(argv: list[str] | None = None) -> int:
    """Run (or resume) the sweep, print the figures; exit 1 if any invariant broke."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", type=int, default=10_000)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--t-max", type=float, default=600.0)
    ap.add_argument("--out", required=True, help="sweep folder (resumed if it exists)")
    args = ap.parse_args(argv)
    run_sweep(safety_sweep(args.worlds, args.t_max), args.out, workers=args.workers)
    _, rows = read_rows(args.out)
    print("\n".join(summary(rows)))
    bad = [(r["run_id"], b) for r in rows for b in broken(r)]
    for run_id, what in bad[:20]:
        print(f"run {run_id}: {what}")
    print(f"{len(rows)} runs, {len(bad)} broke an invariant")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
