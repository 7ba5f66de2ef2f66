"""Time series of a run: formation errors, pairwise distances, the phase and rank timeline,
turn rates, altitudes and message ages."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..results.atomic import save_figure
from ..results.formed import radius_errors, side_errors, slot_errors
from ..results.trajectory import PHASE_FORMATION
from .style import agent_colour, agent_style, drawn_rows, title_name

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..results.result import Result

# turn-rate: fixed-wing only; altitude: 3D only; message-age: with a [comms] table (R29)
KINDS = ("errors", "distances", "phases", "turn-rate", "altitude", "message-age")
PHASE_BINS = 200  # the phases plot counts replans in at most this many time bins
MAX_POINTS = 4000  # samples drawn per curve; the data itself is never decimated


def _errors(ax_r, ax_s, result: Result) -> None:
    s = result.scenario
    take = drawn_rows(len(result.t), MAX_POINTS)
    t = result.t[take]
    where = result.targets[take]  # the target at each row (SPEC R26)
    target = where[:, :2]
    rad = radius_errors(result.positions[take], target, s.formation.radius)
    for i in range(s.n_agents):
        ax_r.plot(t, rad[:, i], label=f"agent {i}", linewidth=1.0, **agent_style(i))
    tol = s.sim.formation_tol
    ax_r.axhline(tol * s.formation.radius, color="black", linestyle="--", linewidth=0.8,
                 label="tolerance")  # fmt: skip
    ax_r.set_yscale("symlog", linthresh=0.01)
    ax_r.set_ylim(bottom=0.0)
    ax_r.set_ylabel("| ||p_i - p_g|| - L_g | [m]")
    ax_r.legend(fontsize=7, ncol=2, loc="upper right")
    if s.spacing == "time":  # SPEC R28: the slot errors take the sides' place
        ranks = np.where(result.phase[take] == PHASE_FORMATION, result.rank, 0)
        slots = slot_errors(s, result.positions[take], ranks, target, where[:, 2:])
        slots = np.where(np.isfinite(slots), slots, np.nan)
        ax_s.plot(t, np.fmax.reduce(slots, axis=1), color="tab:red", linewidth=1.0,
                  label="largest slot error")  # fmt: skip
        ax_s.axhline(tol, color="black", linestyle="--", linewidth=0.8, label="tolerance")
        ax_s.set_ylabel("follower's time-phase error [slots]")
    else:
        side = side_errors(result.positions[take], target, s.side)
        ax_s.plot(t, side.max(axis=1), color="tab:red", linewidth=1.0, label="largest side error")
        ax_s.plot(t, side.min(axis=1), color="tab:blue", linewidth=0.8,
                  label="smallest side error")  # fmt: skip
        ax_s.axhline(tol * s.side, color="black", linestyle="--", linewidth=0.8,
                     label="tolerance")  # fmt: skip
        ax_s.set_ylabel("| ||p_i - p_j|| - l |, neighbours [m]")
    ax_s.set_yscale("symlog", linthresh=0.01)
    ax_s.set_ylim(bottom=0.0)
    ax_s.legend(fontsize=7, loc="upper right")


def _distances(ax, result: Result) -> None:
    s = result.scenario
    take = drawn_rows(len(result.t), MAX_POINTS)
    t = result.t[take]
    p = result.positions[take]
    for i in range(s.n_agents):
        for j in range(i + 1, s.n_agents):
            d = np.sqrt(((p[:, i] - p[:, j]) ** 2).sum(axis=-1))
            ax.plot(t, d, linewidth=0.8, label=f"{i}-{j}" if s.n_agents <= 6 else None)
    bound = s.safe_distance
    ax.axhline(bound, color="black", linestyle="--", linewidth=1.0,
               label=f"l_a - eps_a = {bound:.3g}")  # fmt: skip
    ax.axhline(s.side, color="gray", linestyle=":", linewidth=1.0, label=f"l = {s.side:.3g}")
    ax.set_yscale("log")
    ax.set_ylabel("||p_i - p_j|| [m]")
    ax.legend(fontsize=7, ncol=3, loc="upper right")


def _phases(ax, result: Result) -> None:
    s = result.scenario
    t = result.t
    for i in range(s.n_agents):
        entered = np.flatnonzero(result.phase[:, i] == 2)
        end = t[-1]
        colour = agent_colour(i)
        if len(entered):
            k = entered[0]
            ax.barh(i, t[k] - t[0], left=t[0], color=colour, alpha=0.35, height=0.6)
            ax.barh(i, end - t[k], left=t[k], color=colour, height=0.6)
            ax.text(t[k], i, f"  rank {int(result.rank[i])}", va="center", fontsize=8)
        else:
            ax.barh(i, end - t[0], left=t[0], color=colour, alpha=0.35, height=0.6)
            ax.text(t[0], i, "  never entered B(p_g, D)", va="center", fontsize=8)
    edges = np.linspace(t[0], t[-1], PHASE_BINS + 1) if t[-1] > t[0] else np.array([0.0, 1.0])
    counts = [np.histogram([e.time for e in result.events_of("replan", i)], edges)[0]
              for i in range(s.n_agents)]  # fmt: skip
    most = max(1, max(int(c.max()) for c in counts))
    for i, c in enumerate(counts):  # replans per bin: a strip under each bar, up to 0.16 high
        ax.stairs(i + 0.5 - 0.16 * c / most, edges, baseline=i + 0.5, fill=True, color="0.3")
    ax.set_yticks(range(s.n_agents), [f"agent {i}" for i in range(s.n_agents)])
    ax.invert_yaxis()
    ax.set_title(f"pale: phase 1; solid: phase 2 from entry into B(p_g, D); dark strip: replans "
                 f"per {edges[1] - edges[0]:.3g} s (tallest {most})", fontsize=9)  # fmt: skip


def _turns(ax, result: Result) -> None:
    """Each fixed-wing's turn rate against +-omega_max (SPEC R16)."""
    s = result.scenario
    take = drawn_rows(len(result.turn_rate), MAX_POINTS)
    for i in range(s.n_agents):
        ax.plot(result.t[take], result.turn_rate[take, i], linewidth=0.8, label=f"agent {i}",
                **agent_style(i))  # fmt: skip
    for sign in (1, -1):
        ax.axhline(sign * s.max_turn_rate, color="black", linestyle="--", linewidth=0.8,
                   label="+-omega_max" if sign > 0 else None)  # fmt: skip
    ax.set_ylabel("turn rate omega [rad/s]")
    ax.legend(fontsize=7, ncol=2, loc="upper right")


def _altitudes(ax, result: Result) -> None:
    """Each agent's altitude against z_d (SPEC R5-3D)."""
    s = result.scenario
    take = drawn_rows(len(result.t), MAX_POINTS)
    for i in range(s.n_agents):
        ax.plot(result.t[take], result.positions[take, i, 2], linewidth=1.0,
                label=f"agent {i}", **agent_style(i))  # fmt: skip
    ax.axhline(s.formation.altitude, color="black", linestyle="--", linewidth=0.8,
               label=f"z_d = {s.formation.altitude:g} m")  # fmt: skip
    ax.set_ylabel("altitude z [m]")
    ax.legend(fontsize=7, ncol=2, loc="upper right")


def _ages(ax, result: Result) -> None:
    """The age of the leader belief each follower's law uses, the leader beyond r_d,
    against the link's latency (SPEC R29); gaps where none is used."""
    s = result.scenario
    take = drawn_rows(len(result.t), MAX_POINTS)
    for i in range(s.n_agents):
        ax.plot(result.t[take], result.message_age[take, i], linewidth=0.9,
                label=f"agent {i}", **agent_style(i))  # fmt: skip
    latency = s.comms.latency or 0.0
    ax.axhline(latency, color="black", linestyle="--", linewidth=0.8,
               label=f"comms.latency = {latency:g} s")  # fmt: skip
    ax.set_ylabel("age of the leader belief used [s]")
    ax.legend(fontsize=7, ncol=2, loc="upper right")


def kinds_of(result: Result) -> tuple[str, ...]:
    """The kinds of series a run has: "turn-rate" only for a fixed-wing run of a step or
    more, "altitude" only for a 3D run, "message-age" only with a [comms] table."""
    has = {"turn-rate": result.turn_rate is not None and len(result.turn_rate) > 0,
           "altitude": result.scenario.dim == 3,
           "message-age": result.message_age is not None}  # fmt: skip
    return tuple(k for k in KINDS if has.get(k, True))


def series_figure(result: Result, kind: str) -> Figure:
    """A figure of one kind of time series of a run, as ``ctrsim plot --kind`` draws it.

    Parameters
    ----------
    result : ctrsim.Result
    kind : {"errors", "distances", "phases", "altitude", "turn-rate", "message-age"}
        ``"errors"``: each agent's radius error and the side errors against their
        tolerances (m); ``"distances"``: every pairwise distance against
        ``l_a - eps_a`` and ``l`` (m); ``"phases"``: the phase and rank timeline with
        the replans; ``"altitude"`` (3D runs): the altitudes against ``z_d`` (m);
        ``"turn-rate"`` (fixed-wing runs): the turn rates against ``+-omega_max``
        (rad/s); ``"message-age"`` (runs with a ``[comms]`` table, SPEC R29): the age
        of the leader belief each follower's law uses (s). A formed run's plots mark
        ``t_f``.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ValueError
        For an unknown kind, or one the run has no data for.
    """
    from matplotlib.figure import Figure

    if kind not in KINDS:
        raise ValueError(f"kind = {kind!r} must be one of {', '.join(KINDS)}")
    if kind not in kinds_of(result):
        has = {"turn-rate": "turn rates (a fixed-wing run has)", "altitude": "altitudes (3D)",
               "message-age": "message ages (a run with a [comms] table has)"}[kind]  # fmt: skip
        raise ValueError(f"kind = {kind!r}: this run has no {has}")
    fig = Figure(figsize=(9.0, 6.0 if kind == "errors" else 4.5), dpi=100)
    if kind == "errors":
        ax_r, ax_s = fig.subplots(2, 1, sharex=True)
        _errors(ax_r, ax_s, result)
        ax = ax_s
    else:
        ax = fig.add_subplot()
        draw = {"distances": _distances, "phases": _phases, "turn-rate": _turns,
                "altitude": _altitudes, "message-age": _ages}[kind]  # fmt: skip
        draw(ax, result)
    t_f = result.metrics()["time_to_formation"] if kind != "phases" else None
    for a in fig.axes if t_f is not None else ():  # when the formation was reached
        a.axvline(t_f, color="black", linestyle="-.", linewidth=1.0, label=f"t_f = {t_f:.1f} s")
        a.legend(fontsize=7, ncol=3, loc="upper right")
    ax.set_xlabel("t [s]")
    fig.suptitle(f"{title_name(result.scenario.name)}: {kind}")
    fig.tight_layout()
    return fig


def save_series(result: Result, kind: str, path: str | Path) -> Path:
    """Write one time-series figure as PNG."""
    return save_figure(series_figure(result, kind), Path(path))
