"""ctrsim.Simulation: a run driven step by step, with a caller's commands for some agents.

The same compiled step as simulate() (which is Simulation(s).run() and .result()): one
call of step() is exactly one R15 step. A caller may replace the law of some agents for
a step with a direction (or, for a fixed-wing, a turn rate) that the vehicle model then
follows, so a fixed-wing still obeys its turn limit.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ..angles import wrap_kernel
from ..errors import RunMemoryError
from ..geometry import BLACK
from ..results.formed import target_states
from ..results.result import Event, Result
from ..results.trajectory import PHASE_FORMATION
from ..scenario import Scenario, with_overrides
from ..scenario.checks import run_bytes
from ..scenario.world import cell_index, largest_patch
from ..values import is_finite_number, shown
from .run import CHUNK, Run
from .snapshot import SimState, direction, is_number
from .state import PAUSE, PAUSE_ASKED, PAUSED
from .warmup import ensure_compiled

__all__ = ["SimState", "Simulation"]


class Simulation:
    """A run of a scenario in progress, stepped by the caller (SPEC R15).

    step() advances one step, run() many; state is a snapshot; result() is the Result
    of the steps so far, simulate()'s bit for bit when stepped to the end without
    commands. A failure inside a step (or Ctrl-C) is recorded as an `error` event and
    ends the run, keeping the steps before it; the exception then reaches the caller.
    Raises TypeError for anything but a Scenario (load one with ctrsim.load_scenario),
    ScenarioError for an invalid scenario, RunMemoryError if it cannot be held.

    Parameters
    ----------
    scenario : ctrsim.Scenario
    seed : int, optional
        Replaces sim.seed, the run's one source of randomness.

    Examples
    --------
    >>> import ctrsim
    >>> from ctrsim.scenario import with_overrides
    >>> sim = ctrsim.Simulation(with_overrides(ctrsim.load_scenario("paper-fig1"),
    ...                                        {"sim.t_max": 20.0}))
    >>> state = sim.step({0: 0.5})  # agent 0 flies the heading 0.5 rad this step
    >>> state.step, round(state.t, 6), state.positions.shape  # (n, dim)
    (1, 0.1, (3, 2))
    >>> _ = sim.run()  # every agent on its law to t_max
    >>> sim.done, sim.result().positions.shape  # (steps + 1, n, dim)
    (True, (201, 3, 2))
    """

    def __init__(self, scenario: Scenario, seed: int | None = None) -> None:
        if not isinstance(scenario, Scenario):
            raise TypeError(f"scenario = {scenario!r} must be a ctrsim.Scenario (for a file or "
                            "a built-in name: Simulation(ctrsim.load_scenario(name)))")  # fmt: skip
        s = scenario if seed is None else with_overrides(scenario, {"sim.seed": seed})
        s.validate(warn=False)
        ensure_compiled()
        self._began = time.perf_counter()
        try:
            self._run = Run(s)
        except MemoryError:  # nothing computed yet: what the run needs, not numpy's words
            need = sum(run_bytes(s).values()) / 2**30
            raise RunMemoryError(
                f"{s.name}: not enough memory to start the run, which allocates up to "
                f"{need:.2f} GiB (see ctrsim.scenario.checks.run_bytes); raise "
                "sim.record_every, shorten sim.t_max or coarsen world.resolution"
            ) from None
        self.scenario = s
        self._k = 0  # the steps done (the next step's index)
        self._last: int | None = None  # set when the run has ended: its last step
        self._laws: dict[int, tuple[float, float]] | None = None  # of the paused step

    @property
    def done(self) -> bool:
        """True once the run reached t_max or stopped on an error."""
        return self._last is not None

    @property
    def steps_done(self) -> int:
        """The steps done: the next step's index k (t = k dt)."""
        return self._k

    @property
    def paused(self) -> bool:
        """True while the next step waits after its laws (law_commands asked for them)."""
        return self._laws is not None

    @property
    def t(self) -> float:
        """The time reached (s)."""
        return self._k * self.scenario.sim.dt

    def _advance(self, end: int) -> None:
        """Run the compiled step up to step end (exclusive) in chunks; on a failure (or
        Ctrl-C) record it as an error event, end the run and raise it on."""
        run, steps = self._run, self.scenario.steps
        try:
            while self._k < end:
                stop = min(end, self._k + CHUNK)
                run.blow(stop)
                run.advance(stop)
                run.record(stop)
                self._k = run.k = stop
                self._laws = None  # a paused step has flown
            if self._k == steps:  # step `steps` only switches phases: the run has ended
                run.blow(steps + 1)
                run.advance(steps + 1)
                run.record(steps + 1)
                self._last = steps
        except (Exception, KeyboardInterrupt) as exc:
            self._fail(exc)
            raise

    def _fail(self, exc: BaseException) -> None:
        """Record exc as the run's error event and end the run at the step it reached."""
        run = self._run
        detail = {"message": repr(exc), "interrupted": isinstance(exc, KeyboardInterrupt)}
        last = min(run.k, self.scenario.steps)  # an interrupt may land as a chunk ends
        run.events.append(Event(last * self.scenario.sim.dt, -1, "error", detail))
        run.stopped_at(last)
        self._k, self._last = last, last

    def _check_open(self) -> None:
        if self.done:
            raise RuntimeError(f"the run has ended at t = {self.t:g} s; result() holds it")

    def step(self, commands: Mapping[int, Any] | None = None,
             turn_rates: Mapping[int, float] | None = None) -> SimState:  # fmt: skip
        """Advance exactly one step and return the state after it (a SimState).

        commands maps agent indices to a direction for this step (an angle in rad, CCW
        from +x, or a unit 2D vector) that replaces the agent's law: the vehicle model
        follows it (in 3D the altitude law still climbs). turn_rates (fixed-wing only)
        maps agent indices to a turn-rate command (rad/s, clipped to +-omega_max) that
        replaces the heading controller. Unknown agents and bad values are ValueErrors
        naming the agent and the value; the run stays where it was.
        """
        self._check_open()
        team, craft = self._run.state.team, self._run.state.craft
        n = self.scenario.n_agents
        directions, rates = {}, {}  # all checked before any is set
        for agent in commands or {}:
            self._check_agent("commands", agent, n)
            directions[agent] = direction(agent, commands[agent])
        for agent, rate in (turn_rates or {}).items():
            self._check_agent("turn_rates", agent, n)
            if not self.scenario.has("turn_rate_action"):
                raise ValueError(f"turn_rates: a {self.scenario.vehicle.model} vehicle turns "
                                 "at once; command a direction instead (commands=...)")  # fmt: skip
            if not is_number(rate) or not is_finite_number(rate):
                raise ValueError(f"turn_rates[{agent}] = {shown(rate)} must be a finite number "
                                 "(rad/s)")  # fmt: skip
            rates[agent] = float(rate)
        for agent, u in directions.items():
            team.steer[agent] = u
            team.steered[agent] = True
        for agent, rate in rates.items():
            craft.forced[agent] = rate
        try:
            self._advance(self._k + 1)
        finally:
            team.steered[:] = False
            craft.forced[:] = np.nan
            self._laws = None
        return self.state

    def law_commands(self) -> dict[int, tuple[float, float]]:
        """What each agent's law commands in the next step: its unit planar direction
        u_d (the direction step() takes as a command), by agent index.

        The next step runs up to its laws (phase switches, sensing, planning) and waits
        there; step() or run() then flies it, so the laws are computed once and asking
        changes nothing. A command equal to the law's direction flies as the law does
        (to rounding: vbar u_d against the law's own product)."""
        self._check_open()
        if self._laws is None:
            run = self._run
            cursor = run.state.log.cursor
            run.blow(self._k + 1)
            cursor[PAUSE] = PAUSE_ASKED
            try:
                run.advance(self._k + 1)
            except (Exception, KeyboardInterrupt) as exc:
                self._fail(exc)
                raise
            assert cursor[PAUSE] == PAUSED, "a step before t_max reaches its laws"
            command, heading = run.state.team.command, run.state.team.heading
            self._laws = {}
            for i in range(self.scenario.n_agents):  # the planar direction of the command
                h = math.hypot(command[i, 0], command[i, 1])  # (in 3D below vbar: a climb)
                u = (command[i, 0] / h, command[i, 1] / h) if h > 0 else tuple(heading[i])
                self._laws[i] = (float(u[0]), float(u[1]))
        return dict(self._laws)

    def law_velocities(self) -> np.ndarray:
        """The velocity each agent's law commands in the next step, vbar u_d (and in 3D
        the climb): shape (n, dim), agent and axis, m/s in the scenario's frame; what the
        MAVLink bridge sends as velocity setpoints (SPEC R24). Pauses the next step after
        its laws, as law_commands does. About a moving target (SPEC R26) a phase-2
        agent's law flies in the target's frame: its velocity is vbar u_d + v_T, the
        ground velocity that holds vbar along u_d relative to the target."""
        self.law_commands()
        team = self._run.state.team
        velocity = team.command.copy()
        in_frame = team.phase == PHASE_FORMATION
        velocity[in_frame, :2] += team.target_velocity
        return velocity

    def place(self, positions: Any, headings: Any = None) -> None:
        """Put the agents at positions, shape (n, dim), m, for the next step, in place of
        where the vehicle model took them: the positions vehicles report (the MAVLink
        bridge and the replay of a flight, SPEC R24). The step senses, plans and is
        recorded there. headings, shape (n,), rad CCW from +x (nan: keep), replace the
        headings held. Needs sim.record_every = 1 and a step not paused after its laws."""
        self._check_open()
        s = self.scenario
        if s.sim.record_every != 1:
            raise ValueError(f"place: sim.record_every = {s.sim.record_every} must be 1 (every "
                             "placed position is recorded)")  # fmt: skip
        if self._laws is not None:
            raise ValueError("place: the next step's laws are computed already (law_commands);"
                             " place the agents before asking for them")  # fmt: skip
        try:
            p = np.asarray(positions, dtype=np.float64)
        except (TypeError, ValueError, OverflowError):
            raise ValueError(f"place: positions must be numbers, of shape ({s.n_agents}, "
                             f"{s.dim}) (m)") from None  # fmt: skip
        if p.shape != (s.n_agents, s.dim) or not np.isfinite(p).all():
            raise ValueError(f"place: positions of shape {p.shape} must be finite, of shape "
                             f"({s.n_agents}, {s.dim}) (m)")  # fmt: skip
        same = [(a, b) for a in range(s.n_agents) for b in range(a)
                if np.array_equal(p[a], p[b])]  # fmt: skip
        if same:
            a, b = same[0]
            raise ValueError(f"place: agents {b} and {a} both at {p[a].tolist()} m: two "
                             "agents cannot be at one point (the laws divide by their "
                             "distance)")  # fmt: skip
        trajectory = self._run.state.trajectory.positions
        trajectory[self._k % trajectory.shape[0]] = p
        if headings is not None:
            h = np.asarray(headings, dtype=np.float64)
            if h.shape != (s.n_agents,):
                raise ValueError(f"place: headings of shape {h.shape} must be ({s.n_agents},)")
            psi = self._run.state.craft.psi
            for i in np.flatnonzero(np.isfinite(h)):  # wrapped as the step wraps headings
                psi[i] = wrap_kernel(float(h[i]))

    def law_turn_rates(self) -> dict[int, float]:
        """For a vehicle whose turn rate can be commanded (a fixed-wing): the turn rate
        (rad/s) its heading controller commands in the next step to follow its law's
        direction (SPEC R17) with its feed-forward (R25), before the turn lag; the
        command step(turn_rates=...) takes. A separating turn of R25b is not in it: a
        caller's turn rate takes its place."""
        s = self.scenario
        if not s.has("turn_rate_action"):
            raise ValueError(f"law_turn_rates: a {s.vehicle.model} vehicle turns at once (it "
                             "has none)")  # fmt: skip
        self.law_commands()  # the next step, paused after its laws
        craft, team = self._run.state.craft, self._run.state.team
        out = {i: s.vehicle_slot.turn_command(s, float(craft.psi[i]), float(team.command[i, 0]),
                                              float(team.command[i, 1]), float(team.feed[i]))
               for i in range(s.n_agents)}  # fmt: skip
        return out

    @staticmethod
    def _check_agent(name: str, agent: Any, n: int) -> None:
        """A ValueError unless agent is an agent index of the run."""
        known = isinstance(agent, int | np.integer) and not isinstance(agent, bool)
        if not known or not 0 <= agent < n:
            raise ValueError(f"{name}: agent {agent!r} is not an agent of the run "
                             f"(0 .. {n - 1})")  # fmt: skip

    def run(self, until: float | None = None,
            progress: Callable[[int, int], None] | None = None) -> SimState:  # fmt: skip
        """Advance to time until (s; default t_max), every agent on its law, in chunks of
        CHUNK steps (progress(step, steps) before each chunk that starts at a multiple of
        CHUNK); return the state then."""
        self._check_open()
        steps = self.scenario.steps
        if until is not None and not (is_number(until) and math.isfinite(until)):
            raise ValueError(f"until = {until!r} must be a finite time (s) or None")
        end = steps if until is None else min(steps, math.ceil(until / self.scenario.sim.dt - 1e-9))
        if end < self._k:
            raise ValueError(f"until = {until:g} s lies before the time reached, {self.t:g} s")
        while self._k < end:
            if progress is not None and self._k % CHUNK == 0:
                try:  # progress(0), progress(100), ...: before the chunk from there
                    progress(self._k, steps)
                except (Exception, KeyboardInterrupt) as exc:  # Ctrl-C in a progress bar
                    self._fail(exc)
                    raise
            self._advance(min(end, (self._k // CHUNK + 1) * CHUNK))
        if end == steps and not self.done:
            self._advance(steps)
        return self.state

    @property
    def state(self) -> SimState:
        """The state reached, as a snapshot (see SimState)."""
        st, k = self._run.state, self._k
        positions = st.trajectory.positions[k % st.trajectory.positions.shape[0]]
        plans = st.plans
        ahead = tuple(
            plans.wps[i, plans.leg[i] : plans.n_wps[i]].copy() if st.team.in_transit[i]
            else np.zeros((0, 2))
            for i in range(self.scenario.n_agents)
        )  # fmt: skip
        s, paused = self.scenario, self._laws is not None
        views = st.team.views.copy() if (s.noisy or s.has("hears")) and paused else None
        believed = st.link.rank_views.copy() if s.has("hears") and paused else None
        where = target_states(self.scenario, np.array([k]))[0]
        return SimState(step=k, t=self.t, positions=positions.copy(),
                        headings=st.craft.psi.copy(), phases=st.team.phase.copy(),
                        ranks=st.team.rank.copy(), plans=ahead, views=views,
                        target=where[:2].copy(), target_velocity=where[2:].copy(),
                        rank_views=believed)  # fmt: skip

    def agent_map(self, agent: int) -> np.ndarray:
        """Agent's own map now (R1-R3, memory as configured): a copy, shape (nx, ny),
        uint8 WHITE/GRAY/BLACK (ctrsim.geometry), cell (i, j) at origin + (i, j) res."""
        self._check_agent("agent_map", agent, self.scenario.n_agents)
        return self._run.state.maps.colour[agent].copy()

    def map_patch(self, agent: int, size: int) -> np.ndarray:
        """The size x size cells of agent's own map around its cell (size odd), uint8
        WHITE/GRAY/BLACK, rows along +x, columns along +y; cells outside the area BLACK."""
        self._check_agent("map_patch", agent, self.scenario.n_agents)
        if (
            isinstance(size, bool)
            or not isinstance(size, int | np.integer)
            or size < 1
            or not size % 2
        ):
            raise ValueError(f"size = {size!r} must be an odd integer >= 1 (cells)")
        most = largest_patch(self.scenario.world.shape)
        if size > most:
            raise ValueError(f"size = {size} must be at most {most} cells (twice the grid's "
                             "longer side and one: beyond, a patch shows only "
                             "outside)")  # fmt: skip
        s, st = self.scenario, self._run.state
        colour = st.maps.colour[agent]
        p = st.trajectory.positions[self._k % st.trajectory.positions.shape[0], agent]
        i, j = cell_index(float(p[0]), float(p[1]), *s.world.origin, s.world.resolution)
        h = size // 2
        out = np.full((size, size), BLACK, np.uint8)
        a0, a1 = max(0, i - h), min(colour.shape[0], i + h + 1)
        b0, b1 = max(0, j - h), min(colour.shape[1], j + h + 1)
        if a0 < a1 and b0 < b1:
            out[a0 - i + h : a1 - i + h, b0 - j + h : b1 - j + h] = colour[a0:a1, b0:b1]
        return out

    def result(self) -> Result:
        """The Result of the steps done so far (all of them once the run has ended). A
        Result of a run in progress is a snapshot (copies; the run goes on unchanged):
        its last row's phases are those reached, its heading the one the agents hold,
        its turn rate nan, and its own estimate nan unless the step is paused after its
        laws (law_commands), which drew it."""
        wall = time.perf_counter() - self._began
        if self._last is not None:
            return self._run.result(self._last, wall)
        return self._run.result(self._k, wall, paused=self._laws is not None)
