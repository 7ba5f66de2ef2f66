"""
Imperfect sensing
=================

SPEC R22 relaxes the paper's perfect sensing: Gaussian noise on the other agents'
positions as sensed and on each agent's estimate of its own, and missed obstacle cells
and agents. Every draw comes from ``sim.seed``, so a noisy run is reproducible. Here
``paper-fig1`` with 0.3 m of noise on both kinds of position and 10 % of missed
cells and agents, against the clean run: the laws steer on what each agent believes, so
the true errors of the polygon stay of the order of the noise.
"""

import matplotlib.pyplot as plt
import numpy as np

import ctrsim
from ctrsim.results.metrics import radius_errors
from ctrsim.scenario import with_overrides

base = ctrsim.load_scenario("paper-fig1")
noisy = {
    "sensing.position_noise": 0.3,
    "sensing.own_position_noise": 0.3,
    "sensing.miss_probability": 0.1,
    "sensing.agent_miss_probability": 0.1,
}
fig, ax = plt.subplots(figsize=(8, 4.5))
for label, overrides in (("perfect sensing", {}), ("noisy sensing", noisy)):
    result = ctrsim.simulate(with_overrides(base, overrides))
    m = result.metrics()
    target = np.asarray(base.target.position)
    err = radius_errors(result.positions, target, base.formation.radius).max(axis=1)  # (T,), m
    ax.plot(result.t, err, label=f"{label}: formation {m['formation_reached']}")
    print(f"{label}: formation {m['formation_reached']}, final radius error "
          f"{m['final_radius_error_max']:.3f} m, least distance "
          f"{m['min_interagent_distance']:.2f} m")  # fmt: skip
ax.axhline(base.sim.formation_tol * base.formation.radius, color="gray", ls="--",
           label="tolerance 5 % of L_g")  # fmt: skip
ax.set_ylim(0, 5)
ax.set_xlabel("t [s]")
ax.set_ylabel("largest radius error [m]")
ax.legend()
