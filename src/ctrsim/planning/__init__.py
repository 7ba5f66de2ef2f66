"""Phase-1 planning: A* on the agent's map (R4, R4b) and waypoint pruning (R5)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import GRAY, WHITE, segment_clear
from .astar import GOAL_BALL, GOAL_CELL, GOAL_WHITE, Workspace, astar, run_search
from .waypoints import waypoint_indices, waypoints

__all__ = ["Plan", "Planner", "astar", "waypoints"]


@dataclass(frozen=True)
class Plan:
    """A planned path S (cells), its R4b escape prefix length and its waypoints W (cells)."""

    cells: np.ndarray
    n_escape: int
    waypoints: np.ndarray

    def clear_from(self, leg: int, colour: np.ndarray) -> bool:
        """Is every segment W_leg -> W_leg+1 -> ... -> W_M unobstructed on colour? (R6)"""
        w = self.waypoints
        free = self.cells[: self.n_escape]
        span = int(np.ptp(w, axis=0).sum()) if len(w) else 0
        buf = np.empty((2 * span + 1, 2), np.int64)
        return all(
            segment_clear(colour, w[k, 0], w[k, 1], w[k + 1, 0], w[k + 1, 1], free, buf)
            for k in range(max(leg, 0), len(w) - 1)
        )


class Planner:
    """Plans on any agent map of one world; owns the reusable A* workspace."""

    def __init__(self, shape: tuple[int, int], world: np.ndarray, goal: tuple[int, int]) -> None:
        self.ws = Workspace(shape)
        self.world = np.asarray(world, np.float64)  # x0, y0, res, gx, gy, D
        self.goal = goal

    def plan(self, colour: np.ndarray, start: tuple[int, int]) -> Plan | None:
        """A fresh plan from start on colour (R4, R4b, R5), or None when no path exists."""
        prefix = np.zeros((0, 2), np.int64)
        if colour[start] != WHITE:
            # SPEC R4b: escape to the nearest white cell through non-black cells
            prefix = run_search(self.ws, colour, start, GOAL_WHITE, max_pass=GRAY)
            if prefix is None:
                return None
            start = (int(prefix[-1, 0]), int(prefix[-1, 1]))
        if colour[self.goal] == WHITE:
            rest = run_search(self.ws, colour, start, GOAL_CELL, self.goal)
        else:
            # SPEC R4: the target's cell is not white; any white cell inside B(p_g, D) will do
            rest = run_search(self.ws, colour, start, GOAL_BALL, world=self.world)
        if rest is None:
            return None
        n_escape = len(prefix) - 1 if len(prefix) else 0
        cells = np.concatenate([prefix[:-1], rest]) if len(prefix) else rest
        return Plan(cells, n_escape, cells[waypoint_indices(cells, colour, n_escape)])
