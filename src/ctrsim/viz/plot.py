"""The paper-style trajectory figure (Figs. 1 and 2). matplotlib is imported here only."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..results.atomic import save_figure
from .style import (
    MAX_PATH_POINTS,
    NO_FLY_EDGE,
    NO_FLY_STYLE,
    agent_style,
    draw_wind,
    drawn_rows,
    no_fly_outline,
    title_name,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..results.result import Result
    from ..scenario import Scenario


def _ordinal(k: int) -> str:
    """Human label of a rank."""
    return {0: "never entered", 1: "leader A1"}.get(k, f"follower A{k}")


def _draw_obstacles(ax, s: Scenario) -> None:
    """Each obstacle's gray margin (inflated by rho), then the obstacle or no-fly zone."""
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Rectangle

    rho = s.agents.rho
    labelled = set()
    for o in s.obstacles:
        xmin, ymin, xmax, ymax = o.inflated(rho)
        ax.add_patch(
            Rectangle(
                (xmin, ymin),
                xmax - xmin,
                ymax - ymin,
                facecolor="0.78",
                edgecolor="none",
                zorder=1,
                label=None if "margin" in labelled else f"margin rho = {rho:g} m",
            )
        )
        labelled.add("margin")
        style = NO_FLY_STYLE if o.kind == "no-fly" else {"facecolor": "black", "edgecolor": "black"}
        ax.add_patch(Rectangle(o.corner, *o.size, zorder=2, **style))
        label = "no-fly zone" if o.kind == "no-fly" else "obstacle"
        if label not in labelled:  # the legend's swatch, with the no-fly zones' outline
            swatch = {**style, "edgecolor": NO_FLY_EDGE} if o.kind == "no-fly" else style
            ax.add_patch(Rectangle(o.corner, 0, 0, label=label, linewidth=1.2, **swatch))
            labelled.add(label)
    ax.add_collection(LineCollection(no_fly_outline(s), colors=NO_FLY_EDGE, linewidths=1.2,
                                     zorder=2.1))  # fmt: skip


def _draw_paths(ax, result: Result) -> None:
    """Each agent's path, labelled with its rank, and its start."""
    pos = result.positions[drawn_rows(len(result.positions), MAX_PATH_POINTS)]
    for i in range(result.scenario.n_agents):
        style = agent_style(i)
        colour = style["color"]
        k = int(result.rank[i])
        ax.plot(
            pos[:, i, 0],
            pos[:, i, 1],
            **style,
            linewidth=1.3,
            zorder=3,
            label=f"agent {i}: {_ordinal(k)}",
        )
        ax.plot(
            *pos[0, i, :2],
            marker="o",
            color=colour,
            markersize=7,
            zorder=4,
            markeredgecolor="black",
        )


def mark_step(duration: float, marks: int = 8) -> float:
    """A round time step (1, 2 or 5 times a power of ten, s) giving about `marks` marks
    over duration (s)."""
    raw = max(duration, 1e-9) / marks
    power = 10.0 ** math.floor(math.log10(raw))
    return next(m * power for m in (1.0, 2.0, 5.0, 10.0) if m * power >= raw)


def _draw_time_marks(ax, result: Result) -> None:
    """Marks at the same times t = step, 2 step, ... on every path while its agent is in
    phase 1 (on the circle they would pile up), about 8 over the longest phase 1, each
    labelled with its time; an end marker at every agent's last position."""
    transit = (result.phase == 1).any(axis=1)
    last = result.t[np.flatnonzero(transit)[-1]] if transit.any() else result.t[-1]
    step = mark_step(float(last - result.t[0]))
    times = np.arange(result.t[0] + step, result.t[-1], step)
    rows = np.unique(np.searchsorted(result.t, times))  # recorded rows: once each
    for i in range(result.scenario.n_agents):
        colour = agent_style(i)["color"]
        mine = rows[result.phase[rows, i] == 1]
        at = result.positions[mine, i]
        ax.plot(at[:, 0], at[:, 1], "o", ms=4, mfc="white", mec=colour, zorder=5,
                label=f"every {step:g} s" if i == 0 else None)  # fmt: skip
        for (x, y), k in zip(at[:, :2], mine, strict=True):
            ax.annotate(f"{result.t[k]:g}", (x, y), xytext=(3, 3), textcoords="offset points",
                        fontsize=6, color=colour, zorder=5)  # fmt: skip
        end = result.positions[-1, i]
        ax.plot(end[0], end[1], "s", ms=6, color=colour, mec="black", zorder=6,
                label="end" if i == 0 else None)  # fmt: skip


def _draw_sensing(ax, result: Result) -> None:
    """The detection disk r_d around each start (SPEC R1), faint."""
    from matplotlib.patches import Circle

    s = result.scenario
    for i in range(s.n_agents):
        label = f"r_d = {s.agents.detection_radius:g} m" if i == 0 else None
        ax.add_patch(Circle(result.positions[0, i, :2], s.sensing_reach, fill=False, lw=0.8,
                            ls=(0, (1, 2)), ec=agent_style(i)["color"], zorder=2,
                            label=label))  # fmt: skip


def _draw_inset(fig, result: Result, formed: bool) -> None:
    """An inset zoomed on the formation: C(p_g, L_g), the last part of each path and,
    when formed, the final polygon; about a moving target in its frame (SPEC R26), and
    with time spacing the slots' places on the circle at the end (R28)."""
    from matplotlib.patches import Circle

    s = result.scenario
    moving = s.moving_target
    g, r = result.targets_at(slice(-1, None))[0, :2], s.formation.radius
    ax = fig.add_axes((0.8, 0.07, 0.17, 0.28))
    rows = slice(max(0, len(result.t) - 2000), None, 4)  # about the last 2000 rows
    last = result.positions[rows, :, :2]
    if moving:  # the paths relative to the target, drawn about where it ends
        last = last - result.targets_at(rows)[:, None, :2] + g
    for i in range(s.n_agents):
        ax.plot(last[:, i, 0], last[:, i, 1], lw=0.8, **agent_style(i))
        ax.plot(*result.positions[-1, i, :2], "s", ms=5, color=agent_style(i)["color"], mec="black")
    ax.add_patch(Circle(g, r, fill=False, ls="--", ec="0.2"))
    if formed:
        _draw_final_polygon(ax, result)
    if s.spacing == "time" and all(int(k) > 0 for k in result.rank):
        slots = time_slot_angles(result)
        ax.plot(g[0] + r * np.cos(slots), g[1] + r * np.sin(slots), "o", ms=6, mfc="none",
                mec="magenta", mew=1.2, zorder=7)  # fmt: skip
    ax.plot(*g, marker="*", color="gold", ms=10, mec="black")
    ax.set_xlim(g[0] - 1.6 * r, g[0] + 1.6 * r)
    ax.set_ylim(g[1] - 1.6 * r, g[1] + 1.6 * r)
    ax.set_aspect("equal")
    ax.tick_params(labelsize=6)
    ax.yaxis.tick_right()  # clear of the main axes on its left
    title = "in the target's frame [m]" if moving else "near the target [m]"
    ax.set_title(title + (", o: time slots" if s.spacing == "time" else ""), fontsize=7)


def time_slot_angles(result: Result) -> np.ndarray:
    """The angles (rad, about p_g) of the n slots at the last step under time spacing
    (SPEC R28): where the time phase is the leader's less (k - 1) / n, found on a fine
    circle of angles by the phases the law flies by."""
    from ..results.formed import phases

    s = result.scenario
    where = result.targets_at(slice(-1, None))
    theta = np.linspace(-np.pi, np.pi, 7201)[:-1]
    ring = np.column_stack([np.cos(theta), np.sin(theta)]) * s.formation.radius + where[0, :2]
    tau = phases(s, ring[None], where[:, :2], where[:, 2:])[0]
    final = phases(s, result.positions[-1:], where[:, :2], where[:, 2:])[0]
    lead = final[int(np.flatnonzero(result.rank == 1)[0])]
    want = (lead - np.arange(s.n_agents) / s.n_agents) % 1.0
    gap = np.abs((tau[None] - want[:, None] + 0.5) % 1.0 - 0.5)
    return theta[gap.argmin(axis=1)]


def _draw_target(ax, result: Result) -> None:
    """The target at the end, the circle C(p_g, L_g) and the ball B(p_g, D) about it;
    a moving target's path, its start and its velocity (SPEC R26)."""
    from matplotlib.patches import Circle

    s = result.scenario
    where = result.targets if s.moving_target else result.targets_at(slice(-1, None))
    target = where[-1, :2]
    if s.moving_target:
        ax.plot(where[:, 0], where[:, 1], color="goldenrod", lw=1.5, ls="--", zorder=4,
                label="target's path")  # fmt: skip
        ax.plot(*where[0, :2], marker="*", color="gold", markersize=9, markeredgecolor="0.4",
                alpha=0.6, zorder=5)  # fmt: skip
        v = where[-1, 2:]
        if np.hypot(*v) > 0:
            ax.annotate(
                "",
                xy=target + 20.0 * v / s.agents.speed,
                xytext=target,
                zorder=6,
                arrowprops={"arrowstyle": "-|>", "color": "goldenrod", "lw": 1.5},
            )
    ax.plot(*target, marker="*", color="gold", markersize=15, markeredgecolor="black",
            zorder=5, label="target")  # fmt: skip
    ax.add_patch(Circle(target, s.formation.radius, fill=False, linestyle="--", edgecolor="0.2",
                        zorder=4, label=f"C(p_g, L_g = {s.formation.radius:g} m)"))  # fmt: skip
    ax.add_patch(Circle(target, s.switch_radius, fill=False, linestyle=":", edgecolor="0.5",
                        zorder=4, label=f"B(p_g, D = {s.switch_radius:.3g} m)"))  # fmt: skip


def _draw_headings_and_wind(ax, result: Result) -> None:
    """Each agent's final heading as an arrow at its last position, and the wind as an
    arrow in the upper left corner (SPEC R16, R18)."""
    s = result.scenario
    last = result.positions[-1]
    if result.heading is not None:
        psi = result.heading[-1]
        ax.quiver(last[:, 0], last[:, 1], np.cos(psi), np.sin(psi), angles="xy", zorder=7,
                  color=[agent_style(i)["color"] for i in range(s.n_agents)], width=0.004,
                  scale=25)  # fmt: skip
    draw_wind(ax, s)


def _draw_final_polygon(ax, result: Result) -> None:
    """The polygon of the final positions, in angular order around the target."""
    from matplotlib.patches import Polygon

    final = result.positions[-1, :, :2]
    order = np.argsort(np.arctan2(*(final - result.targets_at(slice(-1, None))[0, :2]).T[::-1]))
    ax.add_patch(Polygon(final[order], closed=True, fill=False, edgecolor="magenta",
                         linewidth=1.5, zorder=6, label="final formation"))  # fmt: skip


def trajectory_figure(result: Result, metrics: dict[str, Any] | None = None) -> Figure:
    """The figure of a run, as ``ctrsim run`` writes it to ``trajectory.png``.

    Obstacles and no-fly zones with their margins, each path with its rank and time
    marks, the starts and ends, the detection disk around each start, the target, the
    circle ``C(p_g, L_g)``, the final polygon and an inset zoomed on the formation (the
    top view for a 3D run).

    Parameters
    ----------
    result : ctrsim.Result
    metrics : dict, optional
        ``result.metrics()``, when the caller has it already (a long run's metrics take
        seconds).

    Returns
    -------
    matplotlib.figure.Figure
        Made without pyplot: save it (``fig.savefig``) or show it in a notebook.

    Examples
    --------
    >>> import ctrsim
    >>> from ctrsim.scenario import with_overrides
    >>> from ctrsim.viz.plot import trajectory_figure
    >>> s = with_overrides(ctrsim.load_scenario("paper-fig1"), {"sim.t_max": 20.0})
    >>> fig = trajectory_figure(ctrsim.simulate(s))
    >>> type(fig).__name__
    'Figure'
    """
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    s = result.scenario
    fig = Figure(figsize=(9.5, 7.0), dpi=110)
    ax = fig.add_subplot()
    (x0, y0), (L, W) = s.world.origin, s.world.size
    ax.add_patch(Rectangle((x0, y0), L, W, fill=False, edgecolor="0.3", linewidth=1.0))
    _draw_obstacles(ax, s)
    _draw_paths(ax, result)
    _draw_target(ax, result)
    m = result.metrics() if metrics is None else metrics
    if m["formation_reached"]:  # no "final formation" where none was reached
        _draw_final_polygon(ax, result)
    _draw_headings_and_wind(ax, result)
    _draw_time_marks(ax, result)
    _draw_sensing(ax, result)
    ax.set_xlim(x0, x0 + L)
    ax.set_ylim(y0, y0 + W)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    status = (f"formation at t = {m['time_to_formation']:.1f} s" if m["formation_reached"]
              else "formation not reached")  # fmt: skip
    ax.set_title(f"{title_name(s.name)}: {status}")
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, borderaxespad=0.0)
    fig.tight_layout()
    _draw_inset(fig, result, m["formation_reached"])
    return fig


def save_trajectory_figure(
    result: Result, path: str | Path, metrics: dict[str, Any] | None = None
) -> Path:
    """Write the trajectory figure as PNG (metrics: as for trajectory_figure)."""
    return save_figure(trajectory_figure(result, metrics), Path(path))


def trajectory_figure_3d(result: Result) -> Figure:
    """The 3D view of a Section VI run: paths from their altitudes to the circle at z_d.

    Parameters
    ----------
    result : ctrsim.Result
        A 3D run (``agents.altitudes`` given).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    s = result.scenario
    fig = Figure(figsize=(8.0, 7.0), dpi=110)
    ax = fig.add_subplot(projection="3d")
    pos = result.positions[drawn_rows(len(result.positions), MAX_PATH_POINTS)]
    for i in range(s.n_agents):
        style = agent_style(i)
        colour = style["color"]
        ax.plot(pos[:, i, 0], pos[:, i, 1], pos[:, i, 2], **style, linewidth=1.2,
                label=f"agent {i}: {_ordinal(int(result.rank[i]))}")  # fmt: skip
        ax.scatter(*pos[0, i], color=colour, edgecolor="black", s=30)
    gx, gy = s.target.position
    z_d = s.formation.altitude
    angle = np.linspace(0.0, 2.0 * np.pi, 200)
    ax.plot(
        gx + s.formation.radius * np.cos(angle),
        gy + s.formation.radius * np.sin(angle),
        np.full_like(angle, z_d),
        "k--",
        linewidth=1.0,
        label=f"C(p_g, L_g) at z_d = {z_d:g}",
    )
    ax.plot([gx, gx], [gy, gy], [0.0, z_d], color="gold", linewidth=2.0, label="target axis")
    top = max(float(pos[..., 2].max()), z_d, 1.0) * 1.05
    for o in s.obstacles:
        x0, y0, x1, y1 = o.inflated(0.0)
        colour = "tab:red" if o.kind == "no-fly" else "black"
        for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1)):
            ax.plot([x, x], [y, y], [0.0, top], color=colour, linewidth=0.6, alpha=0.6)
        for z in (0.0, top):
            ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], [z] * 5, color=colour,
                    linewidth=0.6, alpha=0.6)  # fmt: skip
    (wx, wy), (L, W) = s.world.origin, s.world.size
    ax.set_xlim(wx, wx + L)
    ax.set_ylim(wy, wy + W)
    ax.set_zlim(0.0, top)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(f"{title_name(s.name)}: 3D view")
    ax.legend(loc="upper left", fontsize=7)
    fig.tight_layout()
    return fig


def save_figures(
    result: Result, directory: str | Path, metrics: dict[str, Any] | None = None
) -> list[Path]:
    """Write the run's figures into a folder.

    Parameters
    ----------
    result : ctrsim.Result
    directory : str or path-like
        An existing folder.
    metrics : dict, optional
        ``result.metrics()``, when the caller has it already.

    Returns
    -------
    list of pathlib.Path
        ``trajectory.png`` (in 3D the top view) and, for a 3D run,
        ``trajectory-3d.png``.
    """
    out = Path(directory)
    paths = [save_trajectory_figure(result, out / "trajectory.png", metrics)]
    if result.scenario.dim == 3:
        paths.append(save_figure(trajectory_figure_3d(result), out / "trajectory-3d.png"))
    return paths
