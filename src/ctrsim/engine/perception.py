"""What each agent perceives of the team under imperfect sensing (SPEC R22), in the
compiled step: every agent's view of all positions, and the agents it senses.

Each agent i holds a view of the team, view[i] (n, dim): its own row is its estimate of
its own position (the truth plus own_position_noise), the others' rows their true
positions plus position_noise. Its laws, its planning start and the cells it marks
black for the others come from its view. What it senses is decided by the truth: the
obstacle cells within r_d of where it really is (each missed with miss_probability,
ctrsim.engine.gridmap), the agents within r_d of it (each missed with agent_miss_probability).
Phase switches, the deadlock detector and every metric use true positions. The draws
are ctrsim.engine.noise's: a hash of (sim.seed, step, agent, source, index).
"""

from __future__ import annotations

from numba import njit

from ..geometry import clipped_cell_kernel
from .noise import AGENT, OTHER, OWN, normal, uniform


@njit(cache=True, no_cfunc_wrapper=True)
def perceive(k, p, params, view, estimate, cells, x0, y0, res, last_cell):
    """Step k's views of the true positions p (n, dim) into view (n, n, dim); each
    agent's own estimate into estimate (n, dim) and, with own noise, its cell (its
    planning start) into cells (n, 2)."""
    n, dim = p.shape
    for i in range(n):
        for j in range(n):
            sigma = params.own_noise if i == j else params.position_noise
            source = OWN if i == j else OTHER
            for c in range(dim):
                offset = 0.0
                if sigma > 0.0:
                    offset = sigma * normal(params.seed, k, i, source, j * dim + c)
                view[i, j, c] = p[j, c] + offset
        for c in range(dim):
            estimate[i, c] = view[i, i, c]
        if params.own_noise > 0.0:
            cells[i, 0], cells[i, 1] = clipped_cell_kernel(
                view[i, i, 0], view[i, i, 1], x0, y0, res, last_cell[0], last_cell[1])  # fmt: skip


@njit(cache=True, no_cfunc_wrapper=True)
def sensed_cells(k, i, view, params, x0, y0, res, last_cell, seen_cells, missed):
    """The cells agent i places the others in (its view of them) into seen_cells (n, 2),
    and which it misses this step into missed (n,)."""
    for j in range(view.shape[1]):
        seen_cells[j, 0], seen_cells[j, 1] = clipped_cell_kernel(
            view[i, j, 0], view[i, j, 1], x0, y0, res, last_cell[0], last_cell[1])  # fmt: skip
        missed[j] = params.agent_miss > 0.0 and (
            uniform(params.seed, k, i, AGENT, j) < params.agent_miss
        )
