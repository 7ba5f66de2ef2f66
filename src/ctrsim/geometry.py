"""Grid geometry: world/cell conversion and supercover segment traversal (SPEC R5)."""

from __future__ import annotations

import numpy as np
from numba import njit

from .scenario.world import cell_index

WHITE = 0
GRAY = 1
BLACK = 2
FINE, COARSE = 3, 6  # a block summary's levels: blocks of 2**FINE and 2**COARSE cells a side
NO_BLOCKS = np.zeros((0, 0, 0), np.int32)  # no block summary: segment tests walk every cell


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


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def _to_edge(c, step, mask):
    """Cells from c to the last cell of its block (of mask + 1 cells a side) in the
    direction step (+1 or -1)."""
    return (c | mask) - c if step > 0 else c & mask


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def _quotient(a, b, inverse):
    """a // b for 0 <= a and 0 < b, from the float a * inverse (inverse = 1 / b) corrected
    by at most one either way: exact, without an integer division."""
    q = np.int64(a * inverse)
    if q * b > a:
        q -= 1
    elif (q + 1) * b <= a:
        q += 1
    return q


@njit(cache=True, no_cfunc_wrapper=True)
def _walk(u, v, du, dv, out, colour, free, check, blocks):
    """The supercover walk of _traverse along its major axis, the first index: from cell
    (u, v) by (du, dv) with |dv| <= |du|. The arrays are indexed (u, v); for a segment
    whose major axis is j they are transposed views, so this loop exists once."""
    n = _visit(out, np.int64(0), u, v, colour, free, check)
    if n < 0:
        return -1
    su = 1 if du >= 0 else -1
    sv = 1 if dv >= 0 else -1
    du = abs(du)
    dv = abs(dv)
    ddu = 2 * du
    ddv = 2 * dv
    skip = check and blocks.shape[0] > 0
    over_ddu = 1.0 / max(ddu, 1)
    over_ddv = 1.0 / max(ddv, 1)
    error = du
    errorprev = du
    t = 0
    while t < du:
        mask = 0  # the block about (u, v) with no non-white cell: coarse, fine or none
        if skip:
            if blocks[1, u >> COARSE, v >> COARSE] == 0:
                mask = (1 << COARSE) - 1
            elif blocks[0, u >> FINE, v >> FINE] == 0:
                mask = (1 << FINE) - 1
        if mask > 0:
            k = min(du - t, _to_edge(u, su, mask))
            if ddv > 0:
                k = min(k, _quotient((_to_edge(v, sv, mask) + 1) * ddu - error, ddv, over_ddv))
            if k > 0:
                total = error + k * ddv
                m = _quotient(total - 1, ddu, over_ddu)
                u += su * k
                v += sv * m
                error = total - m * ddu
                errorprev = error
                t += k
                continue
        u += su
        error += ddv
        if error > ddu:
            v += sv
            error -= ddu
            if error + errorprev <= ddu and n >= 0:
                n = _visit(out, n, u, v - sv, colour, free, check)
            if error + errorprev >= ddu and n >= 0:
                n = _visit(out, n, u - su, v, colour, free, check)
        if n >= 0:
            n = _visit(out, n, u, v, colour, free, check)
        if n < 0:
            return -1
        errorprev = error
        t += 1
    return n


@njit(cache=True, no_cfunc_wrapper=True)
def _traverse(i0, j0, i1, j1, out, colour, free, check, blocks):
    """Integer supercover traversal (Dedu) of the segment between two cell centres.

    Where the segment passes exactly through a grid corner both side cells are met,
    matching R4's no-corner-cutting rule. Each cell goes to _visit: with check False
    the cells are written to out; with check True the walk stops at the first cell that
    is neither white nor in free, and returns -1. Otherwise returns the number of cells
    (with check and a block summary, a count of no meaning but >= 0).

    With check and a non-empty block summary (block_counts) the walk crosses a block with
    no non-white cell (a coarse one where it can, else a fine one) in one move: the k
    steps that stay inside it, with the error term after them in closed form (the error
    stays in (0, 2 du], so the minor axis advances (e + 2 k dv - 1) // (2 du) cells),
    since every cell they meet is white.
    """
    if abs(j1 - j0) > abs(i1 - i0):  # j major: the same walk on transposed views
        return _walk(j0, i0, j1 - j0, i1 - i0, out[:, ::-1], colour.T, free[:, ::-1], check,
                     blocks.transpose((0, 2, 1)))  # fmt: skip
    return _walk(i0, j0, i1 - i0, j1 - j0, out, colour, free, check, blocks)


@njit(cache=True, no_cfunc_wrapper=True)
def supercover(i0: int, j0: int, i1: int, j1: int, out: np.ndarray) -> int:
    """Write into out (rows of (i, j)) every cell met by the segment between two cell centres.

    Integer supercover traversal: where the segment passes exactly through a grid
    corner, both side cells are included, matching R4's no-corner-cutting rule. out needs
    2 * (|i1 - i0| + |j1 - j0|) + 1 rows. Returns the number of cells written.
    """
    colour = np.zeros((1, 1), np.uint8)
    return _traverse(i0, j0, i1, j1, out, colour, out[:0], False, np.zeros((0, 0, 0), np.int32))


@njit(cache=True, no_cfunc_wrapper=True)
def segment_clear(colour: np.ndarray, i0: int, j0: int, i1: int, j1: int, free: np.ndarray,
                  blocks: np.ndarray) -> bool:  # fmt: skip
    """Is every supercover cell of the segment white, or one of the cells listed in free?

    Walks the segment once and stops at the first obstructed cell; stores nothing.
    blocks is colour's block summary (block_counts, or kept as the map changes), or
    NO_BLOCKS to test every cell; the answer is the same.
    """
    return _traverse(i0, j0, i1, j1, free[:0], colour, free, True, blocks) >= 0


def block_shape(shape: tuple[int, int]) -> tuple[int, int, int]:
    """The shape of the block summary (block_counts) of a grid of shape (nx, ny)."""
    return (2, -(-shape[0] >> FINE), -(-shape[1] >> FINE))


def block_counts(colour: np.ndarray) -> np.ndarray:
    """The block summary of a colour grid (nx, ny), (2, bx, by) int32 with bx = ceil(nx /
    2**FINE), by likewise: [0] the number of non-white cells in each block of 2**FINE
    cells a side, [1, :cx, :cy] in each block of 2**COARSE (cx = ceil(nx / 2**COARSE)),
    the rest 0. Segment tests cross blocks it counts empty without walking them."""
    nx, ny = colour.shape
    out = np.zeros(block_shape(colour.shape), np.int32)
    for level, shift in enumerate((FINE, COARSE)):
        size = 1 << shift
        bx, by = -(-nx >> shift), -(-ny >> shift)
        padded = np.zeros((bx * size, by * size), np.int32)
        padded[:nx, :ny] = colour != WHITE
        out[level, :bx, :by] = padded.reshape(bx, size, by, size).sum(axis=(1, 3))
    return out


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
