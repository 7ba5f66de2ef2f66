"""The step loop (SPEC R15): phase switches and ranks, sensing and replanning, laws, Euler."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit

from .control import team
from .control.formation import GUARD
from .control.team import PHASE_FORMATION, PHASE_TRANSIT, team_step
from .deadlock import MAX_GROWTH, DeadlockDetector
from .geometry import cell_of
from .gridmap import AgentMap, obstacle_grid
from .planning import Plan, PlanMemo, Planner
from .result import Event, Result
from .scenario import Scenario
from .warmup import ensure_compiled


@njit(cache=True)
def _locate(p, x0, y0, res, last_cell, gx, gy, cells, d):
    """Each agent's grid cell (clipped to the grid) into cells, its horizontal distance
    to p_g (in 3D: to the cylinder's axis) into d."""
    for i in range(p.shape[0]):
        cells[i, 0] = min(max(math.floor((p[i, 0] - x0) / res), 0), last_cell[0])
        cells[i, 1] = min(max(math.floor((p[i, 1] - y0) / res), 0), last_cell[1])
        d[i] = math.hypot(p[i, 0] - gx, p[i, 1] - gy)


@njit(cache=True)
def _detected_cells(p, cells, i, r_d2, growth, last_cell, out):
    """Write into out the cells of the agents within r_d of agent i (R1: in space in 3D),
    each as the (2 g + 1)^2 block of its R8 growth g clipped to the grid; return the count."""
    m = 0
    for j in range(p.shape[0]):
        if j == i:
            continue
        d2 = 0.0
        for c in range(p.shape[1]):
            d2 += (p[i, c] - p[j, c]) * (p[i, c] - p[j, c])
        if d2 > r_d2:
            continue
        g = growth[j]
        for di in range(-g, g + 1):
            a = cells[j, 0] + di
            if a < 0 or a > last_cell[0]:
                continue
            for dj in range(-g, g + 1):
                b = cells[j, 1] + dj
                if 0 <= b <= last_cell[1]:
                    out[m, 0] = a
                    out[m, 1] = b
                    m += 1
    return m


@dataclass
class _Agent:
    """Mutable per-agent state of the step loop."""

    index: int
    map: AgentMap
    plan: Plan | None = None
    attempted: bool = False
    failed_at: tuple[int, int] | None = None  # cell of the last attempt, if it found no path
    remember: bool = False  # keeps the static obstacles it has seen (R2 "static", or R8)


class _Run:
    """One simulation in progress; simulate() drives it step by step."""

    def __init__(self, scenario: Scenario, engine: str) -> None:
        s = scenario
        map_class, planner_class = AgentMap, Planner
        if engine == "reference":
            from . import reference

            map_class, planner_class = reference.ReferenceMap, reference.ReferencePlanner
        self.s = s
        self.n = s.n_agents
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
        # the compiled engine reuses plans made from an equal map and cell (SPEC R6)
        self.memo = PlanMemo(self.planner) if engine == "compiled" else None
        starts = np.asarray(s.agents.starts, np.float64)
        self.heading = np.zeros((self.n, 2))  # unit headings, for the R14 guards
        for i in range(self.n):
            to_target = self.target - starts[i]
            norm = math.hypot(*to_target)
            self.heading[i] = to_target / norm if norm > GUARD else (1.0, 0.0)
        self.agents = [_Agent(i, map_class(truth, s), remember=s.sim.memory == "static")
                       for i in range(self.n)]  # fmt: skip
        self.wps = np.zeros((self.n, 16, 2))  # each plan's waypoints, world coordinates
        self.n_wps = np.zeros(self.n, np.int64)  # 0: no plan yet
        self.leg = np.zeros(self.n, np.int64)  # index of the waypoint being flown to
        f, a = s.formation, s.agents
        params = np.zeros(9)
        params[[team.SPEED, team.EPS_W, team.RADIUS, team.EPS_G, team.L_A, team.EPS_A]] = (
            a.speed, a.eps_w, f.radius, f.eps_g, s.l_a, f.eps_a)  # fmt: skip
        if s.dim == 3:
            params[[team.ALTITUDE, team.EPS_Z, team.CLIMB]] = (f.altitude, f.eps_z, a.climb_speed)
        self.params = params
        self.v = np.zeros((self.n, s.dim))  # velocities of the step, scratch
        self.r_d2 = s.agents.detection_radius**2
        self.last_cell = np.array(self.shape, np.int64) - 1
        self.growth = np.zeros(self.n, np.int64)  # cells by which others enlarge an agent (R8)
        self.detected = np.zeros((self.n * (2 * MAX_GROWTH + 1) ** 2, 2), np.int64)
        self.phase = np.full(self.n, PHASE_TRANSIT, np.int8)
        self.in_transit = np.ones(self.n, bool)  # phase == PHASE_TRANSIT
        self.transit = list(range(self.n))  # the same, as indices
        self.rank = np.zeros(self.n, np.int64)
        self.ranked = 0  # agents with a rank
        self.cells = np.zeros((self.n, 2), np.int64)  # each agent's cell at this step
        self.distance = np.zeros(self.n)  # and its horizontal distance to p_g
        self.by_rank = np.arange(self.n)  # agents by rank; those without one last
        self.events: list[Event] = []
        self.timings = {"sensing": 0.0, "planning": 0.0, "laws": 0.0}  # seconds
        self.deadlocks = None
        if s.sim.deadlock != "off":
            window = max(1, round(s.sim.deadlock_window / s.sim.dt))
            threshold = s.agents.speed * s.sim.deadlock_window / 10.0
            self.deadlocks = DeadlockDetector(self.n, window, threshold)

    # -- (1) phase switches and ranks, SPEC R9
    def locate(self, p: np.ndarray) -> np.ndarray:
        """Update self.cells (each agent's cell) from p; return the distances to p_g."""
        _locate(p, self.origin[0], self.origin[1], self.res, self.last_cell, self.target[0],
                self.target[1], self.cells, self.distance)  # fmt: skip
        return self.distance

    def switch_phases(self, t: float, d: np.ndarray) -> None:
        if self.ranked == self.n:
            return
        for i in range(self.n):  # ties in one step go to the lower index (R9)
            if self.phase[i] == PHASE_TRANSIT and d[i] <= self.D:
                self.phase[i] = PHASE_FORMATION
                self.in_transit[i] = False
                self.transit.remove(i)
                self.ranked += 1
                self.rank[i] = self.ranked
                self.events.append(Event(t, i, "phase_switch", {"rank": int(self.rank[i])}))
                self.by_rank = np.argsort(np.where(self.rank > 0, self.rank, self.n + 1),
                                          kind="stable")  # fmt: skip

    # -- (2) sensing and replanning, SPEC R1, R2, R6, R7, R13
    def sense_and_plan(self, t: float, p: np.ndarray) -> None:
        cells = self.cells
        clock = time.perf_counter
        for i in self.transit:
            a = self.agents[i]
            began = clock()
            a.map.sense(p[i], self._agent_cells(p, cells, i), a.remember)
            cell = (int(cells[i, 0]), int(cells[i, 1]))
            sensed = clock()
            if self._needs_plan(a, cell):
                self._replan(a, t, cell)
            self.timings["sensing"] += sensed - began
            self.timings["planning"] += clock() - sensed

    def _agent_cells(self, p: np.ndarray, cells: np.ndarray, i: int) -> np.ndarray:
        """Cells occupied by the agents agent i detects (R1), each grown by its R8 growth."""
        m = _detected_cells(p, cells, i, self.r_d2, self.growth, self.last_cell, self.detected)
        return self.detected[:m]

    # -- SPEC R8: cyclic behaviour, and the Remark-3 heuristic when resolving
    def check_deadlocks(self, k: int, t: float, d: np.ndarray) -> None:
        if self.deadlocks is None:
            return
        for i in self.deadlocks.update(k, d, self.in_transit):
            a = self.agents[i]
            self.events.append(Event(t, i, "deadlock", {
                "best_distance": float(self.deadlocks.best[i]),
                "window": self.s.sim.deadlock_window,
            }))  # fmt: skip
            if self.s.sim.deadlock == "resolve":
                self.growth[i] = min(self.growth[i] + 1, MAX_GROWTH)
                a.remember = True
                self.events.append(Event(t, i, "deadlock_resolution", {
                    "growth_cells": int(self.growth[i]), "memory": "static",
                }))  # fmt: skip

    def _needs_plan(self, a: _Agent, cell: tuple[int, int]) -> bool:
        """SPEC R6: is a fresh plan due? A failed attempt (R7) is retried once the map or
        the agent's cell has changed, since on the same map from the same cell it would
        fail again."""
        if not a.attempted:
            return True
        if a.failed_at is not None:
            return a.map.changed or cell != a.failed_at
        if self.s.sim.replan == "on-change":
            return a.map.changed
        return not self.planner.clear_from(a.plan, int(self.leg[a.index]), a.map.colour, cell)

    def _replan(self, a: _Agent, t: float, cell: tuple[int, int]) -> None:
        reason = "initial" if not a.attempted else "map-change"
        if a.plan is not None and self.s.sim.replan == "on-conflict":
            reason = "conflict"
        if self.memo is not None:
            plan = self.memo.plan(a.map.colour, cell, a.map.fingerprint)
        else:
            plan = self.planner.plan(a.map.colour, cell)
        a.map.mark_planned()
        a.attempted = True
        if plan is None:  # SPEC R7: keep the previous plan, else fly straight at the target
            a.failed_at = cell
            fallback = "previous-plan" if a.plan is not None else "direct"
            self.events.append(Event(t, a.index, "no_path", {"fallback": fallback}))
            return
        a.failed_at = None
        a.plan = plan
        targets = plan.targets
        m = len(targets)
        if m > self.wps.shape[1]:
            grown = np.zeros((self.n, 2 * m, 2))
            grown[:, : self.wps.shape[1]] = self.wps
            self.wps = grown
        self.wps[a.index, :m] = targets
        self.n_wps[a.index] = m
        self.leg[a.index] = 1 if m > 1 else 0
        self.events.append(Event(t, a.index, "replan", {
            "reason": reason,
            "waypoints": targets.tolist(),
        }))  # fmt: skip

    # -- (3) velocities from each agent's law, (4) the Euler step
    def step(self, p: np.ndarray, nxt: np.ndarray) -> None:
        """Write p + dt v into nxt, v from every agent's law (SPEC R15 (3), (4)); in 3D
        phase 2 adds the altitude law."""
        team_step(p, self.phase, self.rank, self.by_rank, self.heading, self.wps, self.n_wps,
                  self.leg, self.target, self.params, self.s.sim.dt, self.v, nxt)  # fmt: skip


ENGINES = ("compiled", "reference")


def simulate(
    scenario: Scenario,
    progress: Callable[[int, int], None] | None = None,
    engine: str = "compiled",
) -> Result:
    """Run a scenario from its starts to t_max (SPEC R15) and return the Result.

    engine "compiled" (the default) uses the numba kernels and incremental maps;
    "reference" the plain-Python A* and whole-map recolouring of ctrsim.reference, for
    tests and benchmarks: both give the same trajectory bit for bit.

    progress, if given, is called as progress(step, steps) every 100 steps. A failure
    inside the loop, or Ctrl-C, is recorded as an `error` event and the steps so far are
    kept: the Result then covers t_0 .. t_k.
    """
    scenario.validate(warn=False)  # loading warned already
    if engine not in ENGINES:
        raise ValueError(f"engine = {engine!r} must be one of {', '.join(ENGINES)}")
    if engine == "compiled":
        ensure_compiled()  # an empty numba cache is filled by two processes at once
    began = time.perf_counter()
    run = _Run(scenario, engine)
    steps = scenario.steps
    dt = scenario.sim.dt
    t = np.arange(steps + 1) * dt
    positions = np.empty((steps + 1, run.n, scenario.dim))
    positions[0] = scenario.start_positions
    phase = np.empty((steps + 1, run.n), np.int8)
    last = steps
    for k in range(steps):
        p = positions[k]
        now = float(t[k])
        try:
            d = run.locate(p)  # cells and distances: one computation per step
            run.switch_phases(now, d)
            phase[k] = run.phase
            run.check_deadlocks(k, now, d)
            run.sense_and_plan(now, p)
            began_laws = time.perf_counter()
            run.step(p, positions[k + 1])
            run.timings["laws"] += time.perf_counter() - began_laws
            if progress is not None and k % 100 == 0:
                progress(k, steps)
        except (Exception, KeyboardInterrupt) as exc:  # never lose what was computed so far
            detail = {"message": repr(exc), "interrupted": isinstance(exc, KeyboardInterrupt)}
            run.events.append(Event(now, -1, "error", detail))
            phase[k] = run.phase
            last = k
            break
    else:
        run.switch_phases(float(t[steps]), run.locate(positions[steps]))
        phase[steps] = run.phase
    return Result(
        scenario=scenario,
        t=t[: last + 1],
        positions=positions[: last + 1],
        phase=phase[: last + 1],
        rank=run.rank.copy(),
        events=run.events,
        wall_time=time.perf_counter() - began,
        timings=run.timings,
    )
