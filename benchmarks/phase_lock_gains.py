"""The sweep behind the phase-lock law's default gains (SPEC R20): k_phi = c L_g^2 and
u_max = f L_g over a grid of c and f, on obstacle-free random starts (Theorem 1's
hypothesis, tests/test_ngon.py's draws), n = 3, 5 and 8, L_g = 10, 800 s.

Run on demand: python benchmarks/phase_lock_gains.py [--seeds 10]. Prints, per (c, f),
the median formation_time_1pct (a run never within 1 % of l counted at t_max), the share
of runs ending below 1e-3 l, the runs whose least inter-agent distance fell below
l_a - eps_a, and the runs that did not form.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import ctrsim
from ctrsim.scenario import with_overrides

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from test_ngon import random_polygon_scenario

GAINS = (0.03, 0.1, 0.2, 0.4)  # c: k_phi = c L_g^2, m/rad
OFFSETS = (0.2, 0.45, 0.49)  # f: u_max = f L_g, m
TEAMS = (3, 5, 8)


def main() -> None:
    """Print one line per (c, f)."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, default=10, help="draws per team size")
    args = parser.parse_args()
    draws = [random_polygon_scenario(n, seed) for n in TEAMS for seed in range(args.seeds)]
    print("   c     f  median-1%-time  below-1e-3-l  closer-than-bound  not-formed")
    for c in GAINS:
        for f in OFFSETS:
            times, tight, close, failed = [], 0, 0, 0
            for s in draws:
                radius = s.formation.radius
                m = ctrsim.simulate(with_overrides(s, {
                    "formation.law": "phase-lock", "formation.phase_gain": c * radius**2,
                    "formation.max_radius_offset": f * radius})).metrics()  # fmt: skip
                times.append(m["formation_time_1pct"] or s.sim.t_max)
                tight += m["final_side_error_max"] < 1e-3 * s.side
                close += m["min_interagent_distance"] < s.l_a - s.formation.eps_a
                failed += not m["formation_reached"]
            print(
                f"{c:5.2f} {f:5.2f}  {np.median(times):12.1f} s  {tight / len(draws):11.0%}  "
                f"{close:17d}  {failed:10d}"
            )


if __name__ == "__main__":
    main()
