"""A* on the 8-connected grid (SPEC R4) and the escape search (R4b), compiled with numba.

Costs are kept exactly as integer counts of straight and diagonal moves, so that
g = n_straight + n_diagonal * sqrt(2) is the same float whichever order the moves
were made in; ties are broken by smaller h, then by smaller cell index, so results
are deterministic. All work arrays live in a Workspace reused between queries: a
query allocates nothing proportional to the grid.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..geometry import WHITE, as_cell, colour_of_blocked

SQRT2 = math.sqrt(2.0)
GOAL_CELL = 0  # reach one cell; octile heuristic
GOAL_BALL = 1  # reach any white cell whose centre lies in a ball; distance-to-ball heuristic
GOAL_WHITE = 2  # reach the nearest white cell (R4b escape); no heuristic

_DI = np.array([1, -1, 0, 0, 1, 1, -1, -1], np.int64)
_DJ = np.array([0, 0, 1, -1, 1, -1, 1, -1], np.int64)


class Workspace:
    """Work arrays of one grid shape, reused by every query on that shape."""

    def __init__(self, shape: tuple[int, int]) -> None:
        n = shape[0] * shape[1]
        self.shape = shape
        self.arrays = (
            np.zeros(n, np.int32),  # straight moves of g
            np.zeros(n, np.int32),  # diagonal moves of g
            np.zeros(n, np.int64),  # parent
            np.zeros(n, np.int32),  # generation in which the node was opened
            np.zeros(n, np.int32),  # generation in which the node was closed
            np.zeros(n, np.int64),  # heap of nodes
            np.zeros(n, np.int64),  # position of a node in the heap
            np.zeros(n, np.float64),  # f key
            np.zeros(n, np.float64),  # h key
            np.zeros(n, np.int64),  # path output
        )
        self.generation = np.zeros(1, np.int32)


@njit(cache=True, inline="always")
def _less(a, b, fkey, hkey):
    if fkey[a] != fkey[b]:
        return fkey[a] < fkey[b]
    if hkey[a] != hkey[b]:
        return hkey[a] < hkey[b]
    return a < b


@njit(cache=True)
def _sift_up(heap, hpos, k, fkey, hkey):
    node = heap[k]
    while k > 0:
        parent = (k - 1) >> 1
        other = heap[parent]
        if not _less(node, other, fkey, hkey):
            break
        heap[k] = other
        hpos[other] = k
        k = parent
    heap[k] = node
    hpos[node] = k


@njit(cache=True)
def _sift_down(heap, hpos, size, fkey, hkey):
    node = heap[0]
    k = 0
    while True:
        child = 2 * k + 1
        if child >= size:
            break
        if child + 1 < size and _less(heap[child + 1], heap[child], fkey, hkey):
            child += 1
        if not _less(heap[child], node, fkey, hkey):
            break
        heap[k] = heap[child]
        hpos[heap[k]] = k
        k = child
    heap[k] = node
    hpos[node] = k


@njit(cache=True)
def _heuristic(i, j, mode, gi, gj, world):
    """Return (h, straight part, diagonal part) of the admissible, consistent heuristic."""
    if mode == GOAL_CELL:
        dx = abs(i - gi)
        dy = abs(j - gj)
        lo = min(dx, dy)
        hs = max(dx, dy) - lo
        return hs + lo * SQRT2, hs, lo
    if mode == GOAL_BALL:
        x0, y0, res, gx, gy, radius = world[0], world[1], world[2], world[3], world[4], world[5]
        cx = x0 + (i + 0.5) * res - gx
        cy = y0 + (j + 0.5) * res - gy
        return max(0.0, math.sqrt(cx * cx + cy * cy) - radius) / res, 0, 0
    return 0.0, 0, 0


@njit(cache=True)
def _is_goal(i, j, mode, gi, gj, colour, world):
    if mode == GOAL_CELL:
        return i == gi and j == gj
    if colour[i, j] != WHITE:
        return False
    if mode == GOAL_BALL:
        cx = world[0] + (i + 0.5) * world[2] - world[3]
        cy = world[1] + (j + 0.5) * world[2] - world[4]
        return cx * cx + cy * cy <= world[5] * world[5]
    return True


@njit(cache=True)
def search(colour, max_pass, si, sj, mode, gi, gj, world,
           gs, gd, parent, opened, closed, heap, hpos, fkey, hkey, path, generation):  # fmt: skip
    """Best-first search from (si, sj); write the path as linear indices; return its length.

    A cell may be entered when colour <= max_pass (WHITE for R4, GRAY for the R4b escape);
    a diagonal move also needs both cells it would cut past to be enterable (no corner
    cutting). Returns 0 when no goal is reachable.
    """
    nx, ny = colour.shape
    generation[0] += 1
    gen = generation[0]
    start = si * ny + sj
    gs[start] = 0
    gd[start] = 0
    parent[start] = -1
    h, hs, hd = _heuristic(si, sj, mode, gi, gj, world)
    fkey[start] = h
    hkey[start] = h
    opened[start] = gen
    heap[0] = start
    hpos[start] = 0
    size = 1
    goal = -1
    while size > 0:
        node = heap[0]
        size -= 1
        if size > 0:
            heap[0] = heap[size]
            _sift_down(heap, hpos, size, fkey, hkey)
        closed[node] = gen
        i = node // ny
        j = node % ny
        if _is_goal(i, j, mode, gi, gj, colour, world):
            goal = node
            break
        for d in range(8):
            a = i + _DI[d]
            b = j + _DJ[d]
            if a < 0 or a >= nx or b < 0 or b >= ny or colour[a, b] > max_pass:
                continue
            diagonal = d >= 4
            if diagonal and (colour[a, j] > max_pass or colour[i, b] > max_pass):
                continue
            nb = a * ny + b
            if closed[nb] == gen:
                continue
            ns = gs[node] + (0 if diagonal else 1)
            nd = gd[node] + (1 if diagonal else 0)
            g_new = ns + nd * SQRT2
            if opened[nb] == gen and g_new >= gs[nb] + gd[nb] * SQRT2:
                continue
            gs[nb] = ns
            gd[nb] = nd
            parent[nb] = node
            h, hs, hd = _heuristic(a, b, mode, gi, gj, world)
            if mode == GOAL_CELL:
                fkey[nb] = (ns + hs) + (nd + hd) * SQRT2
            else:
                fkey[nb] = g_new + h
            hkey[nb] = h
            if opened[nb] != gen:
                opened[nb] = gen
                heap[size] = nb
                size += 1
                _sift_up(heap, hpos, size - 1, fkey, hkey)
            else:
                _sift_up(heap, hpos, hpos[nb], fkey, hkey)
    if goal < 0:
        return 0
    n = 0
    node = goal
    while node >= 0:
        path[n] = node
        n += 1
        node = parent[node]
    path[:n] = path[:n][::-1].copy()
    return n


def run_search(
    ws: Workspace,
    colour: np.ndarray,
    start: tuple[int, int],
    mode: int,
    goal: tuple[int, int] = (0, 0),
    world: np.ndarray | None = None,
    max_pass: int = WHITE,
) -> np.ndarray | None:
    """Run one search on a uint8 colour grid; return the (k, 2) array of cells or None."""
    if world is None:
        world = np.zeros(6)
    n = search(colour, max_pass, start[0], start[1], mode, goal[0], goal[1], world,
               *ws.arrays, ws.generation)  # fmt: skip
    if n == 0:
        return None
    ny = colour.shape[1]
    lin = ws.arrays[-1][:n]
    return np.stack([lin // ny, lin % ny], axis=1)


def astar(
    blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int]
) -> list[tuple[int, int]] | None:
    """Optimal 8-connected path (SPEC R4) from start to goal, or None when unreachable.

    blocked is a 2-D bool array indexed [i, j]; steps cost 1 or sqrt(2); a diagonal move
    may not cut the corner of a blocked cell. A blocked start or goal is unreachable.

    >>> astar(np.zeros((3, 3), bool), (0, 0), (2, 2))
    [(0, 0), (1, 1), (2, 2)]
    """
    colour = colour_of_blocked(blocked)
    shape = (int(colour.shape[0]), int(colour.shape[1]))
    s = as_cell("start", start, shape)
    g = as_cell("goal", goal, shape)
    if colour[s] or colour[g]:
        return None
    cells = run_search(Workspace(shape), colour, s, GOAL_CELL, g)
    return None if cells is None else [(int(a), int(b)) for a, b in cells]
