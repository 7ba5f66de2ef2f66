"""Waypoint generation, Algorithm 1 as repaired by SPEC R5."""

from __future__ import annotations

import numpy as np
from numba import njit

from ..geometry import as_cell, cell_clear, colour_of_blocked, segment_clear


@njit(cache=True, no_cfunc_wrapper=True)
def _run_reach(path, w, colour, free):
    """The last index r such that the segments from path[w] to path[w + 1 .. r] are known
    unobstructed without walking them: at least w + 1 (a legal move), and further while
    the path repeats its first move from w and the cells that segment meets stay white
    or free. A segment along a straight run meets just the run's cells; along a diagonal
    run it passes exactly through grid corners and also meets both cells beside each
    corner (what R4's corner rule checks)."""
    n = path.shape[0]
    if w + 2 >= n or not cell_clear(colour, path[w, 0], path[w, 1], free):
        return w + 1
    di = path[w + 1, 0] - path[w, 0]
    dj = path[w + 1, 1] - path[w, 1]
    k = w
    while k + 1 < n and path[k + 1, 0] - path[k, 0] == di and path[k + 1, 1] - path[k, 1] == dj:
        a, b = path[k, 0], path[k, 1]
        if not cell_clear(colour, a + di, b + dj, free):
            break
        if (
            di != 0
            and dj != 0
            and not (cell_clear(colour, a + di, b, free) and cell_clear(colour, a, b + dj, free))
        ):
            break
        k += 1
    return max(k, w + 1)


@njit(cache=True, no_cfunc_wrapper=True)
def prune(path, n_escape, colour, out):
    """Write into out the indices into path of its waypoints (SPEC R5); return their count.

    A segment is unobstructed when every supercover cell is white or one of the first
    n_escape cells of path (an R4b escape prefix); consecutive cells of the path are a
    legal A* move and always unobstructed. Segments along a repeated move are settled
    by _run_reach without walking them (most of the work on long straight runs).
    """
    n = path.shape[0]
    free = path[:n_escape]
    out[0] = 0
    m = 1
    i = 1
    reach = _run_reach(path, np.int64(0), colour, free)
    while i < n:
        w = out[m - 1]
        a, b = path[w], path[i]
        if i <= reach or segment_clear(colour, a[0], a[1], b[0], b[1], free):
            i += 1
        else:
            out[m] = i - 1
            m += 1
            reach = _run_reach(path, i - 1, colour, free)
    if out[m - 1] != n - 1:
        out[m] = n - 1
        m += 1
    return m


def waypoint_indices(path: np.ndarray, colour: np.ndarray, n_escape: int = 0) -> np.ndarray:
    """Indices into the (k, 2) cell array path of the waypoints W (SPEC R5)."""
    out = np.empty(len(path) + 1, np.int64)
    m = prune(path, n_escape, colour, out)
    return out[:m]


def waypoints(
    path: list[tuple[int, int]],
    blocked: np.ndarray,
    free: int = 0,
) -> list[tuple[int, int]]:
    """Waypoint cells of an A* path on a bool grid (Algorithm 1, SPEC R5).

    blocked marks the non-white cells; the first `free` cells of path (an R4b escape
    prefix) count as white. The first and last cells of path are always kept.

    >>> waypoints([(0, 0), (1, 1), (2, 2)], np.zeros((3, 3), bool))
    [(0, 0), (2, 2)]
    """
    colour = colour_of_blocked(blocked)
    shape = (int(colour.shape[0]), int(colour.shape[1]))
    if len(path) == 0:
        raise ValueError("path must hold at least one cell")
    cells = np.array([as_cell(f"path[{k}]", c, shape) for k, c in enumerate(path)], np.int64)
    steps = np.abs(np.diff(cells, axis=0)).max(axis=1) if len(cells) > 1 else np.ones(0)
    if (steps != 1).any():
        k = int(np.flatnonzero(steps != 1)[0])
        raise ValueError(
            f"path[{k}] = {path[k]} and path[{k + 1}] = {path[k + 1]} are not "
            "neighbouring cells (an A* path moves one cell at a time)"
        )
    if isinstance(free, bool) or not isinstance(free, int | np.integer):
        raise ValueError(f"free = {free!r} must be an int")
    if not 0 <= free <= len(path):
        raise ValueError(f"free = {free} must lie in [0, len(path) = {len(path)}]")
    idx = waypoint_indices(cells, colour, free)
    return [(int(cells[k, 0]), int(cells[k, 1])) for k in idx]
