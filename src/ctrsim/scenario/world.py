"""The true world as arrays, without numba: what the engine senses and the metrics check."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from . import Scenario


def cell_index(x: float, y: float, x0: float, y0: float, res: float) -> tuple[int, int]:
    """The grid cell (i, j) that holds the point (x, y) (m), not clipped to the grid:
    cell (i, j) covers [x0 + i res, x0 + (i + 1) res) x [y0 + j res, y0 + (j + 1) res).
    The one rule of a position's cell: the compiled step runs this function compiled
    (ctrsim.geometry.cell_index_kernel)."""
    return math.floor((x - x0) / res), math.floor((y - y0) / res)


def cell_indices(points: np.ndarray, x0: float, y0: float, res: float
                 ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """cell_index of many points at once: the cells (i, j) of points (..., >= 2, m), as
    two int64 arrays of shape points.shape[:-1], not clipped."""
    p = np.asarray(points, np.float64)
    i = np.floor((p[..., 0] - x0) / res).astype(np.int64)
    j = np.floor((p[..., 1] - y0) / res).astype(np.int64)
    return i, j


def largest_patch(shape: tuple[int, int]) -> int:
    """The widest map patch (cells on a side) worth cutting from a grid of shape: twice
    its longer side and one; a wider one about any cell adds only cells outside it."""
    return 2 * max(shape) + 1


def obstacle_grid(scenario: Scenario, kinds: tuple[str, ...] | None = None) -> np.ndarray:
    """True obstacle cells (obstacles and no-fly zones, or only those of kinds) as a
    uint8 grid indexed [i, j]."""
    nx, ny = scenario.world.shape
    grid = np.zeros((nx, ny), np.uint8)
    res = scenario.world.resolution
    x0, y0 = scenario.world.origin
    for o in scenario.obstacles:
        if kinds is not None and o.kind not in kinds:
            continue
        i0 = round((o.corner[0] - x0) / res)
        j0 = round((o.corner[1] - y0) / res)
        grid[i0 : i0 + round(o.size[0] / res), j0 : j0 + round(o.size[1] / res)] = 1
    return grid
