"""
Fixed-wing aircraft in wind
===========================

``fixed-wing-fig1`` flies the ``paper-fig1`` world with fixed-wing aircraft (SPEC R16:
minimum turn radius 3 m, so at most 1/3 rad/s) in a steady 0.2 m/s wind from the west;
each corrects its heading for the wind (SPEC R17). The paper's law does not hold the
triangle here: the followers overshoot their slots, and at constant airspeed the ground
speed on the circle varies with direction, so a rigid rotating polygon cannot be flown.
The figures show the paths with the headings and the wind, and the turn rates against
``+-omega_max``.
"""

import ctrsim
from ctrsim.viz.plot import trajectory_figure
from ctrsim.viz.series import series_figure

scenario = ctrsim.load_scenario("fixed-wing-fig1")
result = ctrsim.simulate(scenario)
m = result.metrics()
print(f"R_min = {scenario.min_turn_radius} m, omega_max = {scenario.max_turn_rate:.3f} rad/s")
saturation = m["turn_saturation_fraction"]
print(f"formation reached: {m['formation_reached']}; final side error "
      f"{m['final_side_error_max']:.2f} m; turn saturation {saturation:.3f}")  # fmt: skip
print(f"ground speed {m['ground_speed_min']:.2f} .. {m['ground_speed_max']:.2f} m/s")

paths = trajectory_figure(result)
turns = series_figure(result, "turn-rate")
