"""Animations of a run: GIF (Pillow, streamed) or MP4 (the `video` extra; see .writers).

Frames are drawn one at a time on one matplotlib figure and handed straight to the
writer, so memory stays flat however many frames there are. Pillow's own multi-frame
GIF save keeps every frame until the end, so the GIF is written here block by block.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..results.atomic import replacing
from ..results.plans import arc_points, plan_rows
from ..terminal import show_progress
from .beliefs import Beliefs, legend_handles
from .style import (
    FADED,
    NO_FLY_EDGE,
    NO_FLY_STYLE,
    agent_colour,
    draw_wind,
    no_fly_outline,
    title_name,
)
from .timeline import DEFAULT_SECONDS, formed_end, frame_times
from .writers import GifWriter, Mp4Writer, ffmpeg

if TYPE_CHECKING:
    from ..results.result import Result
    from ..scenario import Scenario

TRAIL_SECONDS = 40.0  # simulated seconds of fading trail behind each agent
__all__ = ["DEFAULT_SECONDS", "animate", "formed_end", "frame_times", "render_frames", "save_map"]


def _plans(result: Result) -> list[tuple[np.ndarray, list[np.ndarray]]]:
    """Per agent: times of its replans and the waypoints of each (m, 2), or a hybrid
    plan's rows (r, 5: x, y, psi, curvature, length; SPEC R25)."""
    out = []
    for i in range(result.scenario.n_agents):
        events = result.events_of("replan", i)
        times = np.array([e.time for e in events])
        plans = [plan_rows(e.detail) for e in events]
        out.append((times, [np.asarray(e.detail["waypoints"]) if rows is None else rows
                            for e, rows in zip(events, plans, strict=True)]))  # fmt: skip
    return out


MAP_RGBA = np.array([[1, 1, 1, 0], [0.59, 0.59, 0.59, 1], [0, 0, 0, 1]])  # white, gray, black


class _Frames:
    """Draws the frames of one run on a single reused figure; with agent = i, agent i's
    own map at each frame (ctrsim.results.replay, the true scene faded under it)."""

    def __init__(self, result: Result, dpi: int, agent: int | None = None) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.collections import LineCollection
        from matplotlib.figure import Figure
        from matplotlib.patches import Circle, Rectangle

        self.r = result
        s = result.scenario
        self.fig = Figure(figsize=(6.4, 6.4), dpi=dpi)
        self.canvas = FigureCanvasAgg(self.fig)
        ax = self.fig.add_axes((0.08, 0.06, 0.9, 0.88))
        (x0, y0), (L, W) = s.world.origin, s.world.size
        alpha = 1.0 if agent is None else FADED
        for o in s.obstacles:
            xmin, ymin, xmax, ymax = o.inflated(s.agents.rho)
            ax.add_patch(Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, color="0.8", lw=0,
                                   alpha=alpha))  # fmt: skip
        for o in s.obstacles:
            style = NO_FLY_STYLE if o.kind == "no-fly" else {"facecolor": "black"}
            ax.add_patch(Rectangle(o.corner, *o.size, alpha=alpha, **style))
        ax.add_collection(LineCollection(no_fly_outline(s), colors=NO_FLY_EDGE, alpha=alpha))
        self.agent, self.map, self.maps = agent, None, None
        if agent is not None:
            (nx, ny), res = s.world.shape, s.world.resolution
            self.map = ax.imshow(
                np.zeros((ny, nx, 4)),
                origin="lower",
                interpolation="nearest",
                extent=(x0, x0 + nx * res, y0, y0 + ny * res),
                zorder=1.5,
            )
        self._draw_target(ax, result)
        ax.set_xlim(x0, x0 + L)
        ax.set_ylim(y0, y0 + W)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]", fontsize=8)
        ax.set_ylabel("y [m]", fontsize=8)
        ax.tick_params(labelsize=7)
        self.time = ax.set_title("")
        draw_wind(ax, s)
        self.agents = []
        for i in range(s.n_agents):
            colour = agent_colour(i)
            self.agents.append({
                "disk": ax.add_patch(Circle((0, 0), s.sensing_reach, color=colour,
                                            alpha=0.08, lw=0)),
                "trail": ax.add_collection(LineCollection([], linewidths=1.6)),
                "plan": ax.plot([], [], ls="--", marker=".", color=colour, lw=0.8, ms=4)[0],
                "dot": ax.plot([], [], "o", color=colour, markeredgecolor="black", ms=6)[0],
                "head": ax.plot([], [], "-", color="black", lw=1.2)[0],
                "label": ax.text(0, 0, "", fontsize=7, color=colour, fontweight="bold"),
                "rgb": _rgb(colour),
            })  # fmt: skip
        self.beliefs = Beliefs(ax, result)  # SPEC R29: where each believes the leader is
        self._legend(ax, s)
        self.plans = _plans(result)
        self.entry = [self._entry_time(i) for i in range(s.n_agents)]

    def _draw_target(self, ax, result: Result) -> None:
        """The target, C(p_g, L_g) and B(p_g, D) at the first frame, moved by draw (SPEC
        R26), and a moving target's path, dashed."""
        from matplotlib.patches import Circle

        s = result.scenario
        self.targets = result.targets  # the target moves with the frames (R26)
        g = self.targets[0, :2]
        if s.moving_target:
            ax.plot(self.targets[:, 0], self.targets[:, 1], color="goldenrod", lw=1.0,
                    ls="--", zorder=1.8)  # fmt: skip
        self.circle = ax.add_patch(Circle(g, s.formation.radius, fill=False, ls="--", ec="0.3"))
        self.ball = ax.add_patch(Circle(g, s.switch_radius, fill=False, ls=":", ec="0.6"))
        self.star = ax.plot(*g, marker="*", color="gold", markersize=14,
                            markeredgecolor="black")[0]  # fmt: skip

    @staticmethod
    def _legend(ax, s) -> None:
        """A small legend in the upper right corner: the agents, the target, C and B,
        the plan and, for a map, its cells."""
        from matplotlib.lines import Line2D

        handles = [Line2D([], [], marker="o", ls="", color=agent_colour(i), mec="black",
                          label=f"agent {i}") for i in range(min(s.n_agents, 8))]  # fmt: skip
        handles += [
            Line2D([], [], marker="*", ls="", color="gold", mec="black", ms=10, label="target"),
            Line2D([], [], ls="--", color="0.3", label="C(p_g, L_g)"),
            Line2D([], [], ls=":", color="0.6", label="B(p_g, D)"),
            Line2D([], [], ls="--", marker=".", color="0.4", label="plan ahead"),
            *legend_handles(s),
        ]
        ax.legend(handles=handles, loc="upper right", fontsize=6, framealpha=0.85,
                  ncol=2 if s.n_agents > 4 else 1).set_zorder(10)  # fmt: skip

    def _entry_time(self, i: int) -> float:
        k = np.flatnonzero(self.r.phase[:, i] == 2)
        return float(self.r.t[k[0]]) if len(k) else math.inf

    def _row(self, t: float) -> int:
        """The recorded step nearest time t (s): rows are every step, or every k-th and
        the last with sim.record_every = k."""
        times = self.r.t
        k = int(np.searchsorted(times, t))
        if k >= len(times):
            return len(times) - 1
        return k - 1 if k > 0 and t - times[k - 1] <= times[k] - t else k

    def _label_place(self, p: np.ndarray) -> tuple[float, float]:
        """A label's anchor next to position p, flipped to the inner side near the right
        and top edges so no label is cut off."""
        (x0, y0), (L, W) = self.r.scenario.world.origin, self.r.scenario.world.size
        x = p[0] + 2.0 if p[0] < x0 + 0.85 * L else p[0] - 0.15 * L
        y = p[1] + 2.0 if p[1] < y0 + 0.95 * W else p[1] - 0.05 * W
        return x, y

    def show_map(self, rows: np.ndarray) -> None:
        """Replay the run for the agent's map at these rows (increasing), the rows the
        frames to be drawn fall on."""
        from ..results.replay import agent_maps

        self.maps = agent_maps(self.r, np.unique(rows).tolist())
        self.map_row = -1

    def _draw_map(self, k: int) -> None:
        """The agent's own map at row k, a row show_map was given."""
        assert self.maps is not None and self.map is not None, "show_map first"
        while self.map_row < k:  # frames on the same row draw the map they have
            self.map_row, colour = next(self.maps)
            self.map.set_data(MAP_RGBA[colour[self.agent].T])

    def draw(self, t: float) -> np.ndarray:
        """The frame at simulated time t as an (h, w, 3) uint8 array."""
        r = self.r
        k, k0 = self._row(t), self._row(t - TRAIL_SECONDS)
        if self.agent is not None:
            self._draw_map(k)
        stride = max(1, (k - k0) // 120)
        g = self.targets[k, :2]
        self.circle.set_center(g)
        self.ball.set_center(g)
        self.star.set_data([g[0]], [g[1]])
        for i, art in enumerate(self.agents):
            p = r.positions[k, i]
            trail = r.positions[k0 : k + 1 : stride, i, :2]
            segs = np.stack([trail[:-1], trail[1:]], axis=1) if len(trail) > 1 else []
            alpha = np.linspace(0.05, 1.0, max(len(segs), 1))[: len(segs)]
            art["trail"].set_segments(segs)
            art["trail"].set_color(np.column_stack([np.tile(art["rgb"], (len(segs), 1)), alpha]))
            art["dot"].set_data([p[0]], [p[1]])
            if r.heading is not None:  # the heading flown (SPEC R16)
                ux, uy = math.cos(r.heading[k, i]), math.sin(r.heading[k, i])
            else:  # a run folder from before headings were recorded: from the motion
                step = r.positions[min(k + 1, len(r.t) - 1), i] - r.positions[max(k - 1, 0), i]
                norm = float(np.hypot(step[0], step[1])) or 1.0
                ux, uy = step[0] / norm, step[1] / norm
            tip = p[:2] + 4.0 * np.array([ux, uy])
            art["head"].set_data([p[0], tip[0]], [p[1], tip[1]])
            phase1 = r.t[k] < self.entry[i]
            art["disk"].set_center((p[0], p[1]))
            art["disk"].set_visible(phase1)
            if i == self.agent:  # the cells the chosen agent senses: its disk stands out
                art["disk"].set(alpha=0.9, fill=False, lw=1.5)
            times, plans = self.plans[i]
            j = int(np.searchsorted(times, r.t[k], side="right")) - 1
            if phase1 and j >= 0:
                since = self._row(times[j])
                ahead = remaining_plan(plans[j], r.positions[since : k + 1, i, :2],
                                       r.scenario)  # fmt: skip
                art["plan"].set_data(ahead[:, 0], ahead[:, 1])
                art["plan"].set_marker("" if plans[j].shape[1] == 5 else ".")  # arcs: none
            else:
                art["plan"].set_data([], [])
            rank = int(r.rank[i]) if not phase1 else 0
            text = f"{i}: phase 1" if phase1 else f"{i}: A{rank}"
            if r.positions.shape[-1] == 3:
                text += f", z = {p[2]:.0f}"
            art["label"].set_position(self._label_place(p))
            art["label"].set_text(text)
        self.beliefs.draw(k)
        whose = "" if self.agent is None else f"   agent {self.agent}'s map"
        self.time.set_text(f"{title_name(r.scenario.name)}   t = {r.t[k]:7.1f} s{whose}")
        self.canvas.draw()
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()


def _rgb(colour: str) -> np.ndarray:
    from matplotlib.colors import to_rgb

    return np.array(to_rgb(colour))


def remaining_plan(plan: np.ndarray, path: np.ndarray, s: Scenario) -> np.ndarray:
    """The agent's position and the plan (m) still ahead of it, (k, 2).

    path (m, 2) holds the agent's positions (m) from the plan's time to now; the step's
    own rule is replayed along it: law (9)'s waypoint rule (ctrsim.control.transit, with
    the vehicle's reach and, for a fixed-wing, the crossing of SPEC R18b) from W_2 on for
    waypoints plan (w, 2); a hybrid plan's rows (r, 5, SPEC R25) by arc length, its arcs
    ahead drawn as points a quarter cell apart.
    """
    from ..control.transit import replayed_arc_kernel, replayed_leg_kernel  # numba: drawn

    path = np.ascontiguousarray(path, np.float64)
    if plan.shape[1] == 5:
        leg = replayed_arc_kernel(path, np.ascontiguousarray(plan[:, :2]),
                                  np.ascontiguousarray(plan[:, 2:]))  # fmt: skip
        return np.vstack([path[-1], arc_points(plan[leg:], 0.25 * s.world.resolution)])
    wps = np.ascontiguousarray(plan, np.float64)
    leg = replayed_leg_kernel(path, wps, float(s.waypoint_reach), s.has("passes_waypoints"))
    return np.vstack([path[-1], plan[leg:]])


def _bar(done: int, total: int) -> None:
    """A one-line progress bar on stderr, redrawn at each whole percent."""
    if done == total or 100 * done // total != 100 * (done - 1) // total:
        show_progress(done, total, label="rendering ", suffix=" frames")


def render_frames(result: Result, times: np.ndarray, dpi: int = 100,
                  agent: int | None = None) -> Iterator[np.ndarray]:  # fmt: skip
    """Yield the frames at the given simulated times (increasing), one at a time; with
    agent = i, agent i's own map drawn in each."""
    frames = _Frames(result, dpi, _agent(result, agent))
    if agent is not None:
        frames.show_map(np.array([frames._row(float(t)) for t in times]))
    for t in times:
        yield frames.draw(float(t))


def _agent(result: Result, agent: int | None) -> int | None:
    """agent, checked against the run's agents."""
    n = result.scenario.n_agents
    if agent is not None and not 0 <= agent < n:
        raise ValueError(f"agent = {agent} must be an agent of the run: 0 .. {n - 1}")
    return agent


def save_map(result: Result, agent: int, time: float, out: str | Path, dpi: int = 120) -> Path:
    """A PNG of an agent's own map at a time, drawn as the animation's frame.

    Its black and gray cells over the faded true scene, its sensing disk, its plan
    ahead, every agent with its heading and trail. The map is recomputed by replaying
    the run (:func:`ctrsim.results.replay.agent_maps`).

    Parameters
    ----------
    result : ctrsim.Result
    agent : int
        The agent whose map is drawn.
    time : float
        The time (s); the recorded time nearest to it is drawn.
    out : str or path-like
        The PNG to write.
    dpi : int, optional

    Returns
    -------
    pathlib.Path
        ``out``.

    Raises
    ------
    ValueError
        For a time outside the run, or an unknown agent.
    """
    t0, t1 = float(result.t[0]), float(result.t[-1])
    if not t0 <= time <= t1:
        raise ValueError(f"time = {time:g} s must lie in the run's [{t0:g}, {t1:g}] s")
    frame = next(render_frames(result, np.array([time]), dpi, agent))
    from PIL import Image

    with replacing(Path(out)) as temporary:  # whole, and never through a link
        Image.fromarray(frame).save(temporary, format="PNG")
    return Path(out)


def animate(
    result: Result,
    out: str | Path,
    fps: float = 15.0,
    speed: float | None = None,
    dpi: int = 100,
    progress: Callable[[int, int], None] | None = _bar,
    agent: int | None = None,
    until_formed: bool = False,
) -> Path:
    """Write an animation of a run, as ``ctrsim animate`` does.

    Parameters
    ----------
    result : ctrsim.Result
    out : str or path-like
        A ``.gif``, or an ``.mp4`` with the ``video`` extra (else a ValueError).
    fps : float, optional
    speed : float, optional
        Simulated seconds per second of animation; default the whole run in 20 s. A
        run of T seconds gives ``floor(T / speed * fps) + 1`` frames.
    dpi : int, optional
    progress : callable or None, optional
        Called as ``progress(done, total)`` per frame; None for no bar.
    agent : int, optional
        Each frame shows this agent's own map (:mod:`ctrsim.results.replay`).
    until_formed : bool, optional
        End once the formation has held.

    Returns
    -------
    pathlib.Path
    """
    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"out = {str(out)!r}: the animation must be a .gif or an .mp4 file")
    if suffix == ".mp4":
        ffmpeg()  # fail before rendering anything
    times = frame_times(result, fps, speed, formed_end(result) if until_formed else None)
    partial = out.with_name(f".{out.stem}.partial{out.suffix}")  # out only once complete
    writer = None
    try:
        for n, frame in enumerate(render_frames(result, times, dpi, agent), start=1):
            if writer is None:
                size = (frame.shape[1], frame.shape[0])
                writer = (GifWriter if suffix == ".gif" else Mp4Writer)(partial, size, fps)
            writer.add(frame)
            if progress is not None:
                progress(n, len(times))
        if writer is not None:
            writer.close()
            writer = None
            partial.replace(out)
    finally:
        if writer is not None:
            writer.close()
        partial.unlink(missing_ok=True)
    return out
