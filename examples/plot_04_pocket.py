"""
The pocket: what the paper's memoryless map does
================================================

The paper's map "contains the information about only those obstacles that are currently
detected" (SPEC R2, ``sim.memory = "none"``). In ``pocket`` agent 0 flies into a concave
pocket, sees its back wall, plans around its visible end, turns, loses sight of the wall
and plans straight back in: it stays in that cycle for the whole run, and the detector of
SPEC R8 records ``deadlock`` events. With ``sim.memory = "static"`` (static obstacles,
once seen, are remembered) it backs out and the triangle forms.
"""

import ctrsim
from ctrsim.results.verdict import verdicts
from ctrsim.scenario import with_overrides
from ctrsim.viz.plot import trajectory_figure

pocket = ctrsim.load_scenario("pocket")
forgetful = ctrsim.simulate(pocket)
remembering = ctrsim.simulate(with_overrides(pocket, {"sim.memory": "static"}))

for label, result in (("memory none", forgetful), ("memory static", remembering)):
    m = result.metrics()
    print(f"{label}: formation {m['formation_reached']}, {m['deadlocks']} deadlock events, "
          f"{m['replans']} replans")  # fmt: skip

print()
for question, answer in verdicts(forgetful):  # what `ctrsim run pocket` prints
    print(f"{question:<12} {answer}")

fig_none = trajectory_figure(forgetful)
fig_static = trajectory_figure(remembering)
