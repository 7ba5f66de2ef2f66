"""Each agent's coloured grid map Psi_i (Section II-B, SPEC R1-R3), kept incrementally.

Only cells within r_d of an agent can change in a step, so the map is never recoloured
whole. A cell is black while it holds at least one black *source* (a detected static
obstacle cell, or a detected agent, R1); gray while a black cell lies within the margin
m = ceil(rho / delta_r) cells in x and y (the rectangle inflation of eq. 6 on the grid,
R3); white otherwise. The map also keeps a running count of cells whose colour differs
from the colour they had at the last planning attempt, so "map changed" (R6) costs O(1).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..geometry import BLACK, GRAY, WHITE, cell_index_kernel
from ..scenario import Scenario
from .arrays import widened
from .noise import CELL, uniform
from .state import FINGERPRINT, N_DIFF, N_DIRTY, OVERFLOW, Maps, new_maps

__all__ = ["AgentMap", "mark_planned", "sense_agent", "sync_plan"]


@njit(cache=True, no_cfunc_wrapper=True)
def _cell_hash(cell, c):
    """A cell's share of the map fingerprint: 0 for white, else a mix of (cell, colour).

    splitmix64's finaliser, in uint64 arithmetic (defined wrap-around; every operand is
    uint64, as numba makes float64 of uint64 mixed with int64), returned as int64 bits.
    """
    if c == WHITE:
        return np.int64(0)
    z = np.uint64(cell) * np.uint64(4) + np.uint64(c)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return np.int64(z ^ (z >> np.uint64(31)))


@njit(cache=True, no_cfunc_wrapper=True)
def _refresh(a, b, black, near, colour, plan, dirty, dirty_list, status):
    """Recompute the colour of cell (a, b) and keep the diff count and dirty list current."""
    if black[a, b] > 0:
        c = BLACK
    elif near[a, b] > 0:
        c = GRAY
    else:
        c = WHITE
    old = colour[a, b]
    if c == old:
        return
    status[N_DIFF] += (c != plan[a, b]) - (old != plan[a, b])
    cell = a * colour.shape[1] + b  # the fingerprint: XOR of every non-white cell's share
    status[FINGERPRINT] ^= _cell_hash(cell, old) ^ _cell_hash(cell, c)
    colour[a, b] = c
    if dirty[a, b] == 0:
        dirty[a, b] = 1
        if status[N_DIRTY] < dirty_list.shape[0]:
            dirty_list[status[N_DIRTY]] = cell
            status[N_DIRTY] += 1
        else:
            status[OVERFLOW] = 1


@njit(cache=True, no_cfunc_wrapper=True)
def _add_black(i, j, delta, m, black, near, colour, plan, dirty, dirty_list, status):
    """Add delta (+1 or -1) black sources at cell (i, j); update its margin window."""
    old = black[i, j]
    black[i, j] = old + delta
    if (old == 0) == (black[i, j] == 0):
        return
    d = 1 if old == 0 else -1
    edge = 1 if d == 1 else 0  # the near count at which a window cell's colour can change
    nx, ny = colour.shape
    for a in range(max(0, i - m), min(nx, i + m + 1)):
        for b in range(max(0, j - m), min(ny, j + m + 1)):
            near[a, b] += d
            if near[a, b] == edge or (a == i and b == j):  # else its colour stays
                _refresh(a, b, black, near, colour, plan, dirty, dirty_list, status)


@njit(cache=True, no_cfunc_wrapper=True)
def _sense_static(
    truth, seen, x, y, qx, qy, r, remember, x0, y0, res, m,
    black, near, colour, plan, dirty, dirty_list, status, miss, seed, k, agent,
):  # fmt: skip
    """Update static obstacle cells seen from (x, y); (qx, qy) is the previous position.

    SPEC R1: a cell is seen when its nearest point is within r of the agent. Cells seen
    before and now out of range are forgotten unless remember (SPEC R2 "static"). SPEC
    R22: in step k, agent `agent` misses each cell in range with probability miss
    (ctrsim.engine.noise, from seed); a missed cell counts as out of range this step.
    """
    nx, ny = truth.shape
    low = cell_index_kernel(min(x, qx) - r, min(y, qy) - r, x0, y0, res)  # the window's
    high = cell_index_kernel(max(x, qx) + r, max(y, qy) + r, x0, y0, res)  # corner cells
    lo_i, hi_i = max(0, low[0] - 1), min(nx - 1, high[0] + 1)
    lo_j, hi_j = max(0, low[1] - 1), min(ny - 1, high[1] + 1)
    r2 = r * r
    for i in range(lo_i, hi_i + 1):
        cx0 = x0 + i * res
        dx = max(cx0 - x, 0.0, x - (cx0 + res))
        for j in range(lo_j, hi_j + 1):
            if truth[i, j] == 0:
                continue
            cy0 = y0 + j * res
            dy = max(cy0 - y, 0.0, y - (cy0 + res))
            want = dx * dx + dy * dy <= r2
            if want and miss > 0.0 and uniform(seed, k, agent, CELL, i * ny + j) < miss:
                want = False
            if remember and seen[i, j] == 1:
                want = True
            if want != (seen[i, j] == 1):
                seen[i, j] = 1 if want else 0
                delta = 1 if want else -1
                _add_black(i, j, delta, m, black, near, colour, plan, dirty, dirty_list, status)


@njit(cache=True, no_cfunc_wrapper=True)
def _move_sources(new_cells, old_cells, m, black, near, colour, plan, dirty, dirty_list, status):
    """Replace the agent sources old_cells by new_cells (rows (i, j)); adds before removing."""
    for k in range(new_cells.shape[0]):
        _add_black(new_cells[k, 0], new_cells[k, 1], np.int64(1), m,
                   black, near, colour, plan, dirty, dirty_list, status)  # fmt: skip
    for k in range(old_cells.shape[0]):
        _add_black(old_cells[k, 0], old_cells[k, 1], np.int64(-1), m,
                   black, near, colour, plan, dirty, dirty_list, status)  # fmt: skip


@njit(cache=True, no_cfunc_wrapper=True)
def _sense(
    truth, seen, x, y, qx, qy, r, remember, x0, y0, res, m, new_cells, old_cells,
    black, near, colour, plan, dirty, dirty_list, status, miss, seed, k, agent,
):  # fmt: skip
    """One step of sensing: static cells seen from (x, y), then the agent sources moved."""
    _sense_static(truth, seen, x, y, qx, qy, r, remember, x0, y0, res, m,
                  black, near, colour, plan, dirty, dirty_list, status, miss, seed, k,
                  agent)  # fmt: skip
    _move_sources(new_cells, old_cells, m, black, near, colour, plan, dirty, dirty_list, status)


@njit(cache=True, no_cfunc_wrapper=True)
def sync_plan(colour, plan, dirty, dirty_list, status):
    """Make the plan snapshot equal to the current colours, touching only dirty cells."""
    if status[OVERFLOW] == 1:  # element by element: an array assignment would compile
        for a in range(colour.shape[0]):  # numba's shape-mismatch error text, seconds of it
            for b in range(colour.shape[1]):
                plan[a, b] = colour[a, b]
                dirty[a, b] = 0
    else:
        ny = colour.shape[1]
        for k in range(status[N_DIRTY]):
            a = dirty_list[k] // ny
            b = dirty_list[k] % ny
            plan[a, b] = colour[a, b]
            dirty[a, b] = 0
    status[N_DIRTY] = 0
    status[N_DIFF] = 0
    status[OVERFLOW] = 0


@njit(cache=True, no_cfunc_wrapper=True)
def sense_agent(
    i, x, y, new_cells, remember, truth, r_d, x0, y0, res, m,
    seen, black, near, colour, plan, dirty, dirty_list, status, sources, n_sources, last, has_last,
    miss, seed, k,
):  # fmt: skip
    """Agent i senses from (x, y) (R1): its static cells (each missed in step k with
    probability miss, SPEC R22, drawn from seed), then its agent sources replaced by
    new_cells (rows (i, j)); the position and the sources are kept for next time. The
    arrays are the fields of a state.Maps of that name (row i is agent i's)."""
    qx, qy = (last[i, 0], last[i, 1]) if has_last[i] else (x, y)
    n_old = n_sources[i]
    _sense(truth, seen[i], x, y, qx, qy, r_d, remember, x0, y0, res, m, new_cells,
           sources[i, :n_old], black[i], near[i], colour[i], plan[i], dirty[i], dirty_list[i],
           status[i], miss, seed, k, i)  # fmt: skip
    for r in range(new_cells.shape[0]):
        sources[i, r, 0] = new_cells[r, 0]
        sources[i, r, 1] = new_cells[r, 1]
    n_sources[i] = new_cells.shape[0]
    last[i, 0] = x
    last[i, 1] = y
    has_last[i] = True


def mark_planned(maps: Maps, i: int) -> None:
    """Agent i's plan snapshot becomes its current colours (the map of a planning attempt)."""
    sync_plan(maps.colour[i], maps.plan[i], maps.dirty[i], maps.dirty_list[i], maps.status[i])


class AgentMap:
    """One agent's map Psi_i, a view of row `index` of a status.Maps (its own by default)."""

    def __init__(self, truth: np.ndarray, scenario: Scenario, maps: Maps | None = None,
                 index: int = 0) -> None:  # fmt: skip
        self.maps = maps if maps is not None else new_maps(truth, scenario, 1, 1)
        self.index = index

    @property
    def colour(self) -> np.ndarray:
        """The colours (uint8 grid of BLACK, GRAY, WHITE), a view of the live map."""
        return self.maps.colour[self.index]

    def sense(self, position: np.ndarray, agent_cells: np.ndarray, remember: bool) -> None:
        """Re-colour from what is detected at position (R1): static cells and agent cells
        (rows (i, j))."""
        cells = np.ascontiguousarray(agent_cells, dtype=np.int64).reshape(-1, 2)
        if len(cells) > self.maps.sources.shape[1]:
            self.maps = self.maps._replace(sources=widened(self.maps.sources, len(cells)))
        m = self.maps
        sense_agent(self.index, float(position[0]), float(position[1]), cells, remember,
                    m.truth, m.r_d, m.x0, m.y0, m.res, m.margin, m.seen, m.black, m.near,
                    m.colour, m.plan, m.dirty, m.dirty_list, m.status, m.sources, m.n_sources,
                    m.last, m.has_last, 0.0, 0, 0)  # fmt: skip

    @property
    def fingerprint(self) -> int:
        """A 64-bit hash of the colours, kept as cells change: equal maps, equal values."""
        return int(self.maps.status[self.index, FINGERPRINT])

    @property
    def changed(self) -> bool:
        """Does the map differ from the one of the last planning attempt? (SPEC R6)"""
        return bool(self.maps.status[self.index, N_DIFF] > 0)

    def mark_planned(self) -> None:
        """Record the current colours as the map the plan was made on."""
        mark_planned(self.maps, self.index)
