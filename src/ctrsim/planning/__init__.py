"""Phase-1 planning: A* on the agent's map (R4, R4b) and waypoint pruning (R5)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ..arrays import lazy_zeros
from ..geometry import GRAY, WHITE, segment_clear
from .astar import GOAL_BALL, GOAL_CELL, GOAL_WHITE, Workspace, astar, search
from .waypoints import prune, waypoints

__all__ = ["Plan", "PlanMemo", "Planner", "astar", "waypoints"]


@njit(cache=True, no_cfunc_wrapper=True)
def _copy_path(lin, n, ny, out, at):
    """Append n linear cell indices as (i, j) rows of out from row at; return the new end."""
    for k in range(n):
        out[at + k, 0] = lin[k] // ny
        out[at + k, 1] = lin[k] % ny
    return at + n


@njit(cache=True, no_cfunc_wrapper=True)
def _make_plan(colour, si, sj, gi, gj, world, info, pos, heap, lin, generation, cells, wp, wc, xy):
    """R4 + R4b + R5 in one call: write S into cells, the waypoints' indices into wp,
    their cells into wc and their cell centres (world coordinates) into xy.

    Returns (len(S), escape prefix length, number of waypoints); len(S) = 0 when there is
    no path.
    """
    # SPEC R4b: a start that is not white first escapes through non-black cells to the
    # nearest white one; then SPEC R4: to the target's cell, or to any white cell inside
    # B(p_g, D) when that cell is not white. One search call site for both (each call
    # site of the big search kernel costs compile time), with int64 arguments only
    # (literals would each make numba compile a specialisation).
    ny = colour.shape[1]
    n_cells = np.int64(0)
    n_escape = np.int64(0)
    escape = colour[si, sj] != WHITE
    goal_mode = np.int64(GOAL_CELL if colour[gi, gj] == WHITE else GOAL_BALL)
    for leg in range(2 if escape else 1):
        first = escape and leg == 0
        max_pass = np.int64(GRAY if first else WHITE)
        mode = np.int64(GOAL_WHITE) if first else goal_mode
        n = search(colour, max_pass, si, sj, mode, gi, gj, world, info, pos, heap, lin, generation)
        if n == 0:
            return n, n, n
        # the escape's last cell starts the rest of the path, so it is copied once
        n_cells = _copy_path(lin, n - 1 if first else n, ny, cells, n_cells)
        if first:
            n_escape = n_cells
            si, sj = lin[n - 1] // ny, lin[n - 1] % ny
    n_wp = prune(cells[:n_cells], n_escape, colour, wp)
    for k in range(n_wp):  # xy as geometry.cell_centre: origin + (cell + 0.5) * resolution
        wc[k, 0] = cells[wp[k], 0]
        wc[k, 1] = cells[wp[k], 1]
        xy[k, 0] = world[0] + (wc[k, 0] + 0.5) * world[2]
        xy[k, 1] = world[1] + (wc[k, 1] + 0.5) * world[2]
    return n_cells, n_escape, n_wp


@njit(cache=True, no_cfunc_wrapper=True)
def _plan_clear(colour, w, leg, ci, cj, free):
    """Are the agent's cell -> W_leg and every segment W_leg -> ... -> W_M unobstructed?"""
    if leg < w.shape[0] and not segment_clear(colour, ci, cj, w[leg, 0], w[leg, 1], free):
        return False
    for k in range(leg, w.shape[0] - 1):
        if not segment_clear(colour, w[k, 0], w[k, 1], w[k + 1, 0], w[k + 1, 1], free):
            return False
    return True


@dataclass(frozen=True)
class Plan:
    """A planned path S (cells), its R4b escape prefix length, its waypoints W (cells),
    and W's cell centres in world coordinates (what law (9) flies to)."""

    cells: np.ndarray
    n_escape: int
    waypoints: np.ndarray
    targets: np.ndarray


class Planner:
    """Plans on any agent map of one world; owns the reusable work arrays."""

    def __init__(self, shape: tuple[int, int], world: np.ndarray, goal: tuple[int, int]) -> None:
        self.ws = Workspace(shape)
        n = shape[0] * shape[1]
        self.cells = np.zeros((n, 2), np.int64)
        self.wp = np.zeros(n + 1, np.int64)
        self.wc = np.zeros((n + 1, 2), np.int64)
        self.xy = np.zeros((n + 1, 2))
        self.world = np.asarray(world, np.float64)  # x0, y0, res, gx, gy, D
        self.goal = goal
        self._args = (goal[0], goal[1], self.world, *self.ws.arrays, self.ws.generation,
                      self.cells, self.wp, self.wc, self.xy)  # fmt: skip

    def plan(self, colour: np.ndarray, start: tuple[int, int]) -> Plan | None:
        """A fresh plan from start on colour (R4, R4b, R5), or None when no path exists."""
        n, n_escape, n_wp = _make_plan(colour, start[0], start[1], *self._args)
        if n == 0:
            return None
        cells = self.cells[:n].copy()
        return Plan(cells, n_escape, self.wc[:n_wp].copy(), self.xy[:n_wp].copy())

    def clear_from(self, plan: Plan, leg: int, colour: np.ndarray, cell: tuple[int, int]) -> bool:
        """Is the rest of plan, from the agent's cell through W_leg to W_M, unobstructed?

        SPEC R6 "on-conflict"; cells of the plan's R4b escape prefix count as white.
        """
        free = plan.cells[: plan.n_escape]
        return bool(_plan_clear(colour, plan.waypoints, leg, cell[0], cell[1], free))


EMPTY, SEEN, KEPT = 0, 1, 2  # PlanMemo table entries: free; key seen once; copy kept
N_KEYS, N_COPIES, REUSED = 0, 1, 2  # PlanMemo.counts


@njit(cache=True, no_cfunc_wrapper=True)
def _memo_find(keys, tags, fingerprint, i, j):
    """Index in the open-addressing table of key (fingerprint, i, j), or of the free entry
    where it would go (the table is at most half full, so there is one)."""
    mask = keys.shape[0] - 1
    h = np.uint64(fingerprint) ^ (np.uint64(i) * np.uint64(0x9E3779B97F4A7C15))
    h ^= np.uint64(j) * np.uint64(0xC2B2AE3D27D4EB4F)
    t = np.int64((h ^ (h >> np.uint64(29))) & np.uint64(mask))
    while tags[t] != EMPTY:
        if keys[t, 0] == fingerprint and keys[t, 1] == i and keys[t, 2] == j:
            return t
        t = (t + 1) & mask
    return t


@njit(cache=True, no_cfunc_wrapper=True)
def _equal(a, b):
    """Are two uint8 arrays of one shape equal? Blocks of branch-free compares (a boolean
    OR vectorises; an integer one, widened by numba, hardly), stopping at the first block
    that differs. Each block is a slice indexed from 0, so no index can be negative and
    numba's wrap-around of negative indices (which blocks vectorising) never applies."""
    x = a.reshape(a.size)
    y = b.reshape(b.size)
    for lo in range(0, x.size, 4096):
        xs = x[lo : lo + 4096]
        ys = y[lo : lo + 4096]
        differ = False
        for k in range(xs.size):
            differ |= xs[k] != ys[k]
        if differ:
            return False
    return True


@njit(cache=True, no_cfunc_wrapper=True)
def memo_reuse(keys, tags, slots, copies, counts, fingerprint, i, j, colour):
    """The slot of a kept plan made on a map equal to colour from cell (i, j), or -1."""
    t = _memo_find(keys, tags, fingerprint, i, j)
    if tags[t] != KEPT or not _equal(copies[slots[t]], colour):
        return -1
    counts[REUSED] += 1
    return slots[t]


class PlanMemo:
    """Plans already made, reused when an agent replans from the same cell on the same map.

    An agent that is stuck (a pocket, a deadlock loop) replans at nearly every step from
    a few cells on a few maps that recur; a plan is a function of (map, cell) only (one
    planner: one world and goal), so an earlier plan made from an equal map and cell is
    the fresh plan (SPEC R6 allows the reuse). The map's fingerprint finds candidates;
    a stored copy of the map, compared whole, decides. A copy is kept only for a
    (fingerprint, cell) seen twice, so runs without repeats pay a table lookup. When the
    copies and their kept plans would pass max_bytes (or the keys max_keys) the memo
    starts afresh.

    Everything lives in arrays, so the compiled step loop reuses plans itself
    (memo_reuse); slot s of the copies holds the map, plans[s] the Plan (None: no path),
    and the kept_* arrays its waypoints, their centres and its escape prefix (n_wp 0: no
    path). Plans with more than KEEP waypoints or escape cells are not kept.
    """

    KEEP = 128

    def __init__(self, planner: Planner, shape: tuple[int, int], max_bytes: int = 32 << 20,
                 max_keys: int = 1 << 16) -> None:  # fmt: skip
        self.planner = planner
        self.max_keys = max_keys
        size = 1 << (2 * max_keys - 1).bit_length()  # a power of two, at least 2 max_keys
        self.keys = lazy_zeros((size, 3), np.int64)
        self.tags = lazy_zeros((size,), np.int8)
        self.slots = lazy_zeros((size,), np.int64)
        n = max(1, max_bytes // self.copy_bytes(shape))  # 726 of 200 x 200 cells, 33 of 1e6
        self.copies = lazy_zeros((n, *shape), np.uint8)
        self.kept_n_wp = lazy_zeros((n,), np.int64)
        self.kept_wp = lazy_zeros((n, self.KEEP, 2), np.int64)
        self.kept_xy = lazy_zeros((n, self.KEEP, 2), np.float64)
        self.kept_n_escape = lazy_zeros((n,), np.int64)
        self.kept_escape = lazy_zeros((n, self.KEEP, 2), np.int64)
        self.plans: list[Plan | None] = [None] * n
        self.counts = np.zeros(3, np.int64)

    @classmethod
    def copy_bytes(cls, shape: tuple[int, int]) -> int:
        """Bytes a kept copy takes: the map, and its plan's waypoints and escape prefix."""
        return shape[0] * shape[1] + 3 * 16 * cls.KEEP + 16

    @property
    def reused(self) -> int:
        """How many plans were reused."""
        return int(self.counts[REUSED])

    def arrays(self) -> tuple:
        """The arrays of memo_reuse and of a kept plan, for the compiled step loop."""
        return (self.keys, self.tags, self.slots, self.copies, self.counts, self.kept_n_wp,
                self.kept_wp, self.kept_xy, self.kept_n_escape, self.kept_escape)  # fmt: skip

    def plan(self, colour: np.ndarray, start: tuple[int, int], fingerprint: int) -> Plan | None:
        """The plan Planner.plan(colour, start) gives, made now or reused."""
        i, j = start
        s = memo_reuse(self.keys, self.tags, self.slots, self.copies, self.counts,
                       fingerprint, i, j, colour)  # fmt: skip
        if s >= 0:
            return self.plans[s]
        plan = self.planner.plan(colour, start)
        t = _memo_find(self.keys, self.tags, fingerprint, i, j)
        tag = self.tags[t]
        if tag == EMPTY:  # first time: remember the key only
            if self.counts[N_KEYS] >= self.max_keys:
                t = self._clear(fingerprint, i, j)
            self._add(t, fingerprint, i, j, SEEN)
        elif self._fits(plan):  # seen before (or another map, same fingerprint): keep a copy
            if tag == SEEN:
                if self.counts[N_COPIES] == len(self.plans):
                    t = self._clear(fingerprint, i, j)
                    self._add(t, fingerprint, i, j, SEEN)
                self.tags[t] = KEPT
                self.slots[t] = self.counts[N_COPIES]
                self.counts[N_COPIES] += 1
            self._keep(int(self.slots[t]), colour, plan)
        return plan

    def _fits(self, plan: Plan | None) -> bool:
        return plan is None or max(len(plan.waypoints), plan.n_escape) <= self.KEEP

    def _add(self, t: int, fingerprint: int, i: int, j: int, tag: int) -> None:
        self.keys[t] = (fingerprint, i, j)
        self.tags[t] = tag
        self.counts[N_KEYS] += 1

    def _keep(self, s: int, colour: np.ndarray, plan: Plan | None) -> None:
        self.copies[s] = colour
        self.plans[s] = plan
        m = 0 if plan is None else len(plan.waypoints)
        self.kept_n_wp[s] = m
        if plan is not None:
            self.kept_wp[s, :m] = plan.waypoints
            self.kept_xy[s, :m] = plan.targets
            self.kept_n_escape[s] = plan.n_escape
            self.kept_escape[s, : plan.n_escape] = plan.cells[: plan.n_escape]

    def _clear(self, fingerprint: int, i: int, j: int) -> int:
        """Forget every key and copy; return where key (fingerprint, i, j) now goes."""
        self.tags[:] = EMPTY
        self.counts[N_KEYS] = 0
        self.counts[N_COPIES] = 0
        self.plans = [None] * len(self.plans)
        return int(_memo_find(self.keys, self.tags, fingerprint, i, j))
