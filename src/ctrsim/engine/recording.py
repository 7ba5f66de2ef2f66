"""What a run keeps of its steps (sim.record_every): every k-th step and the last.

A run that records every step writes its trajectory in place. One that records every
k-th step (k > 1) has the compiled step write into a ring of a few thousand steps; each
time the ring fills, a Recorder takes the new steps: it keeps the k-th ones and feeds
all of them to a Tally (ctrsim.results.metrics), so the metrics still cover every step while
memory grows by 1/k of the trajectory.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..results.metrics import Tally
from ..results.trajectory import COLUMNS, kept_count, kept_steps, recorded_columns

if TYPE_CHECKING:
    from ..scenario import Scenario

GUST_ROWS = 101  # steps of gusts drawn ahead: one compiled call's (sim.CHUNK) and one


class Recorder:
    """The kept steps of a run recording every k-th step (k > 1), and the Tally of all.

    take(rows, first, rank) gets the rows of steps first, first + 1, ... in order, each
    step once: a dict of the run's columns (ctrsim.results.trajectory), each (m, *row
    shape), with the run's ranks (n,) as they stand; finish() returns the times (s), the
    kept rows of every column and the Tally's figures of every step taken."""

    def __init__(self, s: Scenario) -> None:
        self.s = s
        self.every = s.sim.record_every
        rows = kept_count(s.steps, self.every)
        self.columns = recorded_columns(s)
        self.kept = {c.name: np.empty((rows, *c.row_shape(s)), c.dtype) for c in self.columns}
        self.filled = 0
        self.next = 0  # the first step not yet taken
        self.tally = Tally(s)
        self.block: tuple = (0, {"positions": np.empty((0, s.n_agents, s.dim))},
                             np.zeros(s.n_agents, np.int64))  # fmt: skip
        self.last: dict[str, np.ndarray] = {}

    def take(self, rows: dict[str, np.ndarray], first: int, rank: np.ndarray) -> None:
        """Take the rows of steps first .. first + m - 1 (first is the next step due):
        one array (m, *row shape) per recorded column (the turn rate of the run's last
        step is nan); columns the run does not record are ignored; rank (n,): the run's
        ranks as they stand (SPEC R21b: the slot order at each step)."""
        if first != self.next:
            raise ValueError(f"step {first} taken where step {self.next} is due")
        offset = -first % self.every  # the first row whose step is a multiple of every
        stride = slice(offset, None, self.every)
        m = len(rows["positions"][stride])
        for name, kept in self.kept.items():
            kept[self.filled : self.filled + m] = rows[name][stride]
        self.last = {name: rows[name][-1].copy() for name in self.kept}
        self.filled += m
        self.block = (first, rows, np.array(rank, np.int64))
        self.next = first + len(rows["positions"])
        self._feed()

    def _feed(self) -> None:
        """Give the Tally the rows of the last block it has not had: all of them, or
        those a Ctrl-C in the middle of the last take kept from it."""
        first, rows, rank = self.block
        done = self.tally.received - first
        if done < len(rows["positions"]):
            self.tally.add({name: rows[name][done:] for name in rows if name in self.kept},
                           rank)  # fmt: skip

    def finish(self) -> dict[str, Any]:
        """The Result's fields of what was taken: t (T,), every recorded column (T rows,
        or T - 1 for those between steps; None for the others, see
        ctrsim.results.trajectory) and the streamed figures; the last step taken is kept
        whatever its number. The Recorder is left as it was (finish may be asked again,
        and more taken after)."""
        self._feed()
        last = self.next - 1
        out: dict[str, Any] = {"t": kept_steps(last, self.every) * self.s.sim.dt}
        out |= {c.name: None for c in COLUMNS}
        for c in self.columns:
            kept = self.kept[c.name][: self.filled]
            if last % self.every:  # the last step, off the stride: appended to copies
                kept = np.concatenate([kept, self.last[c.name][None]])
            out[c.name] = kept[:-1] if c.between_steps else kept
        return {**out, "streamed": self.tally.figures()}
