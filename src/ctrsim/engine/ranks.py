"""Phases and ranks in the step (SPEC R9, and R29's claimed ranks): the phase switches of
the step's stage (1), and the events of the ranks the link stage claimed."""

from __future__ import annotations

from numba import njit

from ..control.phases import PHASE_FORMATION, PHASE_TRANSIT
from ..control.ranks import order_by_rank
from .events import PHASE_SWITCH, RANK_CHANGE, RANK_CONFLICT, log_event


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def switch_phases(k, distance, radius, phase, in_transit, rank, by_rank, hears, entered, rows,
                  xs, cursor):  # fmt: skip
    """SPEC R9: phase-1 agents within D of p_g (distance (n,), m; radius D) switch to
    phase 2 and take the next rank, ties in one step to the lower index. When agents
    hear each other (hears, SPEC R29) no rank is given here: the step each one entered
    goes into entered (n,), and the link stage claims the rank (log_news logs it)."""
    ranked = 0
    for i in range(rank.shape[0]):  # not rank.max(): numba's takes a second to compile
        ranked = max(ranked, rank[i])
    switched = False
    for i in range(rank.shape[0]):
        if phase[i] == PHASE_TRANSIT and distance[i] <= radius:
            phase[i] = PHASE_FORMATION
            in_transit[i] = False
            if hears:
                entered[i] = k
                continue
            ranked += 1
            rank[i] = ranked
            switched = True
            log_event(rows, xs, cursor, k, i, PHASE_SWITCH, ranked, 0, 0.0)
    if switched:
        order_by_rank(rank, by_rank)


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def log_news(k, news, rows, xs, cursor):
    """The events of the ranks claimed and changed at step k (SPEC R29), from the link's
    news (n, 4: rank claimed or 0, the agent heard holding the same rank or -1, the rank
    held, the rank taken; state.Link.news)."""
    for i in range(news.shape[0]):
        if news[i, 0] > 0:
            log_event(rows, xs, cursor, k, i, PHASE_SWITCH, news[i, 0], 0, 0.0)
        if news[i, 1] >= 0:
            log_event(rows, xs, cursor, k, i, RANK_CONFLICT, news[i, 2], news[i, 1], 0.0)
            log_event(rows, xs, cursor, k, i, RANK_CHANGE, news[i, 3], news[i, 2], 0.0)
