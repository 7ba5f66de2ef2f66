"""The result of a run: arrays, events, metrics; saving and loading a run folder."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..scenario import Scenario
from .atomic import replacing, write_folder, write_text
from .trajectory import COLUMNS


@dataclass(frozen=True)
class Event:
    """Something that happened in a run: one line of ``events.jsonl``.

    Attributes
    ----------
    time : float
        When (s).
    agent : int
        To which agent; -1 for the run as a whole.
    kind : str
        ``phase_switch``, ``replan``, ``no_path``, ``deadlock``,
        ``deadlock_resolution``, ``avoid`` (SPEC R25b), ``error``, and in a flight
        ``flight``, ``lost``, ``commanded``, ``command_ack``, ``flight_end``.
    detail : dict
        What the kind records (a ``replan``'s ``reason`` and ``waypoints``, and a hybrid
        plan's ``arcs``; an ``avoid``'s ``state`` and ``predicted_distance``, ...).
    """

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
    """A run: its scenario, its recorded arrays and its events.

    ``T`` is the number of recorded steps: ``steps + 1`` (the starts first, then every
    step), or with ``sim.record_every = k > 1`` the steps 0, k, 2k, ... and the last.
    ``n`` is the number of agents and ``dim`` 2, or 3 in a 3D scenario.

    Attributes
    ----------
    scenario : ctrsim.Scenario
        What ran.
    t : numpy.ndarray, shape (T,)
        The time of each recorded step (s).
    positions : numpy.ndarray, shape (T, n, dim)
        Axis 0 the recorded step, axis 1 the agent, axis 2 x, y (and z), in m.
    phase : numpy.ndarray, shape (T, n)
        1 (towards the target) or 2 (near the target), per recorded step and agent.
    rank : numpy.ndarray, shape (n,)
        Each agent's rank (SPEC R9), 0 if it never entered ``B(p_g, D)``.
    events : list of ctrsim.Event
        In time order.
    wall_time : float
        Seconds of computing (compiling the kernels on a first run excluded).
    timings : dict of str to float
        Not saved: the wall time of a fresh compiled run split into ``"steps"`` (the
        compiled step) and ``"planning"`` (fresh plans, made from Python), in s.
    streamed : dict or None
        With ``record_every > 1``, the streamed figures of
        ``ctrsim.results.metric_table`` over every step (:meth:`metrics` uses them).
    heading : numpy.ndarray or None, shape (T, n)
        The air heading flown from each recorded step (rad, counter-clockwise from +x,
        SPEC R16).
    turn_rate : numpy.ndarray or None, shape (T - 1, n)
        A fixed-wing's turn rate in each step (rad/s).
    airspeed : numpy.ndarray or None, shape (T - 1, n)
        The airspeed flown in each step (m/s), with an airspeed band (SPEC R27).
    estimate : numpy.ndarray or None, shape (T, n, dim)
        Each agent's estimate of its own position (m), with ``own_position_noise > 0``
        (SPEC R22).
    belief, message_age, heard : numpy.ndarray or None, shapes (T, n, 2), (T, n), (T, n, n)
        With a ``[comms]`` table (SPEC R29): where each agent believes the leader is (m;
        nan where it believes itself the leader or in none), the age of the leader
        belief a follower's law uses (s; nan where none is used: it leads, or the
        leader is within ``r_d``), and 1 where agent i received a message from agent j.
    link : dict or None
        With a ``[comms]`` table (SPEC R29), the radio's ``delivery_ratio``,
        ``message_age_mean`` and ``message_age_max`` (s) over the run; None with the
        paper's perfect link.

    Examples
    --------
    >>> import ctrsim
    >>> from ctrsim.scenario import with_overrides
    >>> s = with_overrides(ctrsim.load_scenario("paper-fig1"), {"sim.t_max": 30.0})
    >>> result = ctrsim.simulate(s)
    >>> result.t.shape, result.positions.shape, result.phase.shape, result.rank.shape
    ((301,), (301, 3, 2), (301, 3), (3,))
    >>> sorted({e.kind for e in result.events})
    ['replan']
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
    airspeed: np.ndarray | None = None  # (T - 1, n) m/s: with an airspeed band (R27)
    estimate: np.ndarray | None = None  # (T, n, dim) m: own estimates (own_position_noise)
    belief: np.ndarray | None = None  # (T, n, 2) m: each agent's belief of the leader (R29)
    message_age: np.ndarray | None = None  # (T, n) s: the age of that belief as used (R29)
    heard: np.ndarray | None = None  # (T, n, n) int8: messages received in each step (R29)
    link: dict[str, float | None] | None = None  # the radio's figures (results.comms, R29)

    @property
    def completed(self) -> bool:
        """True unless the run stopped early on an error (recorded as an `error` event)."""
        return not any(e.kind == "error" for e in self.events)

    def metrics(self) -> dict[str, Any]:
        """The figures of SPEC section 6: what ``metrics.json`` holds.

        Every key, its unit and its meaning are in the documentation's metrics
        reference (generated from ``ctrsim.results.metrics``).

        Returns
        -------
        dict of str to object
            Key -> a number, a flag, null (``None``), or a list per agent
            (``path_length`` in m, ``ranks``).

        Examples
        --------
        >>> import ctrsim
        >>> m = ctrsim.simulate(ctrsim.load_scenario("paper-fig1")).metrics()
        >>> m["formation_reached"], round(m["time_to_formation"], 6), m["steps_inside_obstacle"]
        (True, 320.7, 0)
        """
        from .metrics import compute_metrics

        return compute_metrics(self)

    @property
    def targets(self) -> np.ndarray:
        """Where the target is at each recorded step, shape (T, 4): x, y (m) and its
        velocity vx, vy (m/s), as the run's step placed it (SPEC R26; a still target's
        rows all alike)."""
        return self.targets_at(slice(None))

    def targets_at(self, rows: slice) -> np.ndarray:
        """The rows of :attr:`targets` that rows (a slice of the recorded steps) picks,
        computed for those steps only (the last: ``result.targets_at(slice(-1, None))``)."""
        from .formed import target_states

        s = self.scenario
        return target_states(s, np.rint(self.t[rows] / s.sim.dt).astype(np.int64))

    def events_of(self, kind: str, agent: int | None = None) -> list[Event]:
        """Events of one kind, optionally of one agent.

        Parameters
        ----------
        kind : str
            The event kind (see :class:`Event`).
        agent : int, optional
            Only this agent's.

        Returns
        -------
        list of ctrsim.Event
        """
        return [e for e in self.events if e.kind == kind and (agent is None or e.agent == agent)]

    def save(self, directory: str | Path, metrics: dict[str, Any] | None = None) -> Path:
        """Write the run folder: scenario.toml, trajectory.npz, events.jsonl, metrics.json.

        The trajectory's arrays are stored uncompressed (``np.savez``): a run's positions
        are floats that zlib hardly shrinks (a 10-million-step run by 18 %) at 20 times the
        time of writing them out.

        Parameters
        ----------
        directory : str or path-like
            Created if needed; files in it of the same names are replaced. Each file is
            written whole under a temporary name and renamed into place (a link there is
            replaced, not followed), a new folder is renamed into place once complete,
            and Ctrl-C is held back until the folder is written.
        metrics : dict, optional
            :meth:`metrics`, when the caller has them already (a long run's take seconds).

        Returns
        -------
        pathlib.Path
            The folder.

        Examples
        --------
        >>> import tempfile
        >>> import numpy as np
        >>> import ctrsim
        >>> from ctrsim.scenario import with_overrides
        >>> s = with_overrides(ctrsim.load_scenario("paper-fig1"), {"sim.t_max": 10.0})
        >>> result = ctrsim.simulate(s)
        >>> with tempfile.TemporaryDirectory() as tmp:
        ...     back = ctrsim.Result.load(result.save(tmp))
        >>> np.array_equal(back.positions, result.positions), back.events == result.events
        (True, True)
        """
        out = Path(directory)
        figures = self.metrics() if metrics is None else metrics
        write_folder(out, lambda folder: self._write(folder, figures))
        return out

    def _write(self, out: Path, metrics: dict[str, Any]) -> None:
        """Write the run folder's files into out, each whole (results.atomic)."""
        write_text(out / "scenario.toml", self.scenario.to_toml())
        columns = {c.name: getattr(self, c.name) for c in COLUMNS}
        with replacing(out / "trajectory.npz") as path, open(path, "wb") as fh:
            np.savez(fh, t=self.t, rank=self.rank,
                     **{k: v for k, v in columns.items() if v is not None})  # fmt: skip
        write_text(out / "events.jsonl", "".join(e.to_json() + "\n" for e in self.events))
        write_text(out / "metrics.json", json.dumps(metrics, indent=2) + "\n")

    @classmethod
    def load(cls, directory: str | Path) -> Result:
        """Read a run folder written by :meth:`save`; arrays and events come back exactly.

        Parameters
        ----------
        directory : str or path-like

        Returns
        -------
        ctrsim.Result

        Raises
        ------
        ctrsim.RunFolderError
            Naming the file and the problem, for a folder that is not one (a file
            missing, truncated, of the wrong shape or with NaN positions).
        """
        from .runfolder import read_run_folder

        parts = read_run_folder(directory)
        events = [Event(e["time"], e["agent"], e["kind"], e["detail"]) for e in parts.pop("events")]
        return cls(events=events, **parts)
