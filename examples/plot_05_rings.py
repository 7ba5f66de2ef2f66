"""
Rings of 6 and 12 agents (Remark 4)
===================================

Any number ``n >= 2`` of agents can form the regular n-gon: the slot of rank k lies at
``-2 pi (k-1)/n`` from the leader's projection on the circle (SPEC R11), the side is
``l = 2 L_g sin(pi/n)``, and every follower avoids every agent of lower rank and only
those (SPEC R12). ``ring-6`` has four obstacles and forms a hexagon of radius 15 m;
``ring-12`` has none and forms a 12-gon of radius 15 m.

A follower flies at the speed its slot moves, so it closes the last part of the gap
slowly (roughly like 1/t): ``ring-12`` needs more than a thousand seconds.
"""

import ctrsim
from ctrsim.viz.plot import trajectory_figure

rings = {}
for name in ("ring-6", "ring-12"):
    result = ctrsim.simulate(ctrsim.load_scenario(name))
    m = result.metrics()
    least = m["min_interagent_distance"]
    print(f"{name}: {result.scenario.n_agents} agents, formation at t = "
          f"{m['time_to_formation']} s, least distance {least:.2f} m")  # fmt: skip
    rings[name] = result

ring_6 = trajectory_figure(rings["ring-6"])
ring_12 = trajectory_figure(rings["ring-12"])
