"""
The paper's Fig. 3: the formation in 3D
=======================================

``paper-fig3`` (the paper's Section VI) is the ``paper-fig2`` layout with the agents
starting at altitudes 30, 60 and 90 m and meeting in the plane ``z = z_d = 50`` m. Each
flies phase 1 at its own altitude, planning in 2D, and climbs or descends inside the
vertical cylinder of radius ``D`` while it joins the polygon.

With the paper's law two agents come within 4.16 m of each other in space against
Lemma 2's ``l_a - eps_a = 4.66`` m (SPEC R5-3D): the tangential term crowds out the
avoidance term off the plane. The run reports it.
"""

import ctrsim
from ctrsim.viz.plot import trajectory_figure, trajectory_figure_3d
from ctrsim.viz.series import series_figure

scenario = ctrsim.load_scenario("paper-fig3")
result = ctrsim.simulate(scenario)
m = result.metrics()
print(f"formation reached at t = {m['time_to_formation']:.1f} s")
print(f"least inter-agent distance {m['min_interagent_distance']:.2f} m "
      f"against l_a - eps_a = {scenario.l_a - scenario.formation.eps_a:.2f} m")  # fmt: skip

view_3d = trajectory_figure_3d(result)
top_view = trajectory_figure(result)
altitudes = series_figure(result, "altitude")
