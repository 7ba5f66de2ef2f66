"""The trajectory schema: what a run records, one table read by every part that holds a
trajectory (the run state, the recorder, the run loop, the reference engine, Result, the
run folder and the memory estimate).

A run records step k = 0 .. steps at t_k = k dt (SPEC R15): each column below has one
row per recorded step (turn_rate: one per step flown between two of them, so one fewer),
each row of the shape its axes name: "n" the agents, "dim" 2 or 3, "xy" 2. A column that a run
does not record is absent (None in a Result, no member in trajectory.npz). With
sim.record_every = k > 1 a run keeps every k-th step and the last (kept_count), recorded
through a ring of RING_STEPS steps.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..scenario import Scenario

PHASE_TRANSIT = 1  # phase 1: motion towards the target (Section III-A)
PHASE_FORMATION = 2  # phase 2: reconnaissance near the target (Section III-B)
RING_STEPS = 2048  # steps the ring holds between two takes (a multiple of the run's CHUNK)
TIME_BYTES = 8  # t, float64, one per recorded step


@dataclass(frozen=True)
class Column:
    """One recorded quantity: its name (the Result field and the trajectory.npz member),
    dtype, the axes of one row, unit, meaning, and when a run records it (None: always;
    else the name of the Scenario property, true for the runs that record it)."""

    name: str
    dtype: type
    axes: tuple[str, ...]
    unit: str
    doc: str
    when: str | None = None
    between_steps: bool = False  # one row per step flown: one fewer than the steps
    needs: str | None = None  # a capability of the run's slot modules (ctrsim.registry)

    def present(self, s: Scenario) -> bool:
        """Whether a run of s records this column."""
        if self.needs is not None and not s.has(self.needs):
            return False
        return self.when is None or bool(getattr(s, self.when))

    def row_shape(self, s: Scenario) -> tuple[int, ...]:
        """The shape of one row for scenario s."""
        sizes = {"n": s.n_agents, "dim": s.dim, "xy": 2}
        return tuple(sizes[a] for a in self.axes)

    def shape(self, s: Scenario, recorded: int) -> tuple[int, ...]:
        """The shape of the column for a run of s that recorded `recorded` steps."""
        rows = max(recorded - 1, 0) if self.between_steps else recorded
        return (rows, *self.row_shape(s))

    def row_bytes(self, s: Scenario) -> int:
        """Bytes one row takes for scenario s."""
        return int(np.dtype(self.dtype).itemsize * np.prod(self.row_shape(s), dtype=np.int64))


COLUMNS = (
    Column("positions", np.float64, ("n", "dim"), "m", "each agent's position at t_k"),
    Column("phase", np.int8, ("n",), "", "each agent's phase at t_k: 1 transit, 2 formation"),
    Column(
        "heading",
        np.float64,
        ("n",),
        "rad",
        "the air heading flown from t_k, counter-clockwise from +x (SPEC R16)",
    ),
    Column(
        "turn_rate",
        np.float64,
        ("n",),
        "rad/s",
        "the turn rate flown in step k (a vehicle with a turn-rate state, SPEC R16)",
        when="records_turn_rate",
        between_steps=True,
    ),
    Column(
        "airspeed",
        np.float64,
        ("n",),
        "m/s",
        "the airspeed flown in step k (an airspeed band, SPEC R27)",
        when="has_airspeed_band",
        between_steps=True,
    ),
    Column(
        "estimate",
        np.float64,
        ("n", "dim"),
        "m",
        "each agent's estimate of its own position at t_k (SPEC R22)",
        when="records_estimate",
    ),
    Column(
        "belief",
        np.float64,
        ("n", "xy"),
        "m",
        "where each agent believes the leader (the agent it believes holds rank 1) is at "
        "t_k, as its law would use it; nan where it believes itself the leader or in none "
        "(SPEC R29)",
        needs="hears",
    ),
    Column(
        "message_age",
        np.float64,
        ("n",),
        "s",
        "the age at t_k of the leader belief a follower's law uses, the leader beyond r_d; "
        "nan where none is used (SPEC R29)",
        needs="hears",
    ),
    Column(
        "heard",
        np.int8,
        ("n", "n"),
        "",
        "1 where agent i received a message from agent j at step k (SPEC R29)",
        needs="hears",
    ),
)
BY_NAME = {c.name: c for c in COLUMNS}
REQUIRED = tuple(c.name for c in COLUMNS
                 if c.when is None and c.needs is None and c.name != "heading")  # fmt: skip
# (folders written before the vehicle models (SPEC R16) have no heading)


def recorded_columns(s: Scenario) -> tuple[Column, ...]:
    """The columns a run of s records."""
    return tuple(c for c in COLUMNS if c.present(s))


def row_bytes(s: Scenario) -> int:
    """Bytes one recorded step of a run of s takes: every column it records, and t."""
    return sum(c.row_bytes(s) for c in recorded_columns(s)) + TIME_BYTES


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
