"""The options of an env (ctrsim.env): what an episode observes and is rewarded for."""

from __future__ import annotations

from dataclasses import dataclass, replace

from ..scenario import Scenario
from ..scenario.world import largest_patch


@dataclass(frozen=True)
class EnvOptions:
    """What an episode observes and is rewarded for: every field an option of
    :func:`parallel_env`.

    The reward of an agent in a step is the sum of the terms below, each also given
    apart in ``infos[agent]["terms"]``.

    Attributes
    ----------
    neighbours : int
        Sensed agents observed, nearest first (zero-padded, with a mask).
    patch : int
        Cells on a side of the observed square of the agent's own map (odd).
    hold_time : float or None
        How long (s) the formation must hold to end the episode; default the
        scenario's.
    t_max : float or None
        Truncation (s); default the scenario's ``sim.t_max``.
    progress_weight : float
        Per metre the agent came closer to ``p_g`` in phase 1.
    formation_weight : float
        Per metre its formation error (its radius error plus the mean error of its two
        sides) shrank in phase 2.
    obstacle_penalty : float
        Subtracted in a step it is in a true obstacle cell.
    proximity_penalty : float
        Subtracted in a step another agent is closer than ``l_a - eps_a``.
    formed_bonus : float
        To every agent in the step the formation has held for ``hold_time`` (the
        episode then terminates).
    render_mode : {None, "rgb_array"}
    """

    neighbours: int = 4  # sensed agents observed, nearest first (padded, masked)
    patch: int = 15  # cells on a side of the map patch observed (odd)
    hold_time: float | None = None  # s the formation must hold to end the episode
    t_max: float | None = None  # s: truncation (default the scenario's sim.t_max)
    progress_weight: float = 1.0  # per m closer to p_g, phase 1
    formation_weight: float = 1.0  # per m the formation error shrinks, phase 2
    obstacle_penalty: float = 10.0  # per step inside a true obstacle cell
    proximity_penalty: float = 10.0  # per step closer than l_a - eps_a to another agent
    formed_bonus: float = 100.0  # to each agent when the formation has held
    render_mode: str | None = None  # "rgb_array" or None

    def checked(self, s: Scenario) -> EnvOptions:
        """These options, each checked (a ValueError naming it, its value and the bound),
        with hold_time and t_max filled in from s."""
        bounds = {"neighbours": self.neighbours >= 1, "patch": self.patch >= 1 and self.patch % 2,
                  "progress_weight": self.progress_weight >= 0,
                  "formation_weight": self.formation_weight >= 0,
                  "obstacle_penalty": self.obstacle_penalty >= 0,
                  "proximity_penalty": self.proximity_penalty >= 0,
                  "formed_bonus": self.formed_bonus >= 0}  # fmt: skip
        for name, ok in bounds.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not ok:
                need = {"patch": "an odd integer >= 1", "neighbours": "an integer >= 1"}.get(
                    name, "a number >= 0"
                )
                raise ValueError(f"{name} = {value!r} must be {need}")
        most = largest_patch(s.world.shape)
        if self.patch > most:
            raise ValueError(f"patch = {self.patch} must be at most {most} cells (twice the "
                             "grid's longer side and one: beyond, a patch shows only "
                             "outside)")  # fmt: skip
        for name in ("hold_time", "t_max"):
            value = getattr(self, name)
            if value is not None and not (isinstance(value, int | float) and value > 0):
                raise ValueError(f"{name} = {value!r} must be > 0 (s) or None")
        if self.render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode = {self.render_mode!r} must be 'rgb_array' or None")
        return replace(self, hold_time=self.hold_time or s.hold_time,
                       t_max=self.t_max or s.sim.t_max)  # fmt: skip
