"""The styling the views share: agent colours and line styles, the look of a no-fly zone,
and the scenario name as a figure shows it."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..terminal import printable

if TYPE_CHECKING:
    from ..scenario import Scenario

MAX_TITLE_NAME = 60  # characters of a scenario name a figure's title shows
MAX_PATH_POINTS = 20_000  # samples of an agent's path a figure draws
FADED = 0.2  # the true scene's opacity under an agent's own map (animation and report)

AGENT_COLOURS = ("tab:blue", "tab:green", "tab:red", "tab:purple", "tab:orange", "tab:brown",
                 "tab:pink", "tab:olive", "tab:cyan", "tab:gray")  # fmt: skip
LINE_STYLES = ("-", "--", ":", "-.")
# a no-fly rectangle's face (no edge: adjacent ones, as a rasterised polygon gives, merge)
# and the outline drawn around the union of them (no_fly_outline)
NO_FLY_STYLE = {"facecolor": "0.15", "hatch": "xx", "edgecolor": "none"}
NO_FLY_EDGE = "tab:red"


def no_fly_outline(s: Scenario) -> np.ndarray:
    """The boundary of the union of s's no-fly zones, as segments (m, 2, 2) in m: the
    cell edges between a no-fly cell and any other, so a zone rasterised from a polygon
    into many rectangles is outlined once."""
    from ..scenario.world import obstacle_grid

    res, (x0, y0) = s.world.resolution, s.world.origin
    mask = np.pad(obstacle_grid(s, ("no-fly",)).astype(bool), 1)  # a frame of free cells
    i, j = np.nonzero(mask[1:] != mask[:-1])  # the edge x = x0 + i res, y in cell j - 1
    vertical = np.stack([np.column_stack([x0 + i * res, y0 + (j - 1) * res]),
                         np.column_stack([x0 + i * res, y0 + j * res])], axis=1)  # fmt: skip
    i, j = np.nonzero(mask[:, 1:] != mask[:, :-1])  # the edge y = y0 + j res, x in cell i - 1
    horizontal = np.stack([np.column_stack([x0 + (i - 1) * res, y0 + j * res]),
                           np.column_stack([x0 + i * res, y0 + j * res])], axis=1)  # fmt: skip
    return np.concatenate([vertical, horizontal]).astype(float)


def agent_colour(i: int) -> str:
    """The matplotlib colour of agent i (the colours repeat every len(AGENT_COLOURS))."""
    return AGENT_COLOURS[i % len(AGENT_COLOURS)]


def agent_style(i: int) -> dict[str, str]:
    """Colour and line style of agent i: unique for up to 40 agents."""
    line = LINE_STYLES[(i // len(AGENT_COLOURS)) % len(LINE_STYLES)]
    return {"color": agent_colour(i), "linestyle": line}


def title_name(name: str) -> str:
    """A scenario name for a figure's title: control characters escaped, at most
    MAX_TITLE_NAME characters (longer names end in an ellipsis), so that drawing takes
    the same time whatever the name."""
    shown = printable(name[: 4 * MAX_TITLE_NAME])
    return shown if len(shown) <= MAX_TITLE_NAME else shown[: MAX_TITLE_NAME - 1] + "\u2026"


def drawn_rows(n: int, most: int) -> np.ndarray:
    """Which of n samples a curve draws: every ceil(n / most)-th from the first, and the
    last, so that drawing is bounded however long the run (the data are not changed)."""
    rows = np.arange(0, n, max(1, -(-n // most)))
    return rows if n == 0 or rows[-1] == n - 1 else np.append(rows, n - 1)


def draw_wind(ax, s) -> None:
    """The wind of scenario s (SPEC R18) as an arrow in the upper left corner of the
    matplotlib axes ax, 0.08 of the axes for a wind of vbar, with its speed; nothing in
    still air."""
    wx, wy = s.wind.velocity
    if (wx, wy) == (0.0, 0.0):
        return
    tip = (0.06 + 0.08 * wx / s.agents.speed, 0.94 + 0.08 * wy / s.agents.speed)
    ax.annotate("", xy=tip, xytext=(0.06, 0.94), xycoords="axes fraction",
                arrowprops={"arrowstyle": "-|>", "color": "tab:blue", "lw": 2})  # fmt: skip
    ax.text(0.03, 0.86, f"wind {float(np.hypot(wx, wy)):.2g} m/s", transform=ax.transAxes,
            fontsize=8, color="tab:blue")  # fmt: skip
