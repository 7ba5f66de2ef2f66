"""The plans of a run as its replan events give them, and the figures of hybrid plans
(SPEC R25): the tightest curvature planned and how far the agents flew off their plans."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.spatial import cKDTree

if TYPE_CHECKING:
    from .result import Result

STRAIGHT = 1e-9  # |k s| below this: a straight arc, as ctrsim.planning.hybrid.arc_point


def arc_points(rows: np.ndarray, spacing: float) -> np.ndarray:
    """Points (m, 2) along a hybrid plan, rows (r, 5) of x, y, psi, curvature, length
    (m, rad, 1/m, m): each arc from its start at most spacing (m) apart, its end
    included; what figures draw and the cross-track error measures against."""
    out = [rows[:1, :2]]
    for x, y, psi, k, s in rows[:-1]:
        m = max(1, int(np.ceil(s / spacing)))
        q = s * np.arange(1, m + 1) / m
        if abs(k * s) < STRAIGHT:
            out.append(np.column_stack([x + q * np.cos(psi), y + q * np.sin(psi)]))
        else:
            a = psi + k * q
            out.append(np.column_stack([x + (np.sin(a) - np.sin(psi)) / k,
                                        y + (np.cos(psi) - np.cos(a)) / k]))  # fmt: skip
    return np.concatenate(out)


def plan_rows(detail: dict[str, Any]) -> np.ndarray | None:
    """A replan event's hybrid plan as rows (r, 5) of x, y, psi, curvature, length; None
    for a grid plan (waypoints only)."""
    arcs = detail.get("arcs")
    if arcs is None:
        return None
    return np.column_stack([np.asarray(detail["waypoints"], np.float64).reshape(-1, 2),
                            np.asarray(arcs, np.float64).reshape(-1, 3)])  # fmt: skip


def plan_figures(result: Result) -> dict[str, float | None]:
    """plan_curvature_max (1/m): the largest |curvature| of any hybrid plan; and
    cross_track_max (m): the largest distance of a phase-1 agent, at the recorded steps
    from a plan's time to the agent's next plan or phase switch, from that plan's path
    (sampled every 0.05 cells). Both None for a run without hybrid plans."""
    s = result.scenario
    plans = [e for e in result.events if e.kind == "replan" and "arcs" in e.detail]
    if not plans:
        return {"plan_curvature_max": None, "cross_track_max": None}
    curvature = max(float(np.abs(np.asarray(e.detail["arcs"])[:, 1]).max()) for e in plans)
    ends = {i: [e.time for e in result.events if e.agent == i and e.kind in
                ("replan", "phase_switch")] for i in range(s.n_agents)}  # fmt: skip
    t, worst = result.t, 0.0
    for e in plans:
        later = [u for u in ends[e.agent] if u > e.time]
        until = min(later) if later else np.inf
        rows = (t >= e.time - 1e-9) & (t < until - 1e-9)
        if not rows.any():
            continue
        path = cKDTree(arc_points(plan_rows(e.detail), 0.05 * s.world.resolution))
        gaps, _ = path.query(result.positions[rows, e.agent, :2])
        worst = max(worst, float(np.max(gaps)))
    return {"plan_curvature_max": curvature, "cross_track_max": worst}
