"""Cyclic-behaviour (deadlock) detection, SPEC R8 and the paper's Remark 3."""

from __future__ import annotations

from numba import njit

MAX_GROWTH = 4  # cells by which a deadlocked agent's avoidance region may grow (R8)


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def detect(k, distance, active, best, ring, since, hits, window, threshold):
    """Feed step k's distances to p_g (n,) to the detector (best, ring, since, hits: the
    fields of a state.Detector); write the active agents now in deadlock into hits and
    return how many.

    An agent is in deadlock at step k when its best distance so far has improved by less
    than threshold (vbar T_dl / 10) over the last window (T_dl / dt) steps; its window
    then starts afresh, so a lasting deadlock is reported once per T_dl.
    """
    n = best.shape[0]
    row = k % (window + 1)
    for i in range(n):
        best[i] = min(best[i], distance[i])
        ring[row, i] = best[i]
    if k < window:
        return 0
    before = (k - window) % (window + 1)
    m = 0
    for i in range(n):
        if active[i] and k - since[i] >= window and ring[before, i] - best[i] < threshold:
            since[i] = k
            hits[m] = i
            m += 1
    return m
