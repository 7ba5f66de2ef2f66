"""A* on the 8-connected grid (SPEC R4) and the escape search (R4b), compiled with numba.

Costs are kept exactly as integer counts of straight and diagonal moves, so that
g = n_straight + n_diagonal * sqrt(2) is the same float whichever order the moves
were made in; ties are broken by smaller h, then by smaller cell index, so results
are deterministic. All work arrays live in a Workspace reused between queries: a
query allocates nothing proportional to the grid.

Each open cell has one heap entry, lowered in place when a shorter way to it is found
(decrease-key), so cells are expanded in the order of (f, h, index) whatever order an
expansion visits its neighbours in. The next cell to expand is often the one just
generated (a straight run towards the goal keeps f): the smallest new entry waits in a
one-entry stash beside the heap instead of being pushed and popped at once; the smaller
of the stash and the heap's first entry is expanded next, so the order is the heap's
own. The stash's cell can be reached again by a shorter way (rare: a key lowered below
the stash's let another cell be expanded first): its key is then lowered in the stash.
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

_LAST_GENERATION = (np.iinfo(np.int32).max - 1) // 2 - 1
# neighbours: four straight moves, then four diagonals; _NEED holds the bits (1: i + 1,
# 2: i - 1, 4: j + 1, 8: j - 1) of the straight cells a move needs free (R4: no corner cutting)
_DI = np.array([1, -1, 0, 0, 1, 1, -1, -1], np.int64)
_DJ = np.array([0, 0, 1, -1, 1, -1, 1, -1], np.int64)
_NEED = np.array([1, 2, 4, 8, 5, 9, 6, 10], np.int64)
_STAMP, _PARENT, _GS, _GD = 0, 1, 2, 3  # columns of the per-cell rows
_MAX_CELLS = np.iinfo(np.int32).max - 1


class Workspace:
    """Work arrays of one grid shape, reused by every query on that shape."""

    def __init__(self, shape: tuple[int, int]) -> None:
        n = shape[0] * shape[1]
        if n > _MAX_CELLS:
            raise ValueError(f"a grid of shape {shape} has {n} cells; A* handles at most "
                             f"{_MAX_CELLS} (cell indices are int32)")  # fmt: skip
        self.shape = shape
        self.arrays = (
            # per cell, in one 16-byte row (one cache line holds all a visit touches):
            # stamp (2 gen once opened in query gen, 2 gen + 1 closed), parent, and g as
            # counts of straight and diagonal moves
            np.zeros((n, 4), np.int32),
            np.zeros(n, np.int32),  # per cell: its row in the heap while it is open
            np.zeros((n, 3), np.float64),  # heap rows (f, h, node), one per open cell
            np.zeros(n, np.int64),  # path output
        )
        self.generation = np.zeros(1, np.int32)


_WORKSPACES: dict[tuple[int, int], Workspace] = {}


def workspace_for(shape: tuple[int, int]) -> Workspace:
    """A Workspace for grids of this shape, kept between calls (the last few shapes)."""
    ws = _WORKSPACES.pop(shape, None) or Workspace(shape)
    _WORKSPACES[shape] = ws
    while len(_WORKSPACES) > 4:
        del _WORKSPACES[next(iter(_WORKSPACES))]
    return ws


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def heap_before(f1, h1, n1, f2, h2, n2):
    """Heap order: smaller f, then smaller h (deeper), then smaller index (of a cell; in
    the hybrid A*, of a node)."""
    if f1 != f2:
        return f1 < f2
    if h1 != h2:
        return h1 < h2
    return n1 < n2


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def _sift_up(heap, pos, k, f, h, node):
    """Place (f, h, node) at hole k of the binary heap, moving it up past larger parents.

    Inserting is sifting up from the end; lowering a node's key is sifting up from its
    place, which pos (per cell: its row in the heap) records for every entry moved.
    """
    while k > 0:
        parent = (k - 1) >> 1
        if not heap_before(f, h, node, heap[parent, 0], heap[parent, 1], heap[parent, 2]):
            break
        heap[k, 0] = heap[parent, 0]
        heap[k, 1] = heap[parent, 1]
        heap[k, 2] = heap[parent, 2]
        pos[np.int64(heap[k, 2])] = k
        k = parent
    heap[k, 0] = f
    heap[k, 1] = h
    heap[k, 2] = node
    pos[node] = k


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def _pop(heap, pos, size):
    """Remove the first entry of the heap (read it before calling); return the new size.

    Bottom-up: the hole left at the root sinks to a leaf along the smallest children,
    then the last entry is sifted up from there (fewer comparisons than a plain sift-down,
    since the last entry usually belongs near the bottom).
    """
    size -= 1
    if size == 0:
        return 0
    k = 0
    while True:
        first = 2 * k + 1
        if first >= size:
            break
        best = first
        c = first + 1
        if c < size and heap_before(heap[c, 0], heap[c, 1], heap[c, 2],
                                heap[first, 0], heap[first, 1], heap[first, 2]):  # fmt: skip
            best = c
        heap[k, 0] = heap[best, 0]
        heap[k, 1] = heap[best, 1]
        heap[k, 2] = heap[best, 2]
        pos[np.int64(heap[k, 2])] = k
        k = best
    _sift_up(heap, pos, k, heap[size, 0], heap[size, 1], np.int64(heap[size, 2]))
    return size


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def _key(i, j, ns, nd, mode, gi, gj, world):
    """Heap key (f, h) of cell (i, j) reached with g = ns + nd sqrt(2).

    The heuristic is admissible and consistent. Towards one cell (octile distance) f is
    summed from integer move counts, so equal paths give equal floats in any order.
    """
    if mode == GOAL_CELL:
        dx = abs(i - gi)
        dy = abs(j - gj)
        lo = min(dx, dy)
        hs = max(dx, dy) - lo
        return (ns + hs) + (nd + lo) * SQRT2, hs + lo * SQRT2
    h = 0.0
    if mode == GOAL_BALL:
        x0, y0, res, gx, gy, radius = world[0], world[1], world[2], world[3], world[4], world[5]
        cx = x0 + (i + 0.5) * res - gx
        cy = y0 + (j + 0.5) * res - gy
        h = max(0.0, math.sqrt(cx * cx + cy * cy) - radius) / res
    return (ns + nd * SQRT2) + h, h


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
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


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def _begin(info, generation, start):
    """Open the start cell of a new search; return the stamps (opened, closed) that mark
    this search's cells in info (older stamps count as unseen)."""
    if generation[0] >= _LAST_GENERATION:  # the stamps would wrap: start afresh
        for k in range(info.shape[0]):
            info[k, _STAMP] = 0
        generation[0] = 0
    generation[0] += 1
    opened = 2 * np.int64(generation[0])
    info[start, _GS] = 0
    info[start, _GD] = 0
    info[start, _PARENT] = -1
    info[start, _STAMP] = opened
    return opened, opened + 1


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def _straight_free(cells, node, i, j, nx, ny, max_pass):
    """Bits 1, 2, 4, 8: may the cell at +x, -x, +y, -y of node be entered?"""
    free = 0
    if i + 1 < nx and cells[node + ny] <= max_pass:
        free |= 1
    if i > 0 and cells[node - ny] <= max_pass:
        free |= 2
    if j + 1 < ny and cells[node + 1] <= max_pass:
        free |= 4
    if j > 0 and cells[node - 1] <= max_pass:
        free |= 8
    return free


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def _trace(info, goal, path):
    """Write the path from the start to goal into path (linear indices); return its length."""
    n = 0
    node = goal
    while node >= 0:
        path[n] = node
        n += 1
        node = info[node, _PARENT]
    for k in range(n // 2):  # reverse in place: start first
        path[k], path[n - 1 - k] = path[n - 1 - k], path[k]
    return n


@njit(cache=True, no_cfunc_wrapper=True)
def search(colour, max_pass, si, sj, mode, gi, gj, world, info, pos, heap, path, generation):
    """Best-first search from (si, sj); write the path as linear indices; return its length.

    A cell may be entered when colour <= max_pass (WHITE for R4, GRAY for the R4b escape);
    a diagonal move also needs both cells it would cut past to be enterable (no corner
    cutting). Returns 0 when no goal is reachable. The heap and stash: module docstring.
    """
    nx, ny = colour.shape
    cells = colour.reshape(-1)
    opened, closed = _begin(info, generation, si * ny + sj)
    held_f, held_h = _key(si, sj, 0, 0, mode, gi, gj, world)
    held_node, held, size = si * ny + sj, True, 0
    while held or size > 0:
        if held and (size == 0 or heap_before(held_f, held_h, held_node,
                                          heap[0, 0], heap[0, 1], heap[0, 2])):  # fmt: skip
            node, held = held_node, False
        else:
            node = np.int64(heap[0, 2])
            size = _pop(heap, pos, size)
        info[node, _STAMP] = closed
        i = node // ny
        j = node - i * ny
        if _is_goal(i, j, mode, gi, gj, colour, world):
            return _trace(info, node, path)
        free = _straight_free(cells, node, i, j, nx, ny, max_pass)  # a diagonal needs both
        g_s, g_d = info[node, _GS], info[node, _GD]
        for d in range(8):
            if free & _NEED[d] != _NEED[d]:
                continue
            nb = node + _DI[d] * ny + _DJ[d]
            diagonal = d >= 4
            st = info[nb, _STAMP]
            if (diagonal and cells[nb] > max_pass) or st == closed:
                continue
            ns, nd = (g_s, g_d + 1) if diagonal else (g_s + 1, g_d)
            if st == opened and ns + nd * SQRT2 >= info[nb, _GS] + info[nb, _GD] * SQRT2:
                continue
            info[nb, _PARENT] = node
            info[nb, _GS] = ns
            info[nb, _GD] = nd
            f, h = _key(i + _DI[d], j + _DJ[d], ns, nd, mode, gi, gj, world)
            entry = nb
            if st == opened:
                if held and nb == held_node:  # the stash's cell: lower it there
                    held_f, held_h = f, h
                    continue
                k = np.int64(pos[nb])  # in the heap: lower its key where it stands
            else:
                info[nb, _STAMP] = opened
                if held:  # the smaller of the two stays in the stash, the other is pushed
                    if heap_before(f, h, nb, held_f, held_h, held_node):
                        f, h, held_f, held_h = held_f, held_h, f, h
                        entry, held_node = held_node, nb
                elif size == 0 or heap_before(f, h, nb, heap[0, 0], heap[0, 1], heap[0, 2]):
                    held_f, held_h, held_node, held = f, h, nb, True
                    continue
                k = size  # a new entry goes in at the end
                size += 1
            _sift_up(heap, pos, k, f, h, entry)  # one call site: each copy costs compile time
    return 0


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
    cells = run_search(workspace_for(shape), colour, s, GOAL_CELL, g)
    return None if cells is None else [(int(a), int(b)) for a, b in cells]
