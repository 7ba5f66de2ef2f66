"""
The agents' own maps
====================

Each UAV plans on *its own* coloured map (SPEC R1-R3): the black cells it senses now
(and, with ``sim.memory = "static"``, the ones it saw before), the gray margin around
them, and white for the rest, including the obstacles it has not seen. The run folder
stores no maps: :func:`ctrsim.results.replay.agent_maps` recomputes them by running the compiled
step again and checks at every frame that it reaches the recorded positions.

Here agent 0 of ``paper-fig1`` at t = 60 s: of the obstacle in front of it, it knows only
the cells inside its detection disk. The run is shortened to 120 s (``sim.t_max``): the
map at 60 s does not depend on what comes later.
"""

import matplotlib.pyplot as plt
import numpy as np

import ctrsim
from ctrsim.geometry import BLACK, GRAY
from ctrsim.results.replay import agent_maps
from ctrsim.scenario import with_overrides
from ctrsim.viz.animate import render_frames

scenario = with_overrides(ctrsim.load_scenario("paper-fig1"), {"sim.t_max": 120.0})
result = ctrsim.simulate(scenario)

# the animation's frame of agent 0's map at t = 60 s, as `ctrsim plot --kind map` draws it
frame = next(render_frames(result, np.array([60.0]), 100, 0))
fig, ax = plt.subplots(figsize=(6, 6))
ax.imshow(frame)
ax.set_axis_off()

# the maps themselves: (n, nx, ny) uint8 (agent, x-cell, y-cell) at recorded rows
row = int(np.searchsorted(result.t, 60.0))
_, maps = next(agent_maps(result, [row]))
print("map shape", maps.shape)
for i in range(scenario.n_agents):
    gray, black = int((maps[i] == GRAY).sum()), int((maps[i] == BLACK).sum())
    print(f"agent {i} at t = {result.t[row]:g} s knows {black} black and {gray} gray cells")
