"""The styling the views share: agent colours and line styles, the look of a no-fly zone."""

from __future__ import annotations

AGENT_COLOURS = ("tab:blue", "tab:green", "tab:red", "tab:purple", "tab:orange", "tab:brown",
                 "tab:pink", "tab:olive", "tab:cyan", "tab:gray")  # fmt: skip
LINE_STYLES = ("-", "--", ":", "-.")
NO_FLY_STYLE = {"facecolor": "0.15", "hatch": "xx", "edgecolor": "tab:red"}  # a Rectangle's


def agent_colour(i: int) -> str:
    """The matplotlib colour of agent i (the colours repeat every len(AGENT_COLOURS))."""
    return AGENT_COLOURS[i % len(AGENT_COLOURS)]


def agent_style(i: int) -> dict[str, str]:
    """Colour and line style of agent i: unique for up to 40 agents."""
    line = LINE_STYLES[(i // len(AGENT_COLOURS)) % len(LINE_STYLES)]
    return {"color": agent_colour(i), "linestyle": line}
