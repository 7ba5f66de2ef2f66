"""What the agents believe of each other (SPEC R29), drawn in a frame: each agent's
belief of the leader as a faded marker in its colour, and the messages received in the
frame's step as thin lines from sender to receiver."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .style import agent_colour

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from ..results.result import Result
    from ..scenario import Scenario

BELIEF_ALPHA = 0.4  # the belief markers' opacity
LINK_COLOUR = (0.35, 0.35, 0.55, 0.35)  # a message received, RGBA


class Beliefs:
    """The belief markers and message lines of a run with a [comms] table, on ax; a run
    without one draws nothing."""

    def __init__(self, ax: Axes, result: Result) -> None:
        from matplotlib.collections import LineCollection

        self.r = result
        self.on = result.belief is not None and result.heard is not None
        if not self.on:
            return
        self.links = ax.add_collection(LineCollection([], colors=[LINK_COLOUR], linewidths=0.7,
                                                      zorder=2.5))  # fmt: skip
        self.marks = [ax.plot([], [], "o", mfc="none", mec=agent_colour(i), mew=1.4, ms=9,
                              alpha=BELIEF_ALPHA, zorder=2.6)[0]
                      for i in range(result.scenario.n_agents)]  # fmt: skip

    def draw(self, k: int) -> None:
        """The beliefs and the messages of recorded row k."""
        if not self.on:
            return
        p = self.r.positions[k, :, :2]
        receiver, sender = np.nonzero(self.r.heard[k])
        self.links.set_segments(np.stack([p[sender], p[receiver]], axis=1))
        for i, mark in enumerate(self.marks):
            x, y = self.r.belief[k, i]
            mark.set_data([x], [y]) if np.isfinite(x) else mark.set_data([], [])


def legend_handles(s: Scenario) -> list:
    """The legend's entries of the beliefs and messages, for a run of s with a [comms]
    table (none without)."""
    from matplotlib.lines import Line2D

    if not s.has("hears"):
        return []
    return [Line2D([], [], marker="o", ls="", mfc="none", mec="0.3", alpha=BELIEF_ALPHA,
                   label="believed leader"),
            Line2D([], [], color=LINK_COLOUR, label="message received")]  # fmt: skip
