"""Cyclic-behaviour (deadlock) detection, SPEC R8 and the paper's Remark 3."""

from __future__ import annotations

import numpy as np
from numba import njit

MAX_GROWTH = 4  # cells by which a deadlocked agent's avoidance region may grow (R8)


@njit(cache=True, no_cfunc_wrapper=True)
def _update(k, distance, active, best, ring, since, window, threshold, hits):
    """One step of DeadlockDetector.update; writes the agents hit into hits, returns how many."""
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


class DeadlockDetector:
    """Flags phase-1 agents whose best distance to the target stalls.

    An agent is in deadlock at step k when its best distance so far has improved by less
    than `threshold` (vbar T_dl / 10) over the last `window` steps (T_dl / dt). After a
    detection the agent's window starts afresh, so a lasting deadlock is reported once
    per T_dl.
    """

    def __init__(self, n: int, window: int, threshold: float) -> None:
        self.window = window
        self.threshold = float(threshold)
        self.best = np.full(n, np.inf)
        self.ring = np.full((window + 1, n), np.inf)  # best distance of the last window steps
        self.since = np.zeros(n, np.int64)  # step from which each agent's window runs
        self._hits = np.zeros(n, np.int64)

    def update(self, k: int, distance: np.ndarray, active: np.ndarray) -> list[int]:
        """Feed step k's distances to the target; return the active agents now deadlocked."""
        distance = np.asarray(distance, np.float64)
        m = _update(k, distance, np.asarray(active, np.bool_), self.best, self.ring, self.since,
                    self.window, self.threshold, self._hits)  # fmt: skip
        return self._hits[:m].tolist() if m else []
