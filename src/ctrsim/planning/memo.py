"""Plans already made, reused when an agent replans from the same cell on the same map."""

from __future__ import annotations

import numpy as np
from numba import njit

from ..engine.state import KEEP, copy_bytes, new_memo
from .plan import Plan, Planner

EMPTY, SEEN, KEPT = 0, 1, 2  # PlanMemo table entries: free; key seen once; copy kept
N_KEYS, N_COPIES, REUSED = 0, 1, 2  # PlanMemo.counts


@njit(cache=True, no_cfunc_wrapper=True)
def _memo_find(keys, tags, fingerprint, i, j, gi, gj):
    """Index in the open-addressing table of key (fingerprint, i, j, gi, gj), the map's
    fingerprint, the start cell and the goal cell, or of the free entry where it would
    go (the table is at most half full, so there is one)."""
    mask = keys.shape[0] - 1
    h = np.uint64(fingerprint) ^ (np.uint64(i) * np.uint64(0x9E3779B97F4A7C15))
    h ^= np.uint64(j) * np.uint64(0xC2B2AE3D27D4EB4F)
    h ^= np.uint64(gi * 65599 + gj) * np.uint64(0x165667B19E3779F9)
    t = np.int64((h ^ (h >> np.uint64(29))) & np.uint64(mask))
    while tags[t] != EMPTY:
        if (keys[t, 0] == fingerprint and keys[t, 1] == i and keys[t, 2] == j
                and keys[t, 3] == gi and keys[t, 4] == gj):  # fmt: skip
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
def memo_reuse(keys, tags, slots, copies, counts, fingerprint, i, j, gi, gj, colour):
    """The slot of a kept plan made on a map equal to colour from cell (i, j) to the goal
    cell (gi, gj), or -1; the arrays are the fields of that name of a state.Memo."""
    t = _memo_find(keys, tags, fingerprint, i, j, gi, gj)
    if tags[t] != KEPT or not _equal(copies[slots[t]], colour):
        return -1
    counts[REUSED] += 1
    return slots[t]


class PlanMemo:
    """Plans already made, reused when an agent replans from the same cell on the same map.

    An agent that is stuck (a pocket, a deadlock loop) replans at nearly every step from
    a few cells on a few maps that recur; a plan is a function of (map, cell, goal cell)
    only (one planner: one world), so an earlier plan made from an equal map and cell is
    the fresh plan (SPEC R6 allows the reuse). The map's fingerprint finds candidates;
    a stored copy of the map, compared whole, decides. A copy is kept only for a
    (fingerprint, cell) seen twice, so runs without repeats pay a table lookup. When the
    copies and their kept plans would pass max_bytes (or the keys max_keys) the memo
    starts afresh.

    Everything lives in the arrays of a state.Memo (`memo`), so the compiled step reuses
    plans itself (memo_reuse); slot s of its copies holds the map, plans[s] the Plan
    (None: no path), and its kept_* arrays the waypoints, their centres and the escape
    prefix (n_wp 0: no path). Plans with more than KEEP waypoints or escape cells are not
    kept.
    """

    KEEP = KEEP

    def __init__(self, planner: Planner, shape: tuple[int, int], max_bytes: int = 32 << 20,
                 max_keys: int = 1 << 16) -> None:  # fmt: skip
        self.planner = planner
        self.max_keys = max_keys
        self.memo = new_memo(shape, max_bytes, max_keys)
        self.plans: list[Plan | None] = [None] * self.memo.copies.shape[0]

    @staticmethod
    def copy_bytes(shape: tuple[int, int]) -> int:
        """Bytes a kept copy takes: the map, and its plan's waypoints and escape prefix."""
        return copy_bytes(shape)

    @property
    def tags(self) -> np.ndarray:
        """The table's entries: EMPTY, SEEN or KEPT."""
        return self.memo.tags

    @property
    def counts(self) -> np.ndarray:
        """Keys, copies and reuses (N_KEYS, N_COPIES, REUSED)."""
        return self.memo.counts

    @property
    def reused(self) -> int:
        """How many plans were reused."""
        return int(self.memo.counts[REUSED])

    def plan(self, colour: np.ndarray, start: tuple[int, int], fingerprint: int,
             goal: tuple[int, int] | None = None) -> Plan | None:  # fmt: skip
        """The plan Planner.plan(colour, start, goal) gives, made now or reused (goal
        None: the planner's goal as it stands)."""
        key = (fingerprint, *start, *(self.planner.goal if goal is None else goal))
        m = self.memo
        s = memo_reuse(m.keys, m.tags, m.slots, m.copies, m.counts, *key, colour)
        if s >= 0:
            return self.plans[s]
        plan = self.planner.plan(colour, start, key[3:])
        t = _memo_find(m.keys, m.tags, *key)
        tag = m.tags[t]
        if tag == EMPTY:  # first time: remember the key only
            if m.counts[N_KEYS] >= self.max_keys:
                t = self._clear(key)
            self._add(t, key, SEEN)
        elif self._fits(plan):  # seen before (or another map, same fingerprint): keep a copy
            if tag == SEEN:
                if m.counts[N_COPIES] == len(self.plans):
                    t = self._clear(key)
                    self._add(t, key, SEEN)
                m.tags[t] = KEPT
                m.slots[t] = m.counts[N_COPIES]
                m.counts[N_COPIES] += 1
            self._keep(int(m.slots[t]), colour, plan)
        return plan

    def _fits(self, plan: Plan | None) -> bool:
        return plan is None or max(len(plan.waypoints), plan.n_escape) <= self.KEEP

    def _add(self, t: int, key: tuple[int, ...], tag: int) -> None:
        self.memo.keys[t] = key
        self.memo.tags[t] = tag
        self.memo.counts[N_KEYS] += 1

    def _keep(self, s: int, colour: np.ndarray, plan: Plan | None) -> None:
        m = self.memo
        m.copies[s] = colour
        self.plans[s] = plan
        n_wp = 0 if plan is None else len(plan.waypoints)
        m.kept_n_wp[s] = n_wp
        if plan is not None:
            m.kept_wp[s, :n_wp] = plan.waypoints
            m.kept_xy[s, :n_wp] = plan.targets
            m.kept_n_escape[s] = plan.n_escape
            m.kept_escape[s, : plan.n_escape] = plan.cells[: plan.n_escape]

    def _clear(self, key: tuple[int, ...]) -> int:
        """Forget every key and copy; return where key (fingerprint, i, j, gi, gj) now
        goes."""
        m = self.memo
        m.tags[:] = EMPTY
        m.counts[N_KEYS] = 0
        m.counts[N_COPIES] = 0
        self.plans = [None] * len(self.plans)
        return int(_memo_find(m.keys, m.tags, *key))
