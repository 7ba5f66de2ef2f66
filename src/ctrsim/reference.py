"""The slow reference engine: plain-Python A* (heapq) and a map recoloured whole each step.

`simulate(scenario, engine="reference")` runs with these in place of the compiled,
incremental kernels. They follow SPEC R1-R6 directly and must give the same trajectories
bit for bit (a test proves it); the benchmarks time them to measure the speed-up.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from scipy import ndimage

from .geometry import BLACK, GRAY, WHITE, cell_centre
from .planning import Plan
from .planning.waypoints import prune
from .scenario import Scenario

SQRT2 = math.sqrt(2.0)
_MOVES = ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1))


class ReferenceMap:
    """Psi_i recoloured from scratch at every step with numpy (R1-R3)."""

    def __init__(self, truth: np.ndarray, scenario: Scenario) -> None:
        self.truth = truth.astype(bool)
        self.m = scenario.margin_cells
        self.res = scenario.world.resolution
        x0, y0 = scenario.world.origin
        nx, ny = truth.shape
        self.cx0 = x0 + np.arange(nx)[:, None] * self.res  # lower-left corners of the cells
        self.cy0 = y0 + np.arange(ny)[None, :] * self.res
        self.r_d = scenario.agents.detection_radius
        self.seen = np.zeros(truth.shape, bool)
        self.colour = np.zeros(truth.shape, np.uint8)
        self.planned = self.colour.copy()

    def sense(self, position: np.ndarray, agent_cells: np.ndarray, remember: bool) -> None:
        """Recolour the whole map from what is detected at position."""
        x, y = float(position[0]), float(position[1])
        dx = np.maximum(np.maximum(self.cx0 - x, 0.0), x - (self.cx0 + self.res))
        dy = np.maximum(np.maximum(self.cy0 - y, 0.0), y - (self.cy0 + self.res))
        visible = self.truth & (dx * dx + dy * dy <= self.r_d * self.r_d)
        self.seen = (self.seen | visible) if remember else visible
        black = self.seen.copy()
        cells = np.asarray(agent_cells, np.int64).reshape(-1, 2)
        black[cells[:, 0], cells[:, 1]] = True
        size = 2 * self.m + 1
        near = ndimage.maximum_filter(black, size=size, mode="constant") if self.m else black
        self.colour = np.where(black, BLACK, np.where(near, GRAY, WHITE)).astype(np.uint8)

    @property
    def changed(self) -> bool:
        """Does the map differ from the one of the last planning attempt?"""
        return not np.array_equal(self.colour, self.planned)

    def mark_planned(self) -> None:
        """Record the current colours as the map the plan was made on."""
        self.planned = self.colour.copy()


def _heuristic(i: int, j: int, goal: tuple[int, int] | None, ball: np.ndarray | None):
    """(h, straight part, diagonal part): octile to a cell, distance to a ball, or 0."""
    if goal is not None:
        dx, dy = abs(i - goal[0]), abs(j - goal[1])
        lo = min(dx, dy)
        return (max(dx, dy) - lo) + lo * SQRT2, max(dx, dy) - lo, lo
    if ball is not None:
        x0, y0, res, gx, gy, radius = ball
        cx, cy = x0 + (i + 0.5) * res - gx, y0 + (j + 0.5) * res - gy
        return max(0.0, math.sqrt(cx * cx + cy * cy) - radius) / res, 0, 0
    return 0.0, 0, 0


def _search(colour, max_pass, start, goal=None, ball=None) -> list[tuple[int, int]] | None:
    """A* (or Dijkstra to the nearest white cell when neither goal nor ball) with heapq."""
    nx, ny = colour.shape
    g = {start: (0, 0)}
    parent = {start: None}
    h0 = _heuristic(*start, goal, ball)[0]
    heap = [(h0, h0, start[0] * ny + start[1])]
    closed = set()
    while heap:
        _, _, node = heapq.heappop(heap)
        if node in closed:
            continue
        closed.add(node)
        i, j = divmod(node, ny)
        if _is_goal(colour, i, j, goal, ball):
            path = [(i, j)]
            while parent[path[-1]] is not None:
                path.append(parent[path[-1]])
            return path[::-1]
        gs, gd = g[(i, j)]
        for di, dj in _MOVES:
            a, b = i + di, j + dj
            if not (0 <= a < nx and 0 <= b < ny) or colour[a, b] > max_pass:
                continue
            diagonal = di != 0 and dj != 0
            if diagonal and (colour[a, j] > max_pass or colour[i, b] > max_pass):
                continue
            if a * ny + b in closed:
                continue
            ns, nd = (gs, gd + 1) if diagonal else (gs + 1, gd)
            old = g.get((a, b))
            if old is not None and ns + nd * SQRT2 >= old[0] + old[1] * SQRT2:
                continue
            g[(a, b)] = (ns, nd)
            parent[(a, b)] = (i, j)
            h, hs, hd = _heuristic(a, b, goal, ball)
            f = (ns + hs) + (nd + hd) * SQRT2 if goal is not None else ns + nd * SQRT2 + h
            heapq.heappush(heap, (f, h, a * ny + b))
    return None


def _is_goal(colour, i, j, goal, ball) -> bool:
    if goal is not None:
        return (i, j) == goal
    if colour[i, j] != WHITE:
        return False
    if ball is None:
        return True
    x0, y0, res, gx, gy, radius = ball
    cx, cy = x0 + (i + 0.5) * res - gx, y0 + (j + 0.5) * res - gy
    return cx * cx + cy * cy <= radius * radius


class ReferencePlanner:
    """R4, R4b and R5 in plain Python; the same interface as planning.Planner."""

    def __init__(self, shape: tuple[int, int], world: np.ndarray, goal: tuple[int, int]) -> None:
        self.world = np.asarray(world, np.float64)
        self.goal = goal

    def plan(self, colour: np.ndarray, start: tuple[int, int]) -> Plan | None:
        """A fresh plan from start on colour, or None when no path exists."""
        prefix: list[tuple[int, int]] = []
        if colour[start] != WHITE:
            escape = _search(colour, GRAY, start)
            if escape is None:
                return None
            prefix, start = escape[:-1], escape[-1]
        if colour[self.goal] == WHITE:
            rest = _search(colour, WHITE, start, goal=self.goal)
        else:
            rest = _search(colour, WHITE, start, ball=self.world)
        if rest is None:
            return None
        cells = np.array(prefix + rest, np.int64)
        out = np.empty(len(cells) + 1, np.int64)
        n_wp = prune.py_func(cells, len(prefix), colour, out)
        w = cells[out[:n_wp]]
        return Plan(cells, len(prefix), w, cell_centre(w, self.world[:2], self.world[2]))

    def clear_from(self, plan: Plan, leg: int, colour: np.ndarray, cell: tuple[int, int]) -> bool:
        """Is the rest of plan, from the agent's cell through W_leg, unobstructed?"""
        from .planning import _plan_clear

        free = plan.cells[: plan.n_escape]
        return bool(_plan_clear.py_func(colour, plan.waypoints, leg, cell[0], cell[1], free))
