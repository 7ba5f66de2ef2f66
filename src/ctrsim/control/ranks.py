"""Ranks (SPEC R9): the agents ordered by rank, as the laws read them."""

from __future__ import annotations

from numba import njit


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def order_by_rank(rank, by_rank):
    """The agents by rank (n,) into by_rank (n,), those without one (rank 0) last by index:
    a stable argsort of rank (ranks 1 .. n; agents that hold one rank in index order)."""
    n = rank.shape[0]
    at = 0
    for r in range(1, n + 1):
        for i in range(n):
            if rank[i] == r:
                by_rank[at] = i
                at += 1
    for i in range(n):
        if rank[i] == 0:
            by_rank[at] = i
            at += 1


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def lower_ranked(i, by_rank):
    """The agents ranked before agent i in by_rank (n,), those it avoids (SPEC R12): the
    first k - 1 of by_rank for rank k when every rank up to k is held."""
    at = 0
    while by_rank[at] != i:
        at += 1
    return by_rank[:at]
