"""What a run reports (SPEC section 6): formation reached, errors and safety figures."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from .world import obstacle_grid

if TYPE_CHECKING:
    from .result import Result
    from .scenario import Scenario


def radius_errors(positions: np.ndarray, target: np.ndarray, radius: float) -> np.ndarray:
    """| ||p_i - p_g|| - L_g | for every step and agent, shape (T, n)."""
    offset = positions[..., :2] - np.asarray(target)[:2]
    return np.abs(np.hypot(offset[..., 0], offset[..., 1]) - radius)


def neighbour_pairs(positions: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Indices (T, m, 2) of angular neighbours around the target: the polygon's sides."""
    offset = positions[..., :2] - np.asarray(target)[:2]
    order = np.argsort(np.arctan2(offset[..., 1], offset[..., 0]), axis=-1, kind="stable")
    n = positions.shape[-2]
    m = 1 if n == 2 else n
    nxt = np.roll(order, -1, axis=-1)
    return np.stack([order[..., :m], nxt[..., :m]], axis=-1)


def side_errors(positions: np.ndarray, target: np.ndarray, side: float) -> np.ndarray:
    """| ||p_i - p_j|| - l | for each pair of angular neighbours, shape (T, m)."""
    pairs = neighbour_pairs(positions, target)
    a = np.take_along_axis(positions[..., :2], pairs[..., 0, None], axis=-2)
    b = np.take_along_axis(positions[..., :2], pairs[..., 1, None], axis=-2)
    d = a - b
    return np.abs(np.hypot(d[..., 0], d[..., 1]) - side)


def formation_ok(scenario: Scenario, positions: np.ndarray) -> np.ndarray:
    """Per step: every agent within tol_r of C(p_g, L_g) and every side within tol_l of l."""
    tol = scenario.sim.formation_tol
    target = np.asarray(scenario.target.position)
    r_ok = (radius_errors(positions, target, scenario.formation.radius)
            <= tol * scenario.formation.radius).all(axis=-1)  # fmt: skip
    s_ok = (side_errors(positions, target, scenario.side) <= tol * scenario.side).all(axis=-1)
    if scenario.dim == 3:  # in 3D the polygon must also lie in the plane z = z_d
        z_err = np.abs(positions[..., 2] - scenario.formation.altitude)
        r_ok &= (z_err <= tol * scenario.formation.radius).all(axis=-1)
    return r_ok & s_ok


def first_hold(ok: np.ndarray, hold_steps: int) -> int | None:
    """First index k with ok[k : k + hold_steps + 1] all true, or None."""
    need = hold_steps + 1
    if len(ok) < need:
        return None
    csum = np.concatenate([[0], np.cumsum(~ok)])
    # window [k, k + need) is all true when it holds no false
    windows = csum[need:] - csum[:-need]
    hits = np.flatnonzero(windows == 0)
    return int(hits[0]) if len(hits) else None


def pairwise_min(positions: np.ndarray) -> float:
    """Smallest distance between two agents over the whole run (in 3D, in space)."""
    best = math.inf
    for i in range(positions.shape[1] - 1):
        d = positions[:, i + 1 :] - positions[:, i : i + 1]
        best = min(best, float(np.sqrt((d**2).sum(axis=-1)).min()))
    return best


def obstacle_clearance(scenario: Scenario, positions: np.ndarray) -> float | None:
    """Smallest distance from any agent to any true obstacle cell (0 inside), None if none."""
    if not scenario.obstacles:
        return None
    p = positions[..., :2]
    best = math.inf
    for o in scenario.obstacles:
        x0, y0, x1, y1 = o.inflated(0.0)
        dx = np.maximum(np.maximum(x0 - p[..., 0], 0.0), p[..., 0] - x1)
        dy = np.maximum(np.maximum(y0 - p[..., 1], 0.0), p[..., 1] - y1)
        best = min(best, float(np.hypot(dx, dy).min()))
    return best


def steps_inside_obstacle(scenario: Scenario, positions: np.ndarray) -> int:
    """Number of recorded steps in which some agent is in a true obstacle cell."""
    grid = obstacle_grid(scenario)
    res = scenario.world.resolution
    x0, y0 = scenario.world.origin
    i = np.floor((positions[..., 0] - x0) / res).astype(np.int64)
    j = np.floor((positions[..., 1] - y0) / res).astype(np.int64)
    inside = (i >= 0) & (i < grid.shape[0]) & (j >= 0) & (j < grid.shape[1])
    hit = np.zeros(i.shape, bool)
    hit[inside] = grid[i[inside], j[inside]] == 1
    return int(hit.any(axis=-1).sum())


def path_lengths(positions: np.ndarray) -> list[float]:
    """Length flown by each agent."""
    d = np.diff(positions, axis=0)
    return [float(x) for x in np.sqrt((d**2).sum(axis=-1)).sum(axis=0)]


def compute_metrics(result: Result) -> dict[str, Any]:
    """The metrics.json dictionary of a run (keys are part of the public interface)."""
    s = result.scenario
    pos = result.positions
    target = np.asarray(s.target.position)
    hold = s.hold_time / s.sim.dt  # steps; beyond the run (or inf): never held long enough
    hold_steps = math.ceil(hold - 1e-9) if hold <= len(pos) else len(pos)
    k = first_hold(formation_ok(s, pos), hold_steps)
    kinds = [e.kind for e in result.events]
    out = {
        "formation_reached": k is not None,
        "time_to_formation": None if k is None else float(result.t[k]),
        "final_radius_error_max": float(radius_errors(pos[-1], target, s.formation.radius).max()),
        "final_side_error_max": float(side_errors(pos[-1], target, s.side).max()),
        "min_interagent_distance": pairwise_min(pos),
        "min_obstacle_clearance": obstacle_clearance(s, pos),
        "steps_inside_obstacle": steps_inside_obstacle(s, pos),
        "replans": kinds.count("replan"),
        "no_path_events": kinds.count("no_path"),
        "deadlocks": kinds.count("deadlock"),
        "path_length": path_lengths(pos),
        "ranks": [int(r) for r in result.rank],
        "sim_time": float(result.t[-1]),
        "steps": len(result.t) - 1,
        "wall_time": float(result.wall_time),
    }
    if s.dim == 3:
        out["final_altitude_error_max"] = float(np.abs(pos[-1, :, 2] - s.formation.altitude).max())
    return out
