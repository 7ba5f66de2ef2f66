"""The events of a run: one builder per kind, and the compiled step's integer log of them.

The step logs an event as a row (step, agent, kind, a, b) with one float in Log.x;
`drain` turns the rows into Event objects. The reference engine builds the same
Events with the same builders.
"""

from __future__ import annotations

import math

from numba import njit

from ..results.result import Event
from .state import N_LOG, Log

# kinds of logged events; what a and b (and x) of each row hold
PHASE_SWITCH = 0  # a: the rank
DEADLOCK = 1  # x: the best distance
RESOLUTION = 2  # a: the growth in cells
REPLAN = 3  # a: the reason (REASONS), b: the memo slot of the plan
NO_PATH = 4  # a: 1 when a previous plan is kept, 0 when the agent flies at the target
AVOID = 5  # a: 1 as a separating turn starts, 0 as it ends; x: the predicted least distance
RANK_CONFLICT = 6  # a: the rank held, b: the agent heard holding it too (SPEC R29)
RANK_CHANGE = 7  # a: the rank taken, b: the rank held before (SPEC R29)
REASONS = ("initial", "map-change", "conflict")


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def log_event(rows, xs, cursor, k, agent, kind, a, b, x):
    """Append one event row (rows, xs, cursor: the fields of a state.Log)."""
    r = cursor[N_LOG]
    rows[r, 0] = k
    rows[r, 1] = agent
    rows[r, 2] = kind
    rows[r, 3] = a
    rows[r, 4] = b
    xs[r] = x
    cursor[N_LOG] = r + 1


def phase_switch(t: float, i: int, rank: int) -> Event:
    """Agent i entered B(p_g, D) at time t and took rank `rank` (SPEC R9)."""
    return Event(t, i, "phase_switch", {"rank": rank})


def deadlock(t: float, i: int, best: float, window: float) -> Event:
    """Agent i's best distance to p_g (m) has not improved enough over window s (R8)."""
    return Event(t, i, "deadlock", {"best_distance": best, "window": window})


def resolution(t: float, i: int, growth: int) -> Event:
    """Agent i's avoidance block grew to `growth` cells, and it remembers (R8)."""
    return Event(t, i, "deadlock_resolution", {"growth_cells": growth, "memory": "static"})


def replanned(t: float, i: int, reason: str, targets: list, arcs: list | None = None) -> Event:
    """Agent i flies a new plan with waypoints `targets` ([[x, y], ...], m); a hybrid
    plan (SPEC R25) also gives its arcs ([[psi, curvature, length], ...]: rad, 1/m, m,
    the arc flown from each point)."""
    detail = {"reason": reason, "waypoints": targets}
    return Event(t, i, "replan", detail if arcs is None else detail | {"arcs": arcs})


def no_path(t: float, i: int, had_plan: bool) -> Event:
    """SPEC R7: the agent keeps its previous plan, or flies straight at the target."""
    return Event(t, i, "no_path", {"fallback": "previous-plan" if had_plan else "direct"})


def loitered(t: float, i: int, at: list) -> Event:
    """SPEC R25's safety: agent i can commit to no plan beyond its committed horizon
    at = [x, y] (m), and flies a loiter circle from there (ctrsim.planning.horizon)."""
    return Event(t, i, "loiter", {"at": at})


def avoided(t: float, i: int, started: bool, gap: float) -> Event:
    """SPEC R25b: agent i starts (or ends) a separating turn; gap (m) is the least
    distance predicted under its law's command then (None: no agent left in sight)."""
    predicted = gap if math.isfinite(gap) else None
    return Event(t, i, "avoid", {"state": "start" if started else "end",
                                 "predicted_distance": predicted})  # fmt: skip


def rank_conflict(t: float, i: int, rank: int, other: int) -> Event:
    """SPEC R29: agent i heard agent `other`, which entered B(p_g, D) before it, holding
    its rank `rank`."""
    return Event(t, i, "rank_conflict", {"rank": rank, "other": other})


def rank_change(t: float, i: int, rank: int, before: int) -> Event:
    """SPEC R29: agent i gave up rank `before` for `rank`, the lowest it believes free."""
    return Event(t, i, "rank_change", {"rank": rank, "previous_rank": before})


def drain(log: Log, dt: float, window: float, kept: list) -> list[Event]:
    """The Events of the rows logged in log (emptied); step k's time is k dt (s, as
    t_k of the run), window the deadlock window (s), kept[s] the Plan of memo slot s."""
    used = int(log.cursor[N_LOG])
    if used == 0:
        return []
    out = []
    for k, i, kind, a, b, x in zip(*log.rows[:used].T.tolist(), log.x[:used].tolist(),
                                   strict=True):  # fmt: skip
        t = k * dt
        if kind == PHASE_SWITCH:
            out.append(phase_switch(t, i, a))
        elif kind == DEADLOCK:
            out.append(deadlock(t, i, x, window))
        elif kind == RESOLUTION:
            out.append(resolution(t, i, a))
        elif kind == REPLAN:
            out.append(replanned(t, i, REASONS[a], kept[b].targets.tolist()))
        elif kind == AVOID:
            out.append(avoided(t, i, bool(a), x))
        elif kind == RANK_CONFLICT:
            out.append(rank_conflict(t, i, a, b))
        elif kind == RANK_CHANGE:
            out.append(rank_change(t, i, a, b))
        else:
            out.append(no_path(t, i, bool(a)))
    log.cursor[N_LOG] = 0
    return out
