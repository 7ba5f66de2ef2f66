"""A self-contained HTML report of a run folder: canvas replay, time series, metrics, scenario.

Everything is inline (script, style, images as data URIs), so the file opens offline. The
replay shows at most MAX_FRAMES evenly spaced frames with rounded coordinates; the run
folder is only read, never changed.
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
import re
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..results.atomic import write_text
from ..results.plans import arc_points, plan_rows
from ..results.result import Event, Result
from .series import kinds_of, series_figure
from .style import FADED, agent_colour, no_fly_outline

if TYPE_CHECKING:
    from matplotlib.figure import Figure

MAX_FRAMES = 2000  # frames embedded for the replay
MAX_MAP_CHANGES = 2_000_000  # map cell changes embedded (about 16 MB); more: no map layer
DECIMALS = 2  # coordinates are embedded to the centimetre
TIME_DECIMALS = 6
_PLACEHOLDER = re.compile(r"\{\{([A-Z_]+)\}\}")


def frame_indices(n_samples: int, max_frames: int = MAX_FRAMES) -> np.ndarray:
    """Indices of at most max_frames of n_samples samples at a fixed stride, first and last kept."""
    if n_samples <= max_frames:
        return np.arange(n_samples)
    stride = math.ceil((n_samples - 1) / (max_frames - 1))
    take = np.arange(0, n_samples, stride)
    return take if take[-1] == n_samples - 1 else np.append(take, n_samples - 1)


def _headings(positions: np.ndarray) -> np.ndarray:
    """Heading angle (T, n) in the x-y plane from each step to the next (the last
    repeats): for a run folder written before headings were recorded."""
    if len(positions) < 2:
        return np.zeros(positions.shape[:2])
    step = np.diff(positions[..., :2], axis=0)
    step = np.concatenate([step, step[-1:]])
    return np.arctan2(step[..., 1], step[..., 0])


def _plans(result: Result, agent: int) -> list[list[Any]]:
    """[time, flat waypoint coordinates] of each replan of agent, repeats of a plan
    dropped; a hybrid plan (SPEC R25) as [time, flat points along its arcs half a
    cell apart, its number of arcs]."""
    plans: list[list[Any]] = []
    spacing = 0.5 * result.scenario.world.resolution
    for e in result.events_of("replan", agent):
        rows = plan_rows(e.detail)
        points = np.asarray(e.detail["waypoints"], float) if rows is None else arc_points(
            rows, spacing)  # fmt: skip
        flat = np.round(points.reshape(-1), DECIMALS).tolist()
        if not plans or plans[-1][1] != flat:
            extra = [] if rows is None else [len(rows) - 1]
            plans.append([round(e.time, TIME_DECIMALS), flat, *extra])
    return plans


def _rounded(values: np.ndarray, decimals: int = DECIMALS) -> list:
    """An array as nested lists of rounded floats (compact JSON)."""
    return np.round(values, decimals).tolist()


def _target_track(result: Result, take: np.ndarray) -> dict[str, list[float]] | None:
    """A moving target's place at the frames take (m): {"x": [...], "y": [...]}; None for
    a still target (SPEC R26)."""
    s = result.scenario
    if not s.moving_target:
        return None
    where = result.targets[take]
    return {"x": _rounded(where[:, 0], 3), "y": _rounded(where[:, 1], 3)}


def map_layer(result: Result, take: np.ndarray,
              max_changes: int = MAX_MAP_CHANGES) -> dict[str, Any]:  # fmt: skip
    """Every agent's own map at the frames `take` (recorded rows), as the page steps it:
    per agent the codes of ctrsim.results.replay.map_changes of all frames in one list, and
    where each frame's codes start (frames + 1 offsets). The maps are recomputed by
    replaying the run, not stored; when that fails, or the changes pass max_changes,
    the layer is left out and `note` says why."""
    from ..results.replay import ReplayError, map_changes  # numba: only when a report is drawn

    s = result.scenario
    layer: dict[str, Any] = {
        "shape": list(s.world.shape),
        "origin": list(s.world.origin),
        "resolution": s.world.resolution,
        "agents": [],
        "note": "",
    }
    codes: list[list[np.ndarray]] = [[] for _ in range(s.n_agents)]
    total = 0
    try:
        for _, frame in map_changes(result, take.tolist()):
            for i, c in enumerate(frame):
                codes[i].append(c)
            total += sum(len(c) for c in frame)
            if total > max_changes:
                layer["note"] = (f"the agents' maps are left out: they change in more than "
                                 f"{max_changes:,} cells over the frames")  # fmt: skip
                return layer
    except ReplayError as exc:
        layer["note"] = f"the agents' maps are left out: {exc}"
        return layer
    for frames in codes:
        starts = np.concatenate([[0], np.cumsum([len(c) for c in frames])])
        flat = np.concatenate(frames) if frames else np.zeros(0, np.int64)
        layer["agents"].append({"codes": flat.tolist(), "starts": starts.tolist()})
    return layer


def _beliefs(result: Result, take: np.ndarray, i: int) -> dict[str, Any]:
    """Agent i's belief of the leader at the frames take ({"x", "y"}: m, null where it
    holds none) and the agents it received a message from in each ("heard_from"), with
    a [comms] table (SPEC R29); nulls without one."""
    if result.belief is None or result.heard is None:
        return {"belief": None, "heard_from": None}
    b = np.round(result.belief[take, i], DECIMALS)
    xy = [[None if v != v else float(v) for v in b[:, c]] for c in (0, 1)]
    return {
        "belief": {"x": xy[0], "y": xy[1]},
        "heard_from": [np.flatnonzero(row).tolist() for row in result.heard[take, i]],
    }


def replay_data(result: Result, max_frames: int = MAX_FRAMES) -> dict[str, Any]:
    """The replay as JSON-ready data: the scene, the decimated frames and each agent's plans."""
    from matplotlib.colors import to_hex

    s = result.scenario
    take = frame_indices(len(result.t), max_frames)
    pos = result.positions[take]
    flown = result.heading if result.heading is not None else _headings(result.positions)
    heading = flown[take]
    ranked = ("phase_switch", "rank_change")  # the rank claimed, or the last changed to
    entry_rank = {e.agent: e.detail["rank"] for e in result.events if e.kind in ranked}
    agents = []
    for i in range(s.n_agents):
        agents.append({
            "colour": to_hex(agent_colour(i)),
            "x": _rounded(pos[:, i, 0]),
            "y": _rounded(pos[:, i, 1]),
            "z": _rounded(pos[:, i, 2]) if pos.shape[-1] == 3 else None,
            "heading": _rounded(heading[:, i], 3),
            "phase": "".join(str(int(p)) for p in result.phase[take, i]),
            "rank": int(entry_rank.get(i, result.rank[i])),
            "plans": _plans(result, i),
            **_beliefs(result, take, i),
        })  # fmt: skip
    return {
        "name": s.name,
        "dim": s.dim,
        "origin": list(s.world.origin),
        "size": list(s.world.size),
        "obstacles": [[*o.corner, *o.size, o.kind] for o in s.obstacles],
        "no_fly_outline": no_fly_outline(s).tolist(),
        "rho": s.agents.rho,
        "target": list(s.target.position),
        "target_track": _target_track(result, take),  # a moving target's (SPEC R26)
        "radius": s.formation.radius,
        "switch_radius": s.switch_radius,
        "detection_radius": s.sensing_reach,  # r_d, drawn no larger than the area needs
        "wind": list(s.wind.velocity),  # m/s, drawn as an arrow when not zero (SPEC R18)
        "speed": s.agents.speed,
        "steps": len(result.t) - 1,
        "t": _rounded(result.t[take], TIME_DECIMALS),
        "agents": agents,
        "maps": map_layer(result, take),
        "faded": FADED,  # the true scene's opacity under an agent's own map
        "events": event_list(result),
    }


def embed_json(data: Any) -> str:
    """JSON text safe inside a <script> element ("<" escaped, so no "</script>" or "<!--")."""
    text = json.dumps(data, separators=(",", ":"), allow_nan=False)
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def _png_data_uri(fig: Figure) -> str:
    """A matplotlib figure as a base64 PNG data URI."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def format_metric(value: Any) -> str:
    """A metrics.json value as shown in the table: floats to 6 significant digits."""
    if isinstance(value, bool) or value is None:
        return json.dumps(value)
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, list):
        return ", ".join(format_metric(v) for v in value)
    return str(value)


def _metrics_table(metrics: dict[str, Any]) -> str:
    """The rows of the metrics table as HTML: name, value, unit (ctrsim.results.metric_table)."""
    from ..results.metric_table import UNITS

    return "\n".join(
        f'<tr data-key="{html.escape(key)}"><th>{html.escape(key)}</th>'
        f"<td>{html.escape(format_metric(value))}</td><td>{UNITS.get(key, '')}</td></tr>"
        for key, value in metrics.items()
    )


def _axes_places(fig: Figure) -> list[list[float]]:
    """Where each axes of fig sits and what time it spans: [left, bottom, right, top]
    as fractions of the figure (the PNG, saved at the figure's size) and [t_min, t_max]
    (s) of its x axis, so the page can draw a time cursor over the image."""
    places = []
    for ax in fig.axes:
        box = ax.get_position()
        places.append([round(v, 5) for v in (box.x0, box.y0, box.x1, box.y1, *ax.get_xlim())])
    return places


def _series_images(result: Result) -> str:
    """The time-series figures as inline <img> elements, each axes' place in data-axes."""
    parts = []
    for kind in kinds_of(result):
        fig = series_figure(result, kind)
        parts.append(
            f'<figure class="plot" data-axes="{html.escape(json.dumps(_axes_places(fig)))}">'
            f'<img id="series-{kind}" alt="{kind} of {html.escape(result.scenario.name)}" '
            f'src="{_png_data_uri(fig)}"></figure>'
        )
    return "\n".join(parts)


EVENT_KINDS = ("phase_switch", "deadlock", "deadlock_resolution", "no_path", "loiter", "avoid",
               "rank_conflict", "rank_change", "error")  # fmt: skip
MAX_EVENTS = 1000  # listed in the page; the run folder keeps them all


def _event_text(e: Event) -> str:
    """What an event of EVENT_KINDS says, in a few words with units."""
    d = e.detail
    if e.kind == "phase_switch":
        return f"enters B(p_g, D), rank {d['rank']}"
    if e.kind == "deadlock":
        return (f"deadlock: best distance to p_g {d['best_distance']:.3g} m, not improved "
                f"in {d['window']:g} s")  # fmt: skip
    if e.kind == "deadlock_resolution":
        return "deadlock resolution: remembers static obstacles"
    if e.kind == "no_path":
        return f"no path: flies {d['fallback']}"
    if e.kind == "loiter":  # SPEC R25's safety
        x, y = d["at"]
        return f"loiters from ({x:.4g}, {y:.4g}) m: no plan it can commit to further"
    if e.kind == "avoid":  # SPEC R25b
        gap = d["predicted_distance"]
        seen = "no agent in sight" if gap is None else f"{gap:.3g} m predicted under its law"
        return f"separating turn {'starts' if d['state'] == 'start' else 'ends'}: {seen}"
    if e.kind == "rank_conflict":  # SPEC R29
        return f"rank conflict: hears agent {d['other']}, which entered first, at rank {d['rank']}"
    if e.kind == "rank_change":
        return f"rank change: {d['previous_rank']} to {d['rank']}, the lowest it believes free"
    return f"error: {d.get('message', '')}"


def event_list(result: Result, most: int = MAX_EVENTS) -> dict[str, Any]:
    """The events the page lists (every kind but replan, in time order): rows [time (s),
    agent (-1: the run), kind, what], at most `most` of them, and how many there are."""
    chosen = [e for e in result.events if e.kind in EVENT_KINDS]
    rows = [[round(e.time, TIME_DECIMALS), e.agent, e.kind, _event_text(e)]
            for e in chosen[:most]]  # fmt: skip
    return {"rows": rows, "total": len(chosen)}


def _verdicts(result: Result, metrics: dict[str, Any]) -> str:
    """The verdicts of ctrsim.results.verdict as the rows of the header's table."""
    from ..results.verdict import verdicts

    return "\n".join(
        f"<tr><th>{html.escape(label)}</th><td>{html.escape(text)}</td></tr>"
        for label, text in verdicts(result, metrics)
        if label != "time"
    )


def _fill(template: str, values: dict[str, str]) -> str:
    """Replace each {{NAME}} of the template in one pass (inserted text is not scanned)."""
    return _PLACEHOLDER.sub(lambda m: values[m.group(1)], template)


def write_report(run_dir: str | Path, out: str | Path | None = None) -> Path:
    """Write the self-contained HTML report of a run folder, as ``ctrsim report`` does.

    The verdicts, a canvas replay with each agent's own map, the event list, the
    time-series plots with a time cursor, the metrics with their units and the scenario,
    in one file that opens offline.

    Parameters
    ----------
    run_dir : str or path-like
        A run folder (:meth:`ctrsim.Result.save`).
    out : str or path-like, optional
        Default ``run_dir/report.html``.

    Returns
    -------
    pathlib.Path
        The report.

    Raises
    ------
    ctrsim.RunFolderError
        For a folder that is not a run folder.
    """
    src = Path(run_dir)
    result = Result.load(src)
    metrics = json.loads((src / "metrics.json").read_text(encoding="utf-8"))
    s = result.scenario
    template = (resources.files(__package__) / "report_template.html").read_text("utf-8")
    page = _fill(
        template,
        {
            "TITLE": html.escape(f"ctrsim report: {s.name}"),
            "KIND": "fly" if result.events_of("flight") else "run",  # ctrsim fly's folder
            "NAME": html.escape(s.name),
            "DESCRIPTION": html.escape(s.description),
            "SUMMARY": html.escape(
                f"{s.n_agents} agents, {metrics['steps']} steps of {s.sim.dt:g} s"
                + (f" (every {s.sim.record_every}th recorded)" if s.sim.record_every > 1 else "")
                + f", {s.dim}D"
                + (" (replay: top view)" if s.dim == 3 else "")
            ),
            "VERDICTS": _verdicts(result, metrics),
            "DATA": embed_json(replay_data(result)),
            "SERIES": _series_images(result),
            "METRICS": _metrics_table(metrics),
            "SCENARIO": html.escape((src / "scenario.toml").read_text(encoding="utf-8")),
        },
    )
    target = Path(out) if out is not None else src / "report.html"
    target.parent.mkdir(parents=True, exist_ok=True)
    write_text(target, page)
    return target
