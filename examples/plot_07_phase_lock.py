"""
Phase-lock against the paper's law
==================================

The paper's follower pursues a slot that moves at its own speed, so the last part of the
gap closes like ``2 L_g^2 / (vbar t)``. The ``phase-lock`` law (SPEC R20) lets a follower
catch its slot at constant speed by flying a slightly smaller circle when behind and a
larger one when ahead; the leader is unchanged. On ``paper-fig1`` both laws run the same
phase 1; the figure shows the largest side error of the polygon over time, against
the 5 % tolerance and the 1 % of ``l`` that ``formation_time_1pct`` dates.
"""

import matplotlib.pyplot as plt
import numpy as np

import ctrsim
from ctrsim.results.metrics import side_errors
from ctrsim.scenario import with_overrides

base = ctrsim.load_scenario("paper-fig1")
fig, ax = plt.subplots(figsize=(8, 4.5))
for law in ("paper", "phase-lock"):
    result = ctrsim.simulate(with_overrides(base, {"formation.law": law}))
    m = result.metrics()
    target = np.asarray(base.target.position)
    formed = result.phase.min(axis=1) == 2  # every agent in phase 2
    err = side_errors(result.positions, target, base.side).max(axis=1)  # (T,), m
    ax.semilogy(result.t[formed], err[formed], label=f"{law}: t_f = {m['time_to_formation']} s")
    final = m["final_side_error_max"]
    print(f"{law}: formation at {m['time_to_formation']} s, 1 % time "
          f"{m['formation_time_1pct']} s, final side error {final:.4f} m")  # fmt: skip
ax.axhline(base.sim.formation_tol * base.side, color="gray", ls="--", label="5 % of l")
ax.axhline(0.01 * base.side, color="gray", ls=":", label="1 % of l")
ax.set_xlabel("t [s]")
ax.set_ylabel("largest side error [m]")
ax.set_title("paper-fig1: the paper's law and phase-lock, once all agents are in phase 2")
ax.legend()
