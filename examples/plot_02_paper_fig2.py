"""
The paper's Fig. 2: other obstacles, another target
===================================================

``paper-fig2`` is modelled on the paper's Fig. 2: other obstacles and starts, the target
at (60, 140). The figure marks each path every 50 s while the agent is in phase 1, the
starts (dots), the ends (squares), the detection disk around each start, and an inset
zoomed on the formation. Below it, the radius and side errors against their tolerances.
"""

import ctrsim
from ctrsim.viz.plot import trajectory_figure
from ctrsim.viz.series import series_figure

result = ctrsim.simulate(ctrsim.load_scenario("paper-fig2"))
print(f"formation reached at t = {result.metrics()['time_to_formation']} s")

trajectory = trajectory_figure(result)
errors = series_figure(result, "errors")
