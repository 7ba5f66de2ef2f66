"""
Wind and a moving target
========================

At constant airspeed no law holds a rigid polygon in wind, and a moving target is the
same problem in its frame: the air moves past it at ``w_eff = w - v_T`` (SPEC section
13). ``fixed-wing-wind`` flies ``fixed-wing-fig1``'s aircraft and wind with the
phase-lock law and its slots spaced in *time* along the circle as flown (SPEC R28): it
forms where angle spacing does not. ``convoy`` circles a target driving a road at 0.3
``vbar``; each turn of the road breaks the polygon for about a minute, as the errors
show. The figures draw the target's path and an inset in its frame with the time slots.
"""

import ctrsim
from ctrsim.viz.plot import trajectory_figure
from ctrsim.viz.series import series_figure

for name in ("fixed-wing-wind", "convoy"):
    result = ctrsim.simulate(ctrsim.load_scenario(name))
    m = result.metrics()
    print(f"{name}: formed at {m['time_to_formation']:.1f} s, held "
          f"{m['formation_held_fraction']:.0%} of the time after, final slot error "
          f"{m['final_slot_error_max']:.2g} of a slot")  # fmt: skip

paths = trajectory_figure(result)
errors = series_figure(result, "errors")
