"""The result of a run: arrays, events, metrics; saving and loading a run folder."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..scenario import Scenario
from .trajectory import COLUMNS


@dataclass(frozen=True)
class Event:
    """Something that happened at time `time` to agent `agent` (-1: the run as a whole)."""

    time: float
    agent: int
    kind: str
    detail: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> str:
        """One line of events.jsonl."""
        return json.dumps(
            {"time": self.time, "agent": self.agent, "kind": self.kind, "detail": self.detail}
        )


@dataclass
class Result:
    """A run: the times t (T,) in s of its T recorded steps, the columns of the trajectory
    schema (ctrsim.results.trajectory: positions (T, n, dim) in m, phase (T, n), heading
    (T, n) in rad, and where the run records them turn_rate (T - 1, n) in rad/s and
    estimate (T, n, dim) in m; None where not), each agent's rank (n,) (0: it never
    entered B(p_g, D)) and the events.

    With sim.record_every = k > 1 the arrays hold every k-th step and the last, and
    streamed holds the figures of metrics.STREAMED over every step (metrics() uses them).

    timings (not saved) splits the wall time of a fresh compiled run into stages (seconds):
    "steps" (the compiled step) and "planning" (fresh plans, made from Python); the
    reference engine records none.
    """

    scenario: Scenario
    t: np.ndarray
    positions: np.ndarray
    phase: np.ndarray
    rank: np.ndarray
    events: list[Event]
    wall_time: float = 0.0
    timings: dict[str, float] = field(default_factory=dict, compare=False)  # s per stage
    streamed: dict[str, Any] | None = None  # metrics over every step (ctrsim.results.metrics.Tally)
    heading: np.ndarray | None = None  # (T, n) rad: the air heading flown from each step
    turn_rate: np.ndarray | None = None  # (T - 1, n) rad/s: fixed-wing only
    estimate: np.ndarray | None = None  # (T, n, dim) m: own estimates (own_position_noise)

    @property
    def completed(self) -> bool:
        """True unless the run stopped early on an error (recorded as an `error` event)."""
        return not any(e.kind == "error" for e in self.events)

    def metrics(self) -> dict[str, Any]:
        """The metrics of section 5 of the core issue (see ctrsim.results.metrics)."""
        from .metrics import compute_metrics

        return compute_metrics(self)

    def events_of(self, kind: str, agent: int | None = None) -> list[Event]:
        """Events of one kind, optionally of one agent."""
        return [e for e in self.events if e.kind == kind and (agent is None or e.agent == agent)]

    def save(self, directory: str | Path) -> Path:
        """Write scenario.toml, trajectory.npz, events.jsonl and metrics.json into directory."""
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        (out / "scenario.toml").write_text(self.scenario.to_toml(), encoding="utf-8")
        columns = {c.name: getattr(self, c.name) for c in COLUMNS}
        np.savez_compressed(out / "trajectory.npz", t=self.t, rank=self.rank,
                            **{k: v for k, v in columns.items() if v is not None})  # fmt: skip
        with open(out / "events.jsonl", "w", encoding="utf-8") as fh:
            fh.writelines(e.to_json() + "\n" for e in self.events)
        (out / "metrics.json").write_text(
            json.dumps(self.metrics(), indent=2) + "\n", encoding="utf-8"
        )
        return out

    @classmethod
    def load(cls, directory: str | Path) -> Result:
        """Read a run folder written by save(); arrays and events come back exactly.

        Raises ctrsim.RunFolderError, naming the file and the problem, for a folder that
        is not one (a file missing, truncated, of the wrong shape or with NaN positions).
        """
        from .runfolder import read_run_folder

        parts = read_run_folder(directory)
        events = [Event(e["time"], e["agent"], e["kind"], e["detail"]) for e in parts.pop("events")]
        return cls(events=events, **parts)
