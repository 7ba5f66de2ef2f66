"""The scenario's warnings (SPEC R14, R18b, R27, R29): what validates but will not go
well."""

from __future__ import annotations

import warnings
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ScenarioWarning
from ..links.comms import warn_comms
from ..results.formed import target_states
from .planning import warn_planning
from .vehicle_checks import warn_band, warn_wind_circle

if TYPE_CHECKING:
    from .model import Scenario


def warn_scenario(s: Scenario) -> None:
    """SPEC R14: obstacles are not avoided inside B(p_g, D); warn when one is there (for
    a moving target, R26, anywhere along its way: sampled every 1,000th of the run).

    Also warn when the formation circle (with the avoidance band) leaves the area: the
    agents would fly outside Omega_E, where a map marks them on the nearest border cell.
    """
    steps = np.unique(np.linspace(0, s.steps, 1001 if s.has("moves") else 1).astype(np.int64))
    g = target_states(s, steps)[:, :2]
    (x0, y0), (L, W) = s.world.origin, s.world.size
    reach = s.formation.radius + s.formation.eps_g + s.side / 2
    room = np.minimum(np.minimum(g[:, 0] - x0, x0 + L - g[:, 0]),
                      np.minimum(g[:, 1] - y0, y0 + W - g[:, 1]))  # fmt: skip
    if room.min() < reach:
        warnings.warn(
            f"{s.name}: the formation circle L_g + eps_g + l/2 = {reach:g} around the target "
            "reaches outside the area; agents may leave it",
            ScenarioWarning,
            stacklevel=3,
        )
    warn_wind_circle(s)
    warn_band(s)
    warn_planning(s)
    warn_comms(s)
    D = s.switch_radius
    near = []
    for k, o in enumerate(s.obstacles):
        xmin, ymin, xmax, ymax = o.inflated(s.agents.rho)
        dx = np.maximum(np.maximum(xmin - g[:, 0], 0.0), g[:, 0] - xmax)
        dy = np.maximum(np.maximum(ymin - g[:, 1], 0.0), g[:, 1] - ymax)
        if np.hypot(dx, dy).min() <= D:
            near.append(f"obstacles[{k}]")
    if near:  # one warning: a geographic polygon is many rectangles
        which = (
            ", ".join(near) if len(near) <= 4 else f"{', '.join(near[:3])} and {len(near) - 3} more"
        )
        warnings.warn(
            f"{s.name}: {which} inflated by rho {'meet' if len(near) > 1 else 'meets'} "
            f"B(p_g, D = {D:g}); phase 2 does not avoid obstacles (SPEC R14)",
            ScenarioWarning,
            stacklevel=3,
        )
