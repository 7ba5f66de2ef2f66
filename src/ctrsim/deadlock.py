"""Cyclic-behaviour (deadlock) detection, SPEC R8 and the paper's Remark 3."""

from __future__ import annotations

import numpy as np

MAX_GROWTH = 4  # cells by which a deadlocked agent's avoidance region may grow (R8)


class DeadlockDetector:
    """Flags phase-1 agents whose best distance to the target stalls.

    An agent is in deadlock at step k when its best distance so far has improved by less
    than `threshold` (vbar T_dl / 10) over the last `window` steps (T_dl / dt). After a
    detection the agent's window starts afresh, so a lasting deadlock is reported once
    per T_dl.
    """

    def __init__(self, n: int, window: int, threshold: float) -> None:
        self.window = window
        self.threshold = threshold
        self.best = np.full(n, np.inf)
        self.ring = np.full((window + 1, n), np.inf)  # best distance of the last window steps
        self.since = np.zeros(n, np.int64)  # step from which each agent's window runs

    def update(self, k: int, distance: np.ndarray, active: np.ndarray) -> list[int]:
        """Feed step k's distances to the target; return the active agents now deadlocked."""
        np.minimum(self.best, distance, out=self.best)
        self.ring[k % (self.window + 1)] = self.best
        if k < self.window:
            return []
        before = self.ring[(k - self.window) % (self.window + 1)]
        stalled = active & (k - self.since >= self.window)
        stalled &= before - self.best < self.threshold
        hits = [int(i) for i in np.flatnonzero(stalled)]
        self.since[hits] = k
        return hits
