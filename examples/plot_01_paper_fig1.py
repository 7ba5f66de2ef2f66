"""
The paper's Fig. 1: three UAVs around obstacles to a triangle
==============================================================

``paper-fig1`` is modelled on the paper's Fig. 1: a 200 m x 200 m area, the target at
(150, 150), three corner starts whose straight lines to the target are each cut by an
obstacle or the no-fly zone. Every agent plans with A* on its own sensed map, the ranks
are given in order of arrival in ``B(p_g, D)``, and the team holds the triangle.

The full run (800 s simulated, 8,000 steps) takes a fraction of a second once the
kernels are compiled.
"""

import ctrsim
from ctrsim.viz.plot import trajectory_figure

scenario = ctrsim.load_scenario("paper-fig1")
result = ctrsim.simulate(scenario)
metrics = result.metrics()
print(f"formation reached: {metrics['formation_reached']} at t = {metrics['time_to_formation']} s")
print(f"least inter-agent distance {metrics['min_interagent_distance']:.2f} m")
print(f"ranks {metrics['ranks']}")

fig = trajectory_figure(result)
