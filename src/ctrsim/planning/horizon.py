"""The committed horizon of a hybrid plan (SPEC R25's safety), compiled with numba.

A hybrid plan runs through cells the agent has not sensed (R4: they count as free), and
a fixed-wing cannot stop: where such a cell turns out blocked only once the agent is in
a passage narrower than a turn, no flyable arc leads out (R7 then keeps the blocked
plan). So an agent commits to a plan only as far as it knows it can leave it: up to a
pose Q, a row's start, from which a loiter circle of radius R_plan lies in free cells it
knows, with the plan from where it is to Q in known free cells too. Known: white and
within `known` (ctrsim.scenario.planning.horizon_known) of the agent's position, where
every obstacle within the tracking bound of an arc through white cells has been seen
(R1), so that its margin is gray (R3). A plan whose rest lies wholly in known free cells
and ends in B(p_g, D) is committed to its end.

When the agent comes within `ahead` metres of Q, the step first tries to commit further
along the same plan on its present map (commit_row); failing that, a fresh plan is made,
and when that one cannot be committed to either (or there is none), the agent flies its
plan to Q and then the loiter circle (loiter_rows), which is committed to its end: on
coming round it plans again.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..control.transit import arc_projection
from ..geometry import WHITE
from .hybrid import _cell, arc_point

NONE = -1  # no pose of the plan can be committed to (or no bound: the whole plan)
LOITER_ARCS = 4  # a loiter circle is flown as quarter turns (an arc's progress is an angle)


@njit(cache=True, no_cfunc_wrapper=True)
def _known_white(colour, x0, y0, res, cx, cy, known, x, y):
    """Is (x, y) within known (m) of (cx, cy), in a white cell of colour?"""
    if (x - cx) ** 2 + (y - cy) ** 2 > known * known:
        return False
    i, j = _cell(x, y, x0, y0, res, colour.shape[0], colour.shape[1])
    return i >= 0 and colour[i, j] == WHITE


@njit(cache=True, no_cfunc_wrapper=True)
def loiter_turn(colour, x0, y0, res, cx, cy, known, x, y, psi, kmax):
    """The loiter circle from pose (x, y, psi) on curvature kmax (1/m): +1 when the left
    turn's circle lies in known white cells (sampled at most a quarter cell apart, SPEC
    R25's check), else -1 when the right one does, else 0."""
    length = 2.0 * math.pi / kmax
    samples = max(8, math.ceil(length / (0.25 * res)))
    for turn in (1.0, -1.0):
        clear = True
        for m in range(1, samples + 1):
            ex, ey, _ = arc_point(x, y, psi, turn * kmax, length * m / samples)
            if not _known_white(colour, x0, y0, res, cx, cy, known, ex, ey):
                clear = False
                break
        if clear:
            return int(turn)
    return 0


@njit(cache=True, no_cfunc_wrapper=True)
def to_row(arcs, leg, flown, c):
    """The plan length (m) from an agent flown (m) along row leg of a plan (arcs (m, 3):
    its rows' psi, curvature, length) to row c's start."""
    if c <= leg:
        return 0.0
    rest = arcs[leg, 2] - min(max(flown, 0.0), arcs[leg, 2])
    for r in range(leg + 1, c):
        rest += arcs[r, 2]
    return rest


@njit(cache=True, no_cfunc_wrapper=True)
def horizon_due(px, py, xy, arcs, m, leg, row, ahead):
    """Is the agent at (px, py), on row leg of its hybrid plan of m rows (xy, arcs as
    commit_row), within ahead (m) of plan of the start of row, its committed horizon?
    Returns (due, the length flown along row leg, m)."""
    flown = 0.0
    if leg < m - 1:
        flown = arc_projection(px, py, xy[leg, 0], xy[leg, 1], arcs[leg, 0], arcs[leg, 1],
                               arcs[leg, 2])[0]  # fmt: skip
    return to_row(arcs, leg, flown, row) < ahead, flown


@njit(cache=True, no_cfunc_wrapper=True)
def commit_row(colour, x0, y0, res, px, py, known, xy, arcs, m, leg, flown, ahead, kmax,
               ends_free):  # fmt: skip
    """The furthest row of a hybrid plan of m rows (xy (m, 2) their starts, arcs as
    to_row) the agent at (px, py), flown (m) along row leg, can commit to (see the
    module's docstring): at least ahead (m) of plan from it, reached through known
    white cells, with a loiter circle of curvature kmax clear from its start. Returns
    (row, turn: +1 left, -1 right); (NONE, 1) when the plan's rest lies in known white
    cells to its end and ends_free (it ends in B(p_g, D)): committed to its end; (NONE,
    0) when no row can be committed to."""
    last = known_rows(colour, x0, y0, res, px, py, known, xy, arcs, m, leg, flown)
    if last == m - 1 and ends_free:
        return NONE, 1
    for c in range(last, leg, -1):
        if to_row(arcs, leg, flown, c) < ahead:
            break
        turn = loiter_turn(colour, x0, y0, res, px, py, known, xy[c, 0], xy[c, 1], arcs[c, 0],
                           kmax)  # fmt: skip
        if turn != 0:
            return c, turn
    return NONE, 0


@njit(cache=True, no_cfunc_wrapper=True)
def known_rows(colour, x0, y0, res, px, py, known, xy, arcs, m, leg, flown):
    """The last row of a hybrid plan (as commit_row's) whose start the agent at (px,
    py), flown (m) along row leg, reaches through known white cells (sampled at most a
    quarter cell apart)."""
    for r in range(leg, m - 1):
        length = arcs[r, 2]
        samples = max(1, math.ceil(length / (0.25 * res)))
        for s in range(1, samples + 1):
            along = length * s / samples
            if r == leg and along < flown:
                continue
            ex, ey, _ = arc_point(xy[r, 0], xy[r, 1], arcs[r, 0], arcs[r, 1], along)
            if not _known_white(colour, x0, y0, res, px, py, known, ex, ey):
                return r
    return m - 1


def loiter_rows(xy: np.ndarray, arcs: np.ndarray, leg: int, c: int, turn: int,
                kmax: float) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """The plan an agent flies when it cannot commit further: its plan's rows leg .. c
    - 1 (xy (m, 2) starts, m; arcs (m, 3) psi, curvature, length: rad, 1/m, m), then
    from row c's start Q a loiter circle of curvature turn * kmax (1/m) in LOITER_ARCS
    quarter turns, ending at Q. Returns (xy (r, 2), arcs (r, 3))."""
    quarter = 0.5 * math.pi / kmax
    points, rows = [xy[r] for r in range(leg, c)], [arcs[r] for r in range(leg, c)]
    x, y, psi = float(xy[c, 0]), float(xy[c, 1]), float(arcs[c, 0])
    for _ in range(LOITER_ARCS):
        points.append(np.array([x, y]))
        rows.append(np.array([psi, turn * kmax, quarter]))
        x, y, psi = arc_point(x, y, psi, turn * kmax, quarter)
    points.append(np.array([x, y]))
    rows.append(np.array([psi, 0.0, 0.0]))
    return np.array(points), np.array(rows)


def uncommitted_cells(colour: np.ndarray, world: np.ndarray, position: tuple[float, float],
                      known: float, ahead: float, kmax: float, xy: np.ndarray,
                      arcs: np.ndarray, cells: np.ndarray) -> np.ndarray:  # fmt: skip
    """The cells (r, 2) of a fresh hybrid plan (xy (m, 2), arcs (m, 3) as commit_row's,
    cells (m, 2) their cells) that the agent at position (m), which could commit to none
    of its rows, must keep out of: its rows at least ahead (m) of plan from it, up to the
    last it reaches through cells known white (colour, world's x0, y0, res; known, m),
    from which no loiter circle of curvature kmax fits in the white cells at all, known
    or not. There the way is too narrow to turn in and leads beyond what the agent
    knows; a row that failed only for want of knowledge is left free."""
    x0, y0, res = world[:3]
    last = known_rows(colour, x0, y0, res, position[0], position[1], known, xy, arcs,
                      len(xy), 0, 0.0)  # fmt: skip
    rows = [r for r in range(1, last + 1) if to_row(arcs, 0, 0.0, r) >= ahead
            and loiter_turn(colour, x0, y0, res, position[0], position[1], np.inf, xy[r, 0],
                            xy[r, 1], arcs[r, 0], kmax) == 0]  # fmt: skip
    return cells[rows].reshape(-1, 2)
