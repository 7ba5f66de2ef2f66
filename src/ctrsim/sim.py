"""The step loop (SPEC R15): phase switches and ranks, sensing and replanning, laws, Euler."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .control import team
from .control.formation import GUARD
from .control.team import PHASE_FORMATION, PHASE_TRANSIT, team_velocities
from .deadlock import MAX_GROWTH, DeadlockDetector
from .geometry import cell_centre, cell_of, cells_of
from .gridmap import AgentMap, obstacle_grid
from .planning import Plan, Planner
from .result import Event, Result
from .scenario import Scenario


@dataclass
class _Agent:
    """Mutable per-agent state of the step loop."""

    index: int
    map: AgentMap
    plan: Plan | None = None
    attempted: bool = False
    failed_at: tuple[int, int] | None = None  # cell of the last attempt, if it found no path
    remember: bool = False  # keeps the static obstacles it has seen (R2 "static", or R8)
    growth: int = 0  # cells by which others enlarge this agent when they see it (R8)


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
        self.r_d2 = s.agents.detection_radius**2
        self.not_self = ~np.eye(self.n, dtype=bool)
        self.last_cell = np.array(self.shape) - 1
        self.phase = np.full(self.n, PHASE_TRANSIT, np.int8)
        self.rank = np.zeros(self.n, np.int64)
        self.by_rank = np.arange(self.n)  # agents by rank; those without one last
        self.events: list[Event] = []
        self.timings = {"sensing": 0.0, "planning": 0.0, "laws": 0.0}  # seconds
        self.deadlocks = None
        if s.sim.deadlock != "off":
            window = max(1, round(s.sim.deadlock_window / s.sim.dt))
            threshold = s.agents.speed * s.sim.deadlock_window / 10.0
            self.deadlocks = DeadlockDetector(self.n, window, threshold)

    # -- (1) phase switches and ranks, SPEC R9
    def target_distance(self, p: np.ndarray) -> np.ndarray:
        """Horizontal distance of every agent to p_g (in 3D: to the cylinder's axis)."""
        offset = p[:, :2] - self.target
        return np.hypot(offset[:, 0], offset[:, 1])

    def switch_phases(self, t: float, d: np.ndarray) -> None:
        if self.rank.all():
            return
        for i in range(self.n):  # ties in one step go to the lower index (R9)
            if self.phase[i] == PHASE_TRANSIT and d[i] <= self.D:
                self.phase[i] = PHASE_FORMATION
                self.rank[i] = int(self.rank.max()) + 1
                self.events.append(Event(t, i, "phase_switch", {"rank": int(self.rank[i])}))
                self.by_rank = np.argsort(np.where(self.rank > 0, self.rank, self.n + 1),
                                          kind="stable")  # fmt: skip

    # -- (2) sensing and replanning, SPEC R1, R2, R6, R7, R13
    def sense_and_plan(self, t: float, p: np.ndarray) -> None:
        transit = np.flatnonzero(self.phase == PHASE_TRANSIT)
        if len(transit) == 0:
            return
        diff = p[:, None, :] - p[None, :, :]
        detected = (diff * diff).sum(axis=-1) <= self.r_d2  # R1: within r_d (in space in 3D)
        detected &= self.not_self
        cells = cells_of(p, self.origin, self.res, self.shape)
        clock = time.perf_counter
        for i in transit:
            a = self.agents[i]
            began = clock()
            a.map.sense(p[i], self._agent_cells(cells, detected[i]), a.remember)
            cell = (int(cells[i, 0]), int(cells[i, 1]))
            sensed = clock()
            if self._needs_plan(a, cell):
                self._replan(a, t, cell)
            self.timings["sensing"] += sensed - began
            self.timings["planning"] += clock() - sensed

    def _agent_cells(self, cells: np.ndarray, seen: np.ndarray) -> np.ndarray:
        """Cells occupied by the detected agents (R1), each grown by its R8 enlargement."""
        blocks = []
        for j in np.flatnonzero(seen):
            g = self.agents[j].growth
            if g == 0:
                blocks.append(cells[j : j + 1])
                continue
            di, dj = np.mgrid[-g : g + 1, -g : g + 1]
            block = cells[j] + np.stack([di.ravel(), dj.ravel()], axis=1)
            inside = ((block >= 0) & (block <= self.last_cell)).all(axis=1)
            blocks.append(block[inside])
        return np.concatenate(blocks) if blocks else cells[:0]

    # -- SPEC R8: cyclic behaviour, and the Remark-3 heuristic when resolving
    def check_deadlocks(self, k: int, t: float, d: np.ndarray) -> None:
        if self.deadlocks is None:
            return
        for i in self.deadlocks.update(k, d, self.phase == PHASE_TRANSIT):
            a = self.agents[i]
            self.events.append(Event(t, i, "deadlock", {
                "best_distance": float(self.deadlocks.best[i]),
                "window": self.s.sim.deadlock_window,
            }))  # fmt: skip
            if self.s.sim.deadlock == "resolve":
                a.growth = min(a.growth + 1, MAX_GROWTH)
                a.remember = True
                self.events.append(Event(t, i, "deadlock_resolution", {
                    "growth_cells": a.growth, "memory": "static",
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
        targets = cell_centre(plan.waypoints, self.origin, self.res)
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

    # -- (3) velocities from each agent's law
    def velocities(self, p: np.ndarray) -> np.ndarray:
        """Every agent's velocity (SPEC R15 (3)); in 3D phase 2 adds the altitude law."""
        v = np.empty_like(p)
        team_velocities(p, self.phase, self.rank, self.by_rank, self.heading, self.wps,
                        self.n_wps, self.leg, self.target, self.params, v)  # fmt: skip
        return v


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
    began = time.perf_counter()
    if engine not in ENGINES:
        raise ValueError(f"engine = {engine!r} must be one of {', '.join(ENGINES)}")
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
            d = run.target_distance(p)  # one computation for phases and deadlocks
            run.switch_phases(now, d)
            phase[k] = run.phase
            run.check_deadlocks(k, now, d)
            run.sense_and_plan(now, p)
            began_laws = time.perf_counter()
            positions[k + 1] = p + dt * run.velocities(p)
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
        run.switch_phases(float(t[steps]), run.target_distance(positions[steps]))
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
