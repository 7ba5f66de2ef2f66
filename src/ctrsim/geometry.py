"""Grid geometry: world/cell conversion and supercover segment traversal (SPEC R5)."""

from __future__ import annotations

import numpy as np
from numba import njit

from .scenario.world import cell_index

WHITE = 0
GRAY = 1
BLACK = 2


@njit(cache=True, no_cfunc_wrapper=True)
def cell_clear(colour: np.ndarray, i: int, j: int, free: np.ndarray) -> bool:
    """Is cell (i, j) white, or one of the cells listed in free (rows (i, j))?"""
    if colour[i, j] == WHITE:
        return True
    f = 0
    while f < free.shape[0] and not (free[f, 0] == i and free[f, 1] == j):
        f += 1
    return f < free.shape[0]


@njit(cache=True, no_cfunc_wrapper=True)
def _visit(out, n, i, j, colour, free, check):
    """One cell of a traversal: append it to out, or (check) test it with cell_clear.
    Returns the new count, or -1 for a cell that fails the test."""
    if not check:
        out[n, 0] = i
        out[n, 1] = j
        return n + 1
    return n + 1 if cell_clear(colour, i, j, free) else -1


@njit(cache=True, no_cfunc_wrapper=True)
def _traverse(i0, j0, i1, j1, out, colour, free, check):
    """Integer supercover traversal (Dedu) of the segment between two cell centres.

    Where the segment passes exactly through a grid corner both side cells are met,
    matching R4's no-corner-cutting rule. Each cell goes to _visit: with check False
    the cells are written to out; with check True the walk stops at the first cell that
    is neither white nor in free, and returns -1. Otherwise returns the number of cells.
    """
    n = _visit(out, np.int64(0), i0, j0, colour, free, check)
    dx = i1 - i0
    dy = j1 - j0
    xstep = 1 if dx >= 0 else -1
    ystep = 1 if dy >= 0 else -1
    dx = abs(dx)
    dy = abs(dy)
    ddx = 2 * dx
    ddy = 2 * dy
    x = i0
    y = j0
    if ddx >= ddy:
        error = dx
        errorprev = dx
        for _ in range(dx):
            x += xstep
            error += ddy
            if error > ddx:
                y += ystep
                error -= ddx
                if error + errorprev <= ddx and n >= 0:
                    n = _visit(out, n, x, y - ystep, colour, free, check)
                if error + errorprev >= ddx and n >= 0:
                    n = _visit(out, n, x - xstep, y, colour, free, check)
            if n >= 0:
                n = _visit(out, n, x, y, colour, free, check)
            if n < 0:
                return -1
            errorprev = error
    else:
        error = dy
        errorprev = dy
        for _ in range(dy):
            y += ystep
            error += ddx
            if error > ddy:
                x += xstep
                error -= ddy
                if error + errorprev <= ddy and n >= 0:
                    n = _visit(out, n, x - xstep, y, colour, free, check)
                if error + errorprev >= ddy and n >= 0:
                    n = _visit(out, n, x, y - ystep, colour, free, check)
            if n >= 0:
                n = _visit(out, n, x, y, colour, free, check)
            if n < 0:
                return -1
            errorprev = error
    return n


@njit(cache=True, no_cfunc_wrapper=True)
def supercover(i0: int, j0: int, i1: int, j1: int, out: np.ndarray) -> int:
    """Write into out (rows of (i, j)) every cell met by the segment between two cell centres.

    Integer supercover traversal: where the segment passes exactly through a grid
    corner, both side cells are included, matching R4's no-corner-cutting rule. out needs
    2 * (|i1 - i0| + |j1 - j0|) + 1 rows. Returns the number of cells written.
    """
    return _traverse(i0, j0, i1, j1, out, np.zeros((1, 1), np.uint8), out[:0], False)


@njit(cache=True, no_cfunc_wrapper=True)
def segment_clear(colour: np.ndarray, i0: int, j0: int, i1: int, j1: int, free: np.ndarray) -> bool:
    """Is every supercover cell of the segment white, or one of the cells listed in free?

    Walks the segment once and stops at the first obstructed cell; stores nothing.
    """
    return _traverse(i0, j0, i1, j1, free[:0], colour, free, True) >= 0


def colour_of_blocked(blocked: np.ndarray) -> np.ndarray:
    """A uint8 grid, non-white (1) where blocked, from a 2-D bool array, checked; no copy."""
    grid = np.asarray(blocked)
    if grid.ndim != 2 or grid.dtype != np.bool_:
        raise ValueError(f"blocked must be a 2-D bool array, got {grid.dtype}, shape {grid.shape}")
    return np.ascontiguousarray(grid).view(np.uint8)


def as_cell(name: str, cell: object, shape: tuple[int, int]) -> tuple[int, int]:
    """Check that cell is an (i, j) pair of ints inside a grid of shape; return it."""
    try:
        i, j = cell  # type: ignore[misc]
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {cell!r} must be an (i, j) pair of ints") from None
    if not all(isinstance(c, int | np.integer) and not isinstance(c, bool) for c in (i, j)):
        raise ValueError(f"{name} = {cell!r} must be an (i, j) pair of ints")
    if not (0 <= i < shape[0] and 0 <= j < shape[1]):
        raise ValueError(f"{name} = {(int(i), int(j))} lies outside the grid of shape {shape}")
    return int(i), int(j)


def supercover_cells(start: tuple[int, int], end: tuple[int, int]) -> list[tuple[int, int]]:
    """The cells met by the segment joining the centres of two cells, in order of traversal."""
    buf = np.empty((2 * (abs(end[0] - start[0]) + abs(end[1] - start[1])) + 1, 2), np.int64)
    n = supercover(int(start[0]), int(start[1]), int(end[0]), int(end[1]), buf)
    return [(int(a), int(b)) for a, b in buf[:n]]


cell_index_kernel = njit(cache=True, no_cfunc_wrapper=True, inline="always")(cell_index)


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def clipped_cell_kernel(x, y, x0, y0, res, last_i, last_j):
    """The cell (i, j) of the point (x, y) (m) by cell_index, clipped to the grid whose
    last cell is (last_i, last_j): where the step places an agent on its map."""
    i, j = cell_index_kernel(x, y, x0, y0, res)
    return min(max(i, 0), last_i), min(max(j, 0), last_j)


def cell_of(
    point: np.ndarray, origin: np.ndarray, resolution: float, shape: tuple[int, int]
) -> tuple[int, int]:
    """Index (i, j) of the grid cell containing point (m; its first two coordinates),
    clipped to the grid of shape, by the step's rule (cell_index)."""
    i, j = cell_index(float(point[0]), float(point[1]), float(origin[0]), float(origin[1]),
                      float(resolution))  # fmt: skip
    return min(max(i, 0), shape[0] - 1), min(max(j, 0), shape[1] - 1)


def cell_centre(cells: np.ndarray, origin: np.ndarray, resolution: float) -> np.ndarray:
    """World coordinates of the centre of a cell (i, j), or of each row of a (k, 2) array."""
    return np.asarray(origin, np.float64) + (np.asarray(cells) + 0.5) * resolution
