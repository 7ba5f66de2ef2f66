"""
Stepping a ``Simulation`` with a custom policy
==============================================

:class:`ctrsim.Simulation` runs one step (SPEC R15) at a time. ``step(commands)``
replaces the law of the agents it names, for that step, with a direction the vehicle
model then follows; the others fly their law. Here agent 0 ignores its planner for the
first 60 s and flies a slow weave (a heading in radians, counter-clockwise from +x),
then hands back to the scheme; the run is shortened to 400 s (``sim.t_max``).

``law_commands()`` gives what each law would command for the next step without
changing the run, so a policy can start from the law and deviate.
"""

import math

import matplotlib.pyplot as plt
import numpy as np

import ctrsim
from ctrsim.scenario import with_overrides

scenario = with_overrides(ctrsim.load_scenario("paper-fig1"), {"sim.t_max": 400.0})
sim = ctrsim.Simulation(scenario)
while sim.t < 60.0:
    law = sim.law_commands()[0]  # agent 0's law: a unit vector (ux, uy)
    weave = 0.6 * math.sin(sim.t / 5.0)  # rad, around the law's own heading
    sim.step({0: math.atan2(law[1], law[0]) + weave})
sim.run()  # the rest on the laws
result = sim.result()
plain = ctrsim.simulate(scenario)
print(f"with the weave: formation at {result.metrics()['time_to_formation']} s; "
      f"without: {plain.metrics()['time_to_formation']} s")  # fmt: skip

fig, ax = plt.subplots(figsize=(6, 6))
for run, style in ((plain, ":"), (result, "-")):
    for i in range(scenario.n_agents):
        ax.plot(run.positions[:, i, 0], run.positions[:, i, 1], style, lw=1, color=f"C{i}")
early = result.t <= 60.0
ax.plot(result.positions[early, 0, 0], result.positions[early, 0, 1], color="C0", lw=3,
        label="agent 0 on the custom policy (t <= 60 s)")  # fmt: skip
ax.plot(*np.asarray(scenario.target.position), "k*", ms=12, label="target")
ax.set_aspect("equal")
ax.set_xlabel("x [m]")
ax.set_ylabel("y [m]")
ax.set_title("paper-fig1: dotted, every agent on its law")
ax.legend(loc="lower right", fontsize=8)
