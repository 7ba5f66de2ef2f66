"""The reference engine's planner (ctrsim.oracle.engine): SPEC R4, R4b and R5 in plain
Python, an A* with heapq and Algorithm 1 as the plain Python of its kernel."""

from __future__ import annotations

import heapq
import math

import numpy as np

from ..geometry import GRAY, WHITE, cell_centre
from ..planning import Plan, plan_clear
from ..planning.waypoints import prune

SQRT2 = math.sqrt(2.0)
_MOVES = ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1))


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

    def __init__(self, shape: tuple[int, int], world: np.ndarray, goal: tuple[int, int],
                 moving: bool = False) -> None:  # fmt: skip
        self.world = np.array(world, np.float64)
        self.goal = goal
        self.moving = moving

    def plan(self, colour: np.ndarray, start: tuple[int, int],
             goal: tuple[int, int] | None = None) -> Plan | None:  # fmt: skip
        """A fresh plan from start on colour to goal (a cell; None: the last one), or None
        when no path exists. A moving target's ball is centred on its goal cell's centre
        (SPEC R26)."""
        if goal is not None and self.moving:
            self.goal = goal
            x0, y0, res = self.world[:3]
            self.world[3], self.world[4] = x0 + (goal[0] + 0.5) * res, y0 + (goal[1] + 0.5) * res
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
        free = plan.cells[: plan.n_escape]
        return bool(plan_clear.py_func(colour, plan.waypoints, leg, cell[0], cell[1], free))
