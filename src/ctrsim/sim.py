"""The step loop (SPEC R15): phase switches and ranks, sensing and replanning, laws, Euler.

Both engines share _Run's arrays. The compiled engine runs whole steps in one numba call
(stepper.run_steps) and comes back to Python only for a fresh plan; until that kernel is
compiled (see warmup) it calls the stages' kernels one by one from the Python loop
below. The reference engine runs that loop with ReferenceMap and ReferencePlanner.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from . import stepper
from .arrays import widened
from .control import team
from .control.formation import GUARD
from .control.team import PHASE_FORMATION, PHASE_TRANSIT, team_step
from .deadlock import MAX_GROWTH, DeadlockDetector
from .geometry import cell_of
from .gridmap import AgentMap, TeamMaps, obstacle_grid
from .planning import Plan, PlanMemo, Planner
from .result import Event, Result
from .scenario import Scenario
from .stepper import _detected_cells, _locate
from .warmup import ensure_compiled, loop_ready

CHUNK = 100  # steps per compiled call: progress is reported, and Ctrl-C seen, between them


def _phase_switch(t: float, i: int, rank: int) -> Event:
    return Event(t, i, "phase_switch", {"rank": rank})


def _deadlock(t: float, i: int, best: float, window: float) -> Event:
    return Event(t, i, "deadlock", {"best_distance": best, "window": window})


def _resolution(t: float, i: int, growth: int) -> Event:
    return Event(t, i, "deadlock_resolution", {"growth_cells": growth, "memory": "static"})


def _replanned(t: float, i: int, reason: str, plan: Plan) -> Event:
    return Event(t, i, "replan", {"reason": reason, "waypoints": plan.targets.tolist()})


def _no_path(t: float, i: int, had_plan: bool) -> Event:
    """SPEC R7: the agent keeps its previous plan, or flies straight at the target."""
    return Event(t, i, "no_path", {"fallback": "previous-plan" if had_plan else "direct"})


class _Run:
    """One simulation in progress; simulate() drives it step by step."""

    def __init__(self, scenario: Scenario, engine: str, loop: bool = False) -> None:
        s = scenario
        self.compiled = engine == "compiled"
        self.loop = self.compiled and loop  # whole steps in stepper.run_steps
        planner_class = Planner
        if not self.compiled:
            from . import reference

            planner_class = reference.ReferencePlanner
        self.s = s
        self.n = n = s.n_agents
        self.steps = s.steps
        self.t = np.arange(s.steps + 1) * s.sim.dt
        self.positions = np.empty((s.steps + 1, n, s.dim))
        self.positions[0] = s.start_positions
        self.phase_log = np.empty((s.steps + 1, n), np.int8)
        self.k = 0  # the step in progress
        self.origin = np.asarray(s.world.origin, np.float64)
        self.res = s.world.resolution
        self.shape = s.world.shape
        self.target = np.asarray(s.target.position, np.float64)
        self.D = s.switch_radius
        truth = obstacle_grid(s)
        world = [*self.origin, self.res, *self.target, self.D]
        self.planner = planner_class(
            self.shape, world, cell_of(self.target, self.origin, self.res, self.shape)
        )
        most = n * (2 * MAX_GROWTH + 1) ** 2  # the most agent cells one agent can detect
        if self.compiled:  # which reuses plans made from an equal map and cell (SPEC R6)
            self.team_maps = TeamMaps(truth, s, n, most)
            self.maps = [AgentMap(truth, s, self.team_maps, i) for i in range(n)]
            self.memo = PlanMemo(self.planner, self.shape)
        else:
            self.maps = [reference.ReferenceMap(truth, s) for _ in range(n)]
        self.heading = np.zeros((n, 2))  # unit headings, for the R14 guards
        starts = np.asarray(s.agents.starts, np.float64)
        for i in range(n):
            to_target = self.target - starts[i]
            norm = math.hypot(*to_target)
            self.heading[i] = to_target / norm if norm > GUARD else (1.0, 0.0)
        # each agent's planning state: an attempt made, the last one failed (R7) and where
        self.attempted = np.zeros(n, np.bool_)
        self.failed = np.zeros(n, np.bool_)
        self.failed_cell = np.zeros((n, 2), np.int64)
        self.remember = np.full(n, s.sim.memory == "static")  # keeps the static cells seen
        # each agent's plan: waypoints (world coordinates and cells), the one flown to, and
        # the R4b escape prefix; n_wps 0: no plan yet
        self.plans: list[Plan | None] = [None] * n
        keep = PlanMemo.KEEP  # a plan the memo keeps always fits
        self.wps = np.zeros((n, keep, 2))
        self.wcell = np.zeros((n, keep, 2), np.int64)
        self.n_wps = np.zeros(n, np.int64)
        self.leg = np.zeros(n, np.int64)
        self.escape = np.zeros((n, keep, 2), np.int64)
        self.n_escape = np.zeros(n, np.int64)
        f, a = s.formation, s.agents
        params = np.zeros(9)
        params[[team.SPEED, team.EPS_W, team.RADIUS, team.EPS_G, team.L_A, team.EPS_A]] = (
            a.speed, a.eps_w, f.radius, f.eps_g, s.l_a, f.eps_a)  # fmt: skip
        if s.dim == 3:
            params[[team.ALTITUDE, team.EPS_Z, team.CLIMB]] = (f.altitude, f.eps_z, a.climb_speed)
        self.params = params
        self.v = np.zeros((n, s.dim))  # velocities of the step, scratch
        self.r_d2 = s.agents.detection_radius**2
        self.last_cell = np.array(self.shape, np.int64) - 1
        self.growth = np.zeros(n, np.int64)  # cells by which others enlarge an agent (R8)
        self.detected = np.zeros((most, 2), np.int64)
        self.phase = np.full(n, PHASE_TRANSIT, np.int8)
        self.in_transit = np.ones(n, np.bool_)  # phase == PHASE_TRANSIT
        self.rank = np.zeros(n, np.int64)
        self.cells = np.zeros((n, 2), np.int64)  # each agent's cell at this step
        self.distance = np.zeros(n)  # and its horizontal distance to p_g
        self.by_rank = np.arange(n)  # agents by rank; those without one last
        self.events: list[Event] = []
        stages = ("steps", "planning") if self.loop else ("sensing", "planning", "laws")
        self.timings = dict.fromkeys(stages, 0.0)  # seconds
        self.deadlocks = None
        window, threshold = 1, 0.0
        if s.sim.deadlock != "off":
            window = max(1, round(s.sim.deadlock_window / s.sim.dt))
            threshold = s.agents.speed * s.sim.deadlock_window / 10.0
            self.deadlocks = DeadlockDetector(n, window, threshold)
        # the compiled loop's scalars, and the detector's arrays (stand-ins when off)
        self.scalars = (float(self.D), float(self.r_d2), int(window), float(threshold))
        self.deadlock_mode = ("off", "detect", "resolve").index(s.sim.deadlock)
        self.detector = (np.zeros(1), np.zeros((2, 1)), np.zeros(1, np.int64),
                         np.zeros(1, np.int64))  # fmt: skip
        if self.deadlocks is not None:
            d = self.deadlocks
            self.detector = (d.best, d.ring, d.since, d._hits)
        self.log = np.zeros((max(1024, 8 * stepper.ROWS_PER_AGENT * n), 5), np.int64)
        self.log_x = np.zeros(len(self.log))
        self.cursor = np.zeros(3, np.int64)

    # -- the compiled engine
    def advance(self, k_end: int) -> None:
        """Run the compiled loop up to step k_end (exclusive), planning afresh here."""
        first = 0
        while True:
            self.k = int(self.cursor[stepper.STEP])
            began = time.perf_counter()
            try:
                status = stepper.run_steps(self.k, first, k_end, *self._kernel_args())
            finally:  # Ctrl-C is raised as the call returns: keep what it computed
                self.timings["steps"] += time.perf_counter() - began
                self._drain()
                self.k = min(int(self.cursor[stepper.STEP]), k_end - 1)
            if status == stepper.EXIT_DONE:
                return
            first = 0
            if status == stepper.EXIT_REPLAN:
                i = int(self.cursor[stepper.AGENT])
                cell = (int(self.cells[i, 0]), int(self.cells[i, 1]))
                began = time.perf_counter()
                self._replan(i, float(self.t[self.k]), cell)
                self.timings["planning"] += time.perf_counter() - began
                first = i + 1

    def _kernel_args(self) -> tuple:
        """run_steps' arguments after k, first and k_end."""
        s = self.s
        tm = self.team_maps
        return (
            self.steps, s.sim.dt, s.sim.replan == "on-conflict", self.deadlock_mode, self.scalars,
            self.positions, self.phase_log, tm.constants(), tm.arrays(),
            (self.attempted, self.failed, self.failed_cell, self.remember, self.growth),
            (self.wps, self.wcell, self.n_wps, self.leg, self.escape, self.n_escape),
            (self.phase, self.in_transit, self.rank, self.by_rank, self.heading, self.target,
             self.params, self.v, self.cells, self.distance, self.detected, self.last_cell),
            self.detector, self.memo.arrays(), self.log, self.log_x, self.cursor,
        )  # fmt: skip

    def _drain(self) -> None:
        """Turn the rows the compiled loop logged into Events."""
        s = self.s
        used = int(self.cursor[stepper.N_LOG])
        for k, i, kind, a, b, x in zip(*self.log[:used].T.tolist(), self.log_x[:used].tolist(),
                                       strict=True):  # fmt: skip
            t = float(self.t[k])
            if kind == stepper.PHASE_SWITCH:
                self.events.append(_phase_switch(t, i, a))
            elif kind == stepper.DEADLOCK:
                self.events.append(_deadlock(t, i, x, s.sim.deadlock_window))
            elif kind == stepper.RESOLUTION:
                self.events.append(_resolution(t, i, a))
            elif kind == stepper.REPLAN:
                self.plans[i] = self.memo.plans[b]
                self.events.append(_replanned(t, i, stepper.REASONS[a], self.plans[i]))
            else:
                self.events.append(_no_path(t, i, bool(a)))
        self.cursor[stepper.N_LOG] = 0

    # -- planning, for both engines: SPEC R4-R7, R13
    def _replan(self, i: int, t: float, cell: tuple[int, int]) -> None:
        reason = "initial" if not self.attempted[i] else "map-change"
        if self.plans[i] is not None and self.s.sim.replan == "on-conflict":
            reason = "conflict"
        amap = self.maps[i]
        if self.compiled:
            plan = self.memo.plan(amap.colour, cell, amap.fingerprint)
        else:
            plan = self.planner.plan(amap.colour, cell)
        amap.mark_planned()
        self.attempted[i] = True
        if plan is None:
            self.failed[i] = True
            self.failed_cell[i] = cell
            self.events.append(_no_path(t, i, self.plans[i] is not None))
            return
        self.failed[i] = False
        self.plans[i] = plan
        self._install(i, plan)
        self.events.append(_replanned(t, i, reason, plan))

    def _install(self, i: int, plan: Plan) -> None:
        """Agent i flies plan from its first leg; the plan arrays grow to hold it."""
        m, e = len(plan.targets), plan.n_escape
        if max(m, e) > self.wps.shape[1]:
            size = max(m, e, 2 * self.wps.shape[1])
            self.wps, self.wcell, self.escape = (
                widened(a, size) for a in (self.wps, self.wcell, self.escape))  # fmt: skip
        self.wps[i, :m] = plan.targets
        self.wcell[i, :m] = plan.waypoints
        self.n_wps[i] = m
        self.leg[i] = 1 if m > 1 else 0
        self.escape[i, :e] = plan.cells[:e]
        self.n_escape[i] = e

    # -- the stages one by one, from Python (the reference engine; the compiled one until
    # its loop kernel is ready)
    def locate(self, p: np.ndarray) -> np.ndarray:
        """Update self.cells (each agent's cell) from p; return the distances to p_g."""
        _locate(p, self.origin[0], self.origin[1], self.res, self.last_cell, self.target[0],
                self.target[1], self.cells, self.distance)  # fmt: skip
        return self.distance

    def switch_phases(self, t: float, d: np.ndarray) -> None:
        """SPEC R9: ranks in order of entry; ties in one step go to the lower index."""
        ranked = int(self.rank.max())
        if ranked == self.n:
            return
        for i in range(self.n):
            if self.phase[i] == PHASE_TRANSIT and d[i] <= self.D:
                self.phase[i] = PHASE_FORMATION
                self.in_transit[i] = False
                ranked += 1
                self.rank[i] = ranked
                self.events.append(_phase_switch(t, i, ranked))
                self.by_rank = np.argsort(np.where(self.rank > 0, self.rank, self.n + 1),
                                          kind="stable")  # fmt: skip

    def check_deadlocks(self, k: int, t: float, d: np.ndarray) -> None:
        """SPEC R8: cyclic behaviour, and the Remark-3 heuristic when resolving."""
        if self.deadlocks is None:
            return
        for i in self.deadlocks.update(k, d, self.in_transit):
            best = float(self.deadlocks.best[i])
            self.events.append(_deadlock(t, i, best, self.s.sim.deadlock_window))
            if self.s.sim.deadlock == "resolve":
                self.growth[i] = min(self.growth[i] + 1, MAX_GROWTH)
                self.remember[i] = True
                self.events.append(_resolution(t, i, int(self.growth[i])))

    def sense_and_plan(self, t: float, p: np.ndarray) -> None:
        """SPEC R1, R2, R6, R7, R13: each phase-1 agent senses, then replans when due."""
        cells = self.cells
        clock = time.perf_counter
        for i in np.flatnonzero(self.in_transit).tolist():
            began = clock()
            self.maps[i].sense(p[i], self._agent_cells(p, cells, i), bool(self.remember[i]))
            cell = (int(cells[i, 0]), int(cells[i, 1]))
            sensed = clock()
            if self._needs_plan(i, cell):
                self._replan(i, t, cell)
            self.timings["sensing"] += sensed - began
            self.timings["planning"] += clock() - sensed

    def _agent_cells(self, p: np.ndarray, cells: np.ndarray, i: int) -> np.ndarray:
        """Cells occupied by the agents agent i detects (R1), each grown by its R8 growth."""
        m = _detected_cells(p, cells, i, self.r_d2, self.growth, self.last_cell, self.detected)
        return self.detected[:m]

    def _needs_plan(self, i: int, cell: tuple[int, int]) -> bool:
        """SPEC R6: is a fresh plan due? A failed attempt (R7) is retried once the map or
        the agent's cell has changed, since on the same map from the same cell it would
        fail again."""
        amap = self.maps[i]
        if not self.attempted[i]:
            return True
        if self.failed[i]:
            return amap.changed or cell != tuple(self.failed_cell[i].tolist())
        if self.s.sim.replan == "on-change":
            return amap.changed
        return not self.planner.clear_from(self.plans[i], int(self.leg[i]), amap.colour, cell)

    def step(self, p: np.ndarray, nxt: np.ndarray) -> None:
        """Write p + dt v into nxt, v from every agent's law (SPEC R15 (3), (4)); in 3D
        phase 2 adds the altitude law."""
        team_step(p, self.phase, self.rank, self.by_rank, self.heading, self.wps, self.n_wps,
                  self.leg, self.target, self.params, self.s.sim.dt, self.v, nxt)  # fmt: skip

    def python_step(self, k: int) -> None:
        """Step k, stage by stage from Python (SPEC R15)."""
        p = self.positions[k]
        now = float(self.t[k])
        d = self.locate(p)  # cells and distances: one computation per step
        self.switch_phases(now, d)
        self.phase_log[k] = self.phase
        if k == self.steps:
            return
        self.check_deadlocks(k, now, d)
        self.sense_and_plan(now, p)
        began = time.perf_counter()
        self.step(p, self.positions[k + 1])
        self.timings["laws"] += time.perf_counter() - began


ENGINES = ("compiled", "reference")


def simulate(
    scenario: Scenario,
    progress: Callable[[int, int], None] | None = None,
    engine: str = "compiled",
) -> Result:
    """Run a scenario from its starts to t_max (SPEC R15) and return the Result.

    engine "compiled" (the default) runs whole steps in numba, on incremental maps (on a
    first run, while a helper compiles that kernel, stage by stage from Python);
    "reference" the plain-Python A* and whole-map recolouring of ctrsim.reference, in a
    Python loop, for tests and benchmarks: both give the same trajectory bit for bit.

    progress, if given, is called as progress(step, steps) every 100 steps. A failure
    inside the loop, or Ctrl-C, is recorded as an `error` event and the steps so far are
    kept: the Result then covers t_0 .. t_k.
    """
    scenario.validate(warn=False)  # loading warned already
    if engine not in ENGINES:
        raise ValueError(f"engine = {engine!r} must be one of {', '.join(ENGINES)}")
    loop = False
    if engine == "compiled":
        ensure_compiled()  # an empty numba cache is filled by two processes at once
        loop = loop_ready()
    began = time.perf_counter()
    run = _Run(scenario, engine, loop)
    steps = scenario.steps
    last = steps
    try:
        begin = 0
        for end in [*range(1, steps + 1, CHUNK), steps + 1]:  # progress after 0, 100, ...
            if run.loop:
                run.advance(end)
            else:
                for run.k in range(begin, end):
                    run.python_step(run.k)
            run.k = begin = end
            if progress is not None and end - 1 < steps:
                run.k = end - 1
                progress(end - 1, steps)
    except (Exception, KeyboardInterrupt) as exc:  # never lose what was computed so far
        detail = {"message": repr(exc), "interrupted": isinstance(exc, KeyboardInterrupt)}
        last = run.k
        run.events.append(Event(float(run.t[last]), -1, "error", detail))
        run.phase_log[last] = run.phase
    return Result(
        scenario=scenario,
        t=run.t[: last + 1],
        positions=run.positions[: last + 1],
        phase=run.phase_log[: last + 1],
        rank=run.rank.copy(),
        events=run.events,
        wall_time=time.perf_counter() - began,
        timings=run.timings,
    )
