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

if TYPE_CHECKING:
    from ..scenario import Scenario

RING_STEPS = 2048  # steps the ring holds between two takes (a multiple of sim.CHUNK)
GUST_ROWS = 101  # steps of gusts drawn ahead: one compiled call's (sim.CHUNK) and one


def ring_rows(s: Scenario) -> int:
    """Rows of a run's trajectory arrays: steps + 1, or with record_every > 1 a ring of
    RING_STEPS + 1 steps (fewer for a shorter run)."""
    return s.steps + 1 if s.sim.record_every == 1 else min(s.steps + 1, RING_STEPS + 1)


def kept_count(steps: int, every: int) -> int:
    """How many of steps 0 .. steps a run keeps: 0, every, 2 every, ..., and the last."""
    return steps // every + 1 + (steps % every != 0)


def kept_steps(last: int, every: int) -> np.ndarray:
    """The kept step numbers of a run that ended at step last, shape (kept_count,)."""
    kept = np.arange(0, last + 1, every)
    return kept if kept[-1] == last else np.append(kept, last)


class Recorder:
    """The kept steps of a run recording every k-th step (k > 1), and the Tally of all.

    take(positions, phase, first) gets rows for steps first, first + 1, ... (positions
    (m, n, dim) in m, phase (m, n)), in order, each step once; finish(last) returns the
    times (s), positions, phases and the Tally's figures of steps 0 .. last."""

    def __init__(self, s: Scenario) -> None:
        self.s = s
        self.every = s.sim.record_every
        rows = kept_count(s.steps, self.every)
        self.positions = np.empty((rows, s.n_agents, s.dim))
        self.phase = np.empty((rows, s.n_agents), np.int8)
        self.heading = np.empty((rows, s.n_agents))
        self.turn = np.empty((rows if s.fixed_wing else 1, s.n_agents))  # fixed-wing only
        self.own = s.records_estimate  # estimates kept (SPEC R22)
        self.estimate = np.empty((rows if self.own else 1, s.n_agents, s.dim))
        self.filled = 0
        self.next = 0  # the first step not yet taken
        self.tally = Tally(s)
        self.block: tuple = (0, np.empty((0, s.n_agents, s.dim)), None, None)

    def take(self, positions: np.ndarray, phase: np.ndarray, heading: np.ndarray,
             turn: np.ndarray, first: int, estimate: np.ndarray | None = None) -> None:  # fmt: skip
        """Take the rows of steps first .. first + m - 1 (first is the next step due):
        positions (m, n, dim), phase, heading and turn rate (m, n; the turn rate of the
        run's last step is nan), and the own estimates (m, n, dim) when they are kept."""
        if first != self.next:
            raise ValueError(f"step {first} taken where step {self.next} is due")
        offset = -first % self.every  # the first row whose step is a multiple of every
        rows = slice(offset, None, self.every)
        m = len(positions[rows])
        arrays = [(self.positions, positions), (self.phase, phase), (self.heading, heading)]
        if self.s.fixed_wing:
            arrays.append((self.turn, turn))
        if self.own:
            arrays.append((self.estimate, estimate))
        for kept, taken in arrays:
            kept[self.filled : self.filled + m] = taken[rows]
        self.last = tuple(taken[-1].copy() for _, taken in arrays)
        self.filled += m
        self.block = (first, positions, heading, turn)
        self.next = first + len(positions)
        self._feed()

    def _feed(self) -> None:
        """Give the Tally the rows of the last block it has not had: all of them, or
        those a Ctrl-C in the middle of the last take kept from it."""
        first, positions, heading, turn = self.block
        done = self.tally.received - first
        if done < len(positions):
            self.tally.add(positions[done:], heading[done:], turn[done:])

    def finish(self) -> dict[str, Any]:
        """The Result's fields of what was taken: t (T,), positions (T, n, dim), phase
        (T, n), heading (T, n), turn_rate (T - 1, n; fixed-wing only, else None),
        estimate (T, n, dim; with own_position_noise, else None) and the streamed
        figures; the last step taken is kept whatever its number. The Recorder is left
        as it was (finish may be asked again, and more taken after)."""
        self._feed()
        last = self.next - 1
        kept = [self.positions, self.phase, self.heading]
        kept += [self.turn] if self.s.fixed_wing else []
        kept += [self.estimate] if self.own else []
        arrays = [a[: self.filled] for a in kept]
        if last % self.every:  # the last step, off the stride: appended to copies
            arrays = [np.concatenate([a, v[None]]) for a, v in zip(arrays, self.last, strict=True)]
        positions, phase, heading = arrays[:3]
        extra = arrays[3:]
        turn = extra.pop(0)[:-1] if self.s.fixed_wing else None
        return {"t": kept_steps(last, self.every) * self.s.sim.dt, "positions": positions,
                "phase": phase, "heading": heading, "turn_rate": turn,
                "estimate": extra[0] if self.own else None,
                "streamed": self.tally.figures()}  # fmt: skip
