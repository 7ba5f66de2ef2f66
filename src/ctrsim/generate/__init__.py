"""Random scenarios: obstacles at a requested density, a free target, spread-out starts.

`random_scenario(rng, **params)` draws everything from `rng` alone, so one Generator
state gives one scenario. What it returns passes the file validation (it is built by
`scenario_from_dict`) and never warns: no obstacle inflated by rho meets B(p_g, D)
(SPEC R14) and the target keeps `target_border` from the border. Every start lies in a
white cell of the full-knowledge map (obstacles inflated by rho, SPEC R3), outside
B(p_g, D + start_clearance), at least `min_start_spacing` from the others, and the
target's cell can be reached from it. Parameters that make this impossible raise a
`ScenarioError` naming the parameters and their values.

params: GeneratorParams and the checks of its values; layout: the drawing.
"""

from .layout import LAYOUTS, TRIES_PER_OBSTACLE, random_scenario
from .params import SOURCE, GeneratorParams

__all__ = ["LAYOUTS", "SOURCE", "TRIES_PER_OBSTACLE", "GeneratorParams", "random_scenario"]
