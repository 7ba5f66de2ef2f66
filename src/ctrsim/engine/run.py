"""The run loop around the compiled step (SPEC R15).

A Run holds the state of a run (ctrsim.engine.state), the planner and the plan memo. It calls
the compiled step (stepper.run_steps) in chunks of steps; the step comes back to Python
only to have a fresh plan made (A* and Algorithm 1, one compiled call) or its event log
emptied.
"""

from __future__ import annotations

import copy
import time

import numpy as np

from ..geometry import GRAY, WHITE
from ..planning import HybridPlanner, Plan, PlanMemo, planner_for
from ..planning.horizon import NONE, commit_row, horizon_due, loiter_rows, uncommitted_cells
from ..results.comms import link_figures
from ..results.result import Event, Result
from ..results.trajectory import COLUMNS
from ..scenario import Scenario
from . import stepper
from .arrays import widened
from .events import REASONS, drain, loitered, no_path, replanned
from .gridmap import mark_planned
from .recording import Recorder
from .state import AGENT, FINGERPRINT, STEP, RunState, build, flat, hearing

_NO_ARCS = np.zeros((0, 3))  # a grid plan's arcs: none
CHUNK = 100  # steps per compiled call: progress is reported, and Ctrl-C seen, between them


class Run:
    """One simulation in progress: its state, planner, plan memo, events and clock."""

    def __init__(self, scenario: Scenario) -> None:
        s = scenario
        self.scenario = s
        self.memo = PlanMemo(planner_for(s), s.world.shape)
        self.hybrid = HybridPlanner(s) if s.planning.method == "hybrid" else None
        self.unsafe: list[set] = [set() for _ in range(s.n_agents)]  # cells (R25's safety)
        self.state = build(s, self.memo.memo)  # and its flat form, for the compiled step
        self._hearing = hearing(self.state)  # the step's link stage, or None (run_steps)
        self.recorder = Recorder(s) if s.sim.record_every > 1 else None
        self.gusts = np.random.default_rng(s.sim.seed) if s.wind.gust > 0 else None
        self.blown = 0  # the first step whose gust is not drawn yet
        self.k = 0  # the step in progress
        self.events: list[Event] = []
        self.timings = {"steps": 0.0, "planning": 0.0}  # seconds

    @property
    def state(self) -> RunState:
        """The run's state (ctrsim.engine.state); setting it also sets its flat form."""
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
                status = stepper.run_steps(self._flat, self.k, first, k_end, self._hearing)
            finally:  # Ctrl-C is raised as the call returns: keep what it computed
                self.timings["steps"] += time.perf_counter() - began
                self._drain()
                self.k = min(int(cursor[STEP]), k_end - 1)
            if status in (stepper.EXIT_DONE, stepper.EXIT_PAUSED):
                return
            if status == stepper.EXIT_NONFINITE:
                self._non_finite(int(cursor[STEP]))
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
        reason = REASONS[stepper.replan_reason(agents.attempted[i], st.params.on_conflict,
                                               had_plan)]  # fmt: skip
        goal = (int(st.team.goal[0]), int(st.team.goal[1]))
        commit, loiter = (NONE, 0), False
        if self.hybrid is not None:
            due = plans.commit[i, 0] >= 0 and self._due(i)
            reason = "horizon" if due else reason
            plan = self.hybrid.plan(self._avoiding(i), self._pose(i), goal)
            commit = self._commit(i, plan)
        else:
            plan = self.memo.plan(maps.colour[i], cell, int(maps.status[i, FINGERPRINT]), goal)
        mark_planned(maps, i)
        agents.attempted[i] = True
        agents.plan_goal[i] = goal
        agents.failed[i] = plan is None
        if plan is None:
            agents.failed_cell[i] = cell
            self.events.append(no_path(t, i, had_plan))
        if self.hybrid is not None and commit == (NONE, 0):
            plan, commit, loiter = self._fallback(i, plan, t, reason == "horizon")
        if plan is None:
            return
        self._install(i, plan)
        plans = self.state.plans
        plans.commit[i], plans.loiter[i] = commit, loiter
        arcs = plan.arcs.tolist() if plan.arcs is not None else None
        self.events.append(replanned(t, i, reason, plan.targets.tolist(), arcs))

    def _position(self, i: int) -> tuple[float, float]:
        """Agent i's position (m) now, as the compiled step takes it."""
        positions = self.state.trajectory.positions
        x, y = positions[self.k % len(positions), i, :2]
        return float(x), float(y)

    def _due(self, i: int) -> bool:
        """Is agent i within params.ahead of its committed horizon (SPEC R25's safety)?"""
        plans, params = self.state.plans, self.state.params
        return bool(horizon_due(*self._position(i), plans.wps[i], plans.arcs[i],
                                plans.n_wps[i], plans.leg[i], plans.commit[i, 0],
                                params.ahead)[0])  # fmt: skip

    def _commit(self, i: int, plan: Plan | None) -> tuple[int, int]:
        """The committed horizon (row, loiter turn) of agent i's fresh hybrid plan from
        where it is (ctrsim.planning.horizon.commit_row); (NONE, 0): none."""
        if plan is None:
            return NONE, 0
        params, world = self.state.params, self.hybrid.conf
        x, y = self._pose(i)[:2]
        row, turn = commit_row(self.state.maps.colour[i], world[0], world[1], world[2], x, y,
                               params.known, plan.targets, plan.arcs, len(plan.targets), 0, 0.0,
                               params.ahead, params.plan_curvature, True)  # fmt: skip
        return int(row), int(turn)

    def _fallback(self, i: int, plan: Plan | None, t: float,
                  due: bool) -> tuple[Plan | None, tuple, bool]:  # fmt: skip
        """SPEC R25's safety: agent i's fresh hybrid plan (None: no path) cannot be
        committed to. With a committed horizon Q on its plan, it flies there and loiters
        (and its plans keep out of the way it could not commit to), or flies on the
        loiter it is on while that is not due (due: its horizon is); with a plan known
        free to B(p_g, D), it keeps that; with neither (a first plan), it flies the fresh
        one as R25 and R7 have it. Returns (the plan to install or None, its committed
        horizon, whether it loiters)."""
        plans = self.state.plans
        held = (int(plans.commit[i, 0]), int(plans.commit[i, 1]))
        if held[0] >= 0:
            if plan is not None:  # its way is too narrow to turn in: never that way again
                self._avoid(i, plan)
            if plans.loiter[i] and not due:
                return None, held, True
            loiter = self._loiter(i)
            self.events.append(loitered(t, i, loiter.targets[-1].tolist()))
            return loiter, (len(loiter.targets) - 1, held[1]), True
        if held == (NONE, 1):
            return None, held, False
        return plan, (NONE, 0), False

    def _avoiding(self, i: int) -> np.ndarray:
        """Agent i's map as its hybrid plans see it: the white cells of the ways it
        could not commit to (SPEC R25's safety) gray."""
        colour = self.state.maps.colour[i]
        if not self.unsafe[i]:
            return colour
        colour = colour.copy()
        cells = np.array(sorted(self.unsafe[i]), np.int64)
        marked = colour[cells[:, 0], cells[:, 1]]
        colour[cells[:, 0], cells[:, 1]] = np.where(marked == WHITE, GRAY, marked)
        return colour

    def _avoid(self, i: int, plan: Plan) -> None:
        """Agent i's fresh hybrid plan leads where it cannot commit: its plans keep out of
        the cells it could not commit to from now on."""
        params = self.state.params
        cells = uncommitted_cells(self.state.maps.colour[i], self.hybrid.conf,
                                  tuple(self._pose(i)[:2]), params.known, params.ahead,
                                  params.plan_curvature, plan.targets, plan.arcs,
                                  plan.cells)  # fmt: skip
        self.unsafe[i].update(map(tuple, cells.tolist()))

    def _loiter(self, i: int) -> Plan:
        """Agent i's plan to its committed horizon Q, then the loiter circle from Q
        (SPEC R25's safety, ctrsim.planning.horizon.loiter_rows)."""
        plans = self.state.plans
        m, (c, turn) = int(plans.n_wps[i]), plans.commit[i]
        xy, arcs = loiter_rows(plans.wps[i, :m], plans.arcs[i, :m], int(plans.leg[i]), int(c),
                               int(turn), self.state.params.plan_curvature)  # fmt: skip
        return self.hybrid.as_plan(xy, arcs)

    def _pose(self, i: int) -> np.ndarray:
        """Agent i's pose (x, y, course) now, where a hybrid plan starts (SPEC R25): its
        position (its own estimate of it under R22's noise), the course of its ground
        track, vbar (cos psi, sin psi) + w; before it has a heading, nan: the search
        chooses it (the vehicle takes its first desired heading, R16)."""
        st, s = self.state, self.scenario
        x, y = self._position(i)
        if s.sensing.own_position_noise > 0:
            x, y = st.team.views[i, i, :2]
        psi = float(st.craft.psi[i])
        if psi != psi:
            return np.array([x, y, np.nan])
        (wx, wy), v = s.wind.velocity, s.agents.speed
        return np.array([x, y, np.arctan2(v * np.sin(psi) + wy, v * np.cos(psi) + wx)])

    def _install(self, i: int, plan: Plan) -> None:
        """Agent i flies plan from its first leg; the plan arrays grow to hold it."""
        plans = self.state.plans
        m, e = len(plan.targets), plan.n_escape
        if max(m, e) > plans.wps.shape[1]:
            size = max(m, e, 2 * plans.wps.shape[1])
            plans = plans._replace(wps=widened(plans.wps, size),
                                   wcell=widened(plans.wcell, size),
                                   escape=widened(plans.escape, size),
                                   arcs=widened(plans.arcs, size))  # fmt: skip
            self.state = self.state._replace(plans=plans)
        arcs = plan.arcs if plan.arcs is not None else _NO_ARCS
        stepper.install_plan(i, plan.targets, plan.waypoints, plan.cells[:e], arcs, plans.wps,
                             plans.wcell, plans.n_wps, plans.leg, plans.escape,
                             plans.n_escape, plans.arcs)  # fmt: skip

    def _non_finite(self, bad: int) -> None:
        """Step bad's positions are not finite (the step stopped there, EXIT_NONFINITE):
        raise FloatingPointError naming the agent, with self.k at the step before."""
        positions = self.state.trajectory.positions
        row = positions[bad % positions.shape[0]]
        agent = int(np.flatnonzero(~np.isfinite(row).all(axis=1))[0])
        self.k = bad - 1
        raise FloatingPointError(
            f"agent {agent}'s position is not finite at t = {bad * self.scenario.sim.dt:g} s "
            f"(step {bad}): the run ends at the step before"
        )

    def record(self, end: int, now: bool = False) -> None:
        """Hand steps up to end (exclusive) to the recorder, if the run has one, when now
        or when the ring would otherwise overwrite them within the next CHUNK steps."""
        rec = self.recorder
        if rec is None or rec.next >= end:
            return
        ring = self.state.trajectory.positions.shape[0]
        if not now and end + CHUNK < rec.next + ring:
            return
        rec.take(self._rows(rec.next, end), rec.next, self.state.team.rank)

    def _rows(self, first: int, end: int, paused: bool | None = None) -> dict[str, np.ndarray]:
        """Copies of the trajectory's rows of steps first .. end - 1, by column (a column
        the run does not record has one unused row, repeated). With paused given, the
        last row is step end - 1 as it stands (a snapshot): its phases as they are, and
        the heading, turn rate and own estimate it has not recorded yet (the step has
        not flown; its estimate is drawn unless paused is False) as the held heading,
        nan and nan."""
        trajectory = self.state.trajectory
        steps = np.arange(first, end)
        rows = {name: column[steps % len(column)]
                for name, column in trajectory._asdict().items()}  # fmt: skip
        if paused is not None and end > first:
            self._mark_last({name: column[-1] for name, column in rows.items()}, False, paused)
        return rows

    def _mark_last(self, row: dict[str, np.ndarray], flown: bool, drawn: bool) -> None:
        """The row (n, ...) of each column at the step a run stopped at or stands at: its
        phases as they are, the heading the agents hold unless the step flew (and wrote
        its own), no turn rate (nan), and the own estimates nan unless the step drew
        them."""
        row["phase"][:] = self.state.team.phase
        if not flown:
            row["heading"][:] = self.state.craft.psi
        row["turn_rate"][:] = np.nan
        if self.scenario.records_estimate and not drawn:
            row["estimate"][:] = np.nan

    def result(self, last: int, wall_time: float, paused: bool | None = None) -> Result:
        """The Result of steps 0 .. last. With paused given, a snapshot of a run in
        progress at step last (paused: that step waits after its laws): copies, with its
        last row as _rows gives it; the run goes on unchanged."""
        s = self.scenario
        if self.recorder is not None:
            rec = self.recorder if paused is None else copy.deepcopy(self.recorder)
            if rec.next <= last:
                rec.take(self._rows(rec.next, last + 1, paused), rec.next, self.state.team.rank)
            fields = rec.finish()
        else:
            rows = (self.state.trajectory._asdict() if paused is None
                    else self._rows(0, last + 1, paused))  # fmt: skip
            fields = {c.name: rows[c.name][: last if c.between_steps else last + 1]
                      if c.present(s) else None for c in COLUMNS}  # fmt: skip
            fields["t"] = np.arange(last + 1) * s.sim.dt  # s, t_k = k dt
        events = self.events if paused is None else list(self.events)
        link = link_figures(self.state.link.counts) if s.has("hears") else None
        return Result(scenario=s, rank=self.state.team.rank.copy(), events=events,
                      wall_time=wall_time, timings=dict(self.timings), link=link,
                      **fields)  # fmt: skip

    def stopped_at(self, last: int) -> None:
        """Step last is where the run stopped: its row marked as _mark_last does (the
        step flew if the step loop got past it; its estimates are not known)."""
        trajectory = self.state.trajectory._asdict()
        row = {name: column[last % len(column)] for name, column in trajectory.items()}
        self._mark_last(row, int(self.state.log.cursor[STEP]) != last, False)
