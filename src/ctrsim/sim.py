"""simulate(): a scenario from its starts to t_max (SPEC R15), on the compiled step.

A Run holds the state of a run (ctrsim.state), the planner and the plan memo. It calls
the compiled step (stepper.run_steps) in chunks of steps; the step comes back to Python
only to have a fresh plan made (A* and Algorithm 1, one compiled call) or its event log
emptied.
"""

from __future__ import annotations

import contextlib
import copy
import time
from collections.abc import Callable

import numpy as np

from . import stepper
from .arrays import widened
from .events import drain, no_path, replanned
from .gridmap import mark_planned
from .planning import Plan, PlanMemo, planner_for
from .recording import Recorder
from .result import Event, Result
from .scenario import Scenario
from .state import AGENT, FINGERPRINT, STEP, RunState, build, flat

CHUNK = 100  # steps per compiled call: progress is reported, and Ctrl-C seen, between them


class Run:
    """One simulation in progress: its state, planner, plan memo, events and clock."""

    def __init__(self, scenario: Scenario) -> None:
        s = scenario
        self.scenario = s
        self.memo = PlanMemo(planner_for(s), s.world.shape)
        self.state = build(s, self.memo.memo)  # and its flat form, for the compiled step
        self.recorder = Recorder(s) if s.sim.record_every > 1 else None
        self.gusts = np.random.default_rng(s.sim.seed) if s.wind.gust > 0 else None
        self.blown = 0  # the first step whose gust is not drawn yet
        self.k = 0  # the step in progress
        self.events: list[Event] = []
        self.timings = {"steps": 0.0, "planning": 0.0}  # seconds

    @property
    def state(self) -> RunState:
        """The run's state (ctrsim.state); setting it also sets its flat form."""
        return self._state

    @state.setter
    def state(self, state: RunState) -> None:
        self._state = state
        self._flat = flat(state)

    def blow(self, end: int) -> None:
        """Draw the gusts of the steps up to end (exclusive), SPEC R18: independent
        Gaussian components of sigma wind.gust, in step order from sim.seed alone."""
        if self.gusts is None or self.blown >= end:
            return
        rows = self.state.craft.gusts
        steps = np.arange(self.blown, end)
        rows[steps % len(rows)] = self.gusts.normal(0.0, self.scenario.wind.gust,
                                                    (len(steps), *rows.shape[1:]))  # fmt: skip
        self.blown = end

    def advance(self, k_end: int) -> None:
        """Run the compiled step up to step k_end (exclusive), planning afresh here; it
        returns early when a step pauses after its laws (Simulation.law_commands)."""
        cursor = self.state.log.cursor
        first = 0
        while True:
            self.k = int(cursor[STEP])
            began = time.perf_counter()
            try:
                status = stepper.run_steps(self._flat, self.k, first, k_end)
            finally:  # Ctrl-C is raised as the call returns: keep what it computed
                self.timings["steps"] += time.perf_counter() - began
                self._drain()
                self.k = min(int(cursor[STEP]), k_end - 1)
            if status in (stepper.EXIT_DONE, stepper.EXIT_PAUSED):
                return
            first = 0
            if status == stepper.EXIT_REPLAN:
                i = int(cursor[AGENT])
                began = time.perf_counter()
                self._replan(i)
                self.timings["planning"] += time.perf_counter() - began
                first = i + 1

    def _drain(self) -> None:
        window = self.scenario.sim.deadlock_window
        self.events += drain(self.state.log, self.scenario.sim.dt, window, self.memo.plans)

    def _replan(self, i: int) -> None:
        """A fresh plan for agent i (SPEC R4-R7), made now or reused."""
        st = self.state
        agents, plans, maps = st.agents, st.plans, st.maps
        t = self.k * self.scenario.sim.dt
        cell = (int(st.team.cells[i, 0]), int(st.team.cells[i, 1]))
        had_plan = bool(plans.n_wps[i] > 0)
        reason = "initial" if not agents.attempted[i] else "map-change"
        if had_plan and st.params.on_conflict:
            reason = "conflict"
        plan = self.memo.plan(maps.colour[i], cell, int(maps.status[i, FINGERPRINT]))
        mark_planned(maps, i)
        agents.attempted[i] = True
        if plan is None:
            agents.failed[i] = True
            agents.failed_cell[i] = cell
            self.events.append(no_path(t, i, had_plan))
            return
        agents.failed[i] = False
        self._install(i, plan)
        self.events.append(replanned(t, i, reason, plan.targets.tolist()))

    def _install(self, i: int, plan: Plan) -> None:
        """Agent i flies plan from its first leg; the plan arrays grow to hold it."""
        plans = self.state.plans
        m, e = len(plan.targets), plan.n_escape
        if max(m, e) > plans.wps.shape[1]:
            size = max(m, e, 2 * plans.wps.shape[1])
            plans = plans._replace(wps=widened(plans.wps, size),
                                   wcell=widened(plans.wcell, size),
                                   escape=widened(plans.escape, size))  # fmt: skip
            self.state = self.state._replace(plans=plans)
        plans.wps[i, :m] = plan.targets
        plans.wcell[i, :m] = plan.waypoints
        plans.n_wps[i] = m
        plans.leg[i] = 1 if m > 1 else 0
        plans.escape[i, :e] = plan.cells[:e]
        plans.n_escape[i] = e

    def record(self, end: int, now: bool = False) -> None:
        """Hand steps up to end (exclusive) to the recorder, if the run has one, when now
        or when the ring would otherwise overwrite them within the next CHUNK steps."""
        rec = self.recorder
        if rec is None or rec.next >= end:
            return
        ring = self.state.trajectory.positions.shape[0]
        if not now and end + CHUNK < rec.next + ring:
            return
        positions, phase, heading, turn, estimate = self._rows(rec.next, end)
        rec.take(positions, phase, heading, turn, rec.next, estimate)

    def _rows(self, first: int, end: int, paused: bool | None = None) -> tuple:
        """Copies of the trajectory's rows of steps first .. end - 1: positions, phase,
        heading, turn rate, estimate. With paused given, the last row is step end - 1 as
        it stands (a snapshot): its phases as they are, and the heading, turn rate and
        own estimate it has not recorded yet (the step has not flown; its estimate is
        drawn unless paused is False) as the held heading, nan and nan."""
        trajectory = self.state.trajectory
        rows = np.arange(first, end) % trajectory.positions.shape[0]
        parts = (trajectory.positions[rows], trajectory.phase[rows], trajectory.heading[rows],
                 trajectory.turn_rate[rows % len(trajectory.turn_rate)],
                 trajectory.estimate[rows % len(trajectory.estimate)])  # fmt: skip
        if paused is not None and end > first:
            _, phase, heading, turn, estimate = parts
            self._mark_last(phase[-1], heading[-1], turn[-1], estimate[-1], False, paused)
        return parts

    def _mark_last(self, phase: np.ndarray, heading: np.ndarray, turn: np.ndarray,
                   estimate: np.ndarray, flown: bool, drawn: bool) -> None:  # fmt: skip
        """The row (n,) of the step a run stopped at or stands at: its phases as they
        are, the heading the agents hold unless the step flew (and wrote its own), no
        turn rate (nan), and the own estimates nan unless the step drew them."""
        phase[:] = self.state.team.phase
        if not flown:
            heading[:] = self.state.craft.psi
        turn[:] = np.nan
        if self.scenario.records_estimate and not drawn:
            estimate[:] = np.nan

    def result(self, last: int, wall_time: float, paused: bool | None = None) -> Result:
        """The Result of steps 0 .. last. With paused given, a snapshot of a run in
        progress at step last (paused: that step waits after its laws): copies, with its
        last row as _rows gives it; the run goes on unchanged."""
        s = self.scenario
        own = s.records_estimate
        if self.recorder is not None:
            rec = self.recorder if paused is None else copy.deepcopy(self.recorder)
            if rec.next <= last:
                positions, phase, heading, turn, estimate = self._rows(rec.next, last + 1, paused)
                rec.take(positions, phase, heading, turn, rec.next, estimate)
            fields = rec.finish()
        elif paused is None:
            trajectory = self.state.trajectory
            fields = {"positions": trajectory.positions[: last + 1],
                      "phase": trajectory.phase[: last + 1],
                      "heading": trajectory.heading[: last + 1],
                      "turn_rate": trajectory.turn_rate[:last] if s.fixed_wing else None,
                      "estimate": trajectory.estimate[: last + 1] if own else None}  # fmt: skip
        else:
            positions, phase, heading, turn, estimate = self._rows(0, last + 1, paused)
            fields = {"positions": positions, "phase": phase, "heading": heading,
                      "turn_rate": turn[:last] if s.fixed_wing else None,
                      "estimate": estimate if own else None}  # fmt: skip
        fields.setdefault("t", np.arange(last + 1) * s.sim.dt)  # s, t_k = k dt
        events = self.events if paused is None else list(self.events)
        return Result(scenario=s, rank=self.state.team.rank.copy(), events=events,
                      wall_time=wall_time, timings=dict(self.timings), **fields)  # fmt: skip

    def stopped_at(self, last: int) -> None:
        """Step last is where the run stopped: its row marked as _mark_last does (the
        step flew if the step loop got past it; its estimates are not known)."""
        trajectory = self.state.trajectory
        rows = trajectory.positions.shape[0]
        self._mark_last(trajectory.phase[last % rows], trajectory.heading[last % rows],
                        trajectory.turn_rate[last % len(trajectory.turn_rate)],
                        trajectory.estimate[last % len(trajectory.estimate)],
                        int(self.state.log.cursor[STEP]) != last, False)  # fmt: skip


ENGINES = ("compiled", "reference")


def simulate(
    scenario: Scenario,
    progress: Callable[[int, int], None] | None = None,
    engine: str = "compiled",
) -> Result:
    """Run a scenario from its starts to ``t_max`` (SPEC R15) and return the Result.

    ``simulate(s)`` is ``Simulation(s).run()`` followed by ``.result()``. A failure
    inside the loop, or Ctrl-C, is recorded as an ``error`` event and the steps so far
    are kept: the Result then covers ``t_0 .. t_k``.

    Parameters
    ----------
    scenario : ctrsim.Scenario
        The scenario (validated again here).
    progress : callable, optional
        Called as ``progress(step, steps)`` every 100 steps.
    engine : {"compiled", "reference"}, optional
        ``"compiled"`` (the default) runs the compiled step; ``"reference"`` the
        plain-Python oracle of ``ctrsim.reference``, for tests and benchmarks. Both give
        the same trajectory bit for bit.

    Returns
    -------
    ctrsim.Result
        ``positions`` has shape ``(steps + 1, n, dim)``: axis 0 the recorded step
        (``t = k dt``, the first row the starts), axis 1 the agent, axis 2 x, y (and z),
        in m.

    Raises
    ------
    ctrsim.ScenarioError
        If the scenario is not valid.
    ValueError
        For an unknown engine.

    Examples
    --------
    >>> import ctrsim
    >>> from ctrsim.scenario import with_overrides
    >>> s = with_overrides(ctrsim.load_scenario("paper-fig1"), {"sim.t_max": 50.0})
    >>> result = ctrsim.simulate(s)
    >>> result.positions.shape  # (steps + 1, n, dim)
    (501, 3, 2)
    >>> float(result.t[-1]), result.completed  # s
    (50.0, True)
    """
    scenario.validate(warn=False)  # loading warned already
    if engine not in ENGINES:
        raise ValueError(f"engine = {engine!r} must be one of {', '.join(ENGINES)}")
    if engine == "reference":
        from .reference import simulate_reference

        return simulate_reference(scenario, progress)
    from .simulation import Simulation

    sim = Simulation(scenario)
    with contextlib.suppress(Exception, KeyboardInterrupt):  # an error event: steps kept
        sim.run(progress=progress)
    return sim.result()
