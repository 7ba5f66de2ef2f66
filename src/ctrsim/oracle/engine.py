"""The reference engine, the test oracle: SPEC R1-R15 in plain Python, slowly and plainly.

`simulate(scenario, engine="reference")` runs simulate_reference: a Python loop over
the steps of R15, a plain-Python A* (heapq), maps recoloured whole at every step with
numpy, a fresh plan whenever R6 asks for one (no reuse), the R8 detector in lists. It
shares no step rule with the compiled engine (ctrsim.engine.stepper) and must give the same
trajectories, phases, ranks and events bit for bit (the tests compare them); the
benchmarks time it to measure the speed-up.

Where bit-equality needs the compiled engine's floats it calls compiled float kernels:
the laws' scalar kernels (ctrsim.control) and `_hypot` below, libm's hypot (Python's
math.hypot rounds differently). Algorithm 1 and the supercover test run as the plain
Python of their kernels (`.py_func`).
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Callable

import numpy as np
from scipy import ndimage

from ..control.formation import GUARD
from ..control.time_phase import fill_table, new_table
from ..engine.deadlock import MAX_GROWTH
from ..engine.events import deadlock, no_path, phase_switch, replanned, resolution
from ..engine.recording import Recorder
from ..engine.state import params_of
from ..geometry import BLACK, GRAY, WHITE, cell_centre
from ..planning import Plan, plan_clear
from ..planning.plan import planning_world
from ..planning.waypoints import prune
from ..results.result import Event, Result
from ..results.trajectory import COLUMNS
from ..scenario import Scenario
from ..scenario.world import obstacle_grid
from .laws import _hypot, plant, transit

SQRT2 = math.sqrt(2.0)
_MOVES = ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1))


class ReferenceMap:
    """Psi_i recoloured from scratch at every step with numpy (R1-R3)."""

    def __init__(self, truth: np.ndarray, scenario: Scenario) -> None:
        self.truth = truth.astype(bool)
        self.m = scenario.margin_cells
        self.res = scenario.world.resolution
        x0, y0 = scenario.world.origin
        nx, ny = truth.shape
        self.cx0 = x0 + np.arange(nx)[:, None] * self.res  # lower-left corners of the cells
        self.cy0 = y0 + np.arange(ny)[None, :] * self.res
        self.r_d = scenario.agents.detection_radius
        self.seen = np.zeros(truth.shape, bool)
        self.colour = np.zeros(truth.shape, np.uint8)
        self.planned = self.colour.copy()

    def sense(self, position: np.ndarray, agent_cells: np.ndarray, remember: bool) -> None:
        """Recolour the whole map from what is detected at position."""
        x, y = float(position[0]), float(position[1])
        dx = np.maximum(np.maximum(self.cx0 - x, 0.0), x - (self.cx0 + self.res))
        dy = np.maximum(np.maximum(self.cy0 - y, 0.0), y - (self.cy0 + self.res))
        visible = self.truth & (dx * dx + dy * dy <= self.r_d * self.r_d)
        self.seen = (self.seen | visible) if remember else visible
        black = self.seen.copy()
        cells = np.asarray(agent_cells, np.int64).reshape(-1, 2)
        black[cells[:, 0], cells[:, 1]] = True
        size = 2 * self.m + 1
        near = ndimage.maximum_filter(black, size=size, mode="constant") if self.m else black
        self.colour = np.where(black, BLACK, np.where(near, GRAY, WHITE)).astype(np.uint8)

    @property
    def changed(self) -> bool:
        """Does the map differ from the one of the last planning attempt?"""
        return not np.array_equal(self.colour, self.planned)

    def mark_planned(self) -> None:
        """Record the current colours as the map the plan was made on."""
        self.planned = self.colour.copy()


def _heuristic(i: int, j: int, goal: tuple[int, int] | None, ball: np.ndarray | None):
    """(h, straight part, diagonal part): octile to a cell, distance to a ball, or 0."""
    if goal is not None:
        dx, dy = abs(i - goal[0]), abs(j - goal[1])
        lo = min(dx, dy)
        return (max(dx, dy) - lo) + lo * SQRT2, max(dx, dy) - lo, lo
    if ball is not None:
        x0, y0, res, gx, gy, radius = ball
        cx, cy = x0 + (i + 0.5) * res - gx, y0 + (j + 0.5) * res - gy
        return max(0.0, math.sqrt(cx * cx + cy * cy) - radius) / res, 0, 0
    return 0.0, 0, 0


def _search(colour, max_pass, start, goal=None, ball=None) -> list[tuple[int, int]] | None:
    """A* (or Dijkstra to the nearest white cell when neither goal nor ball) with heapq."""
    nx, ny = colour.shape
    g = {start: (0, 0)}
    parent = {start: None}
    h0 = _heuristic(*start, goal, ball)[0]
    heap = [(h0, h0, start[0] * ny + start[1])]
    closed = set()
    while heap:
        _, _, node = heapq.heappop(heap)
        if node in closed:
            continue
        closed.add(node)
        i, j = divmod(node, ny)
        if _is_goal(colour, i, j, goal, ball):
            path = [(i, j)]
            while parent[path[-1]] is not None:
                path.append(parent[path[-1]])
            return path[::-1]
        gs, gd = g[(i, j)]
        for di, dj in _MOVES:
            a, b = i + di, j + dj
            if not (0 <= a < nx and 0 <= b < ny) or colour[a, b] > max_pass:
                continue
            diagonal = di != 0 and dj != 0
            if diagonal and (colour[a, j] > max_pass or colour[i, b] > max_pass):
                continue
            if a * ny + b in closed:
                continue
            ns, nd = (gs, gd + 1) if diagonal else (gs + 1, gd)
            old = g.get((a, b))
            if old is not None and ns + nd * SQRT2 >= old[0] + old[1] * SQRT2:
                continue
            g[(a, b)] = (ns, nd)
            parent[(a, b)] = (i, j)
            h, hs, hd = _heuristic(a, b, goal, ball)
            f = (ns + hs) + (nd + hd) * SQRT2 if goal is not None else ns + nd * SQRT2 + h
            heapq.heappush(heap, (f, h, a * ny + b))
    return None


def _is_goal(colour, i, j, goal, ball) -> bool:
    if goal is not None:
        return (i, j) == goal
    if colour[i, j] != WHITE:
        return False
    if ball is None:
        return True
    x0, y0, res, gx, gy, radius = ball
    cx, cy = x0 + (i + 0.5) * res - gx, y0 + (j + 0.5) * res - gy
    return cx * cx + cy * cy <= radius * radius


class ReferencePlanner:
    """R4, R4b and R5 in plain Python; the same interface as planning.Planner."""

    def __init__(self, shape: tuple[int, int], world: np.ndarray, goal: tuple[int, int]) -> None:
        self.world = np.asarray(world, np.float64)
        self.goal = goal

    def plan(self, colour: np.ndarray, start: tuple[int, int]) -> Plan | None:
        """A fresh plan from start on colour, or None when no path exists."""
        prefix: list[tuple[int, int]] = []
        if colour[start] != WHITE:
            escape = _search(colour, GRAY, start)
            if escape is None:
                return None
            prefix, start = escape[:-1], escape[-1]
        if colour[self.goal] == WHITE:
            rest = _search(colour, WHITE, start, goal=self.goal)
        else:
            rest = _search(colour, WHITE, start, ball=self.world)
        if rest is None:
            return None
        cells = np.array(prefix + rest, np.int64)
        out = np.empty(len(cells) + 1, np.int64)
        n_wp = prune.py_func(cells, len(prefix), colour, out)
        w = cells[out[:n_wp]]
        return Plan(cells, len(prefix), w, cell_centre(w, self.world[:2], self.world[2]))

    def clear_from(self, plan: Plan, leg: int, colour: np.ndarray, cell: tuple[int, int]) -> bool:
        """Is the rest of plan, from the agent's cell through W_leg, unobstructed?"""
        free = plan.cells[: plan.n_escape]
        return bool(plan_clear.py_func(colour, plan.waypoints, leg, cell[0], cell[1], free))


class _Agent:
    """One agent's planning state and plan (SPEC R6-R8)."""

    def __init__(self, remember: bool) -> None:
        self.attempted = False
        self.failed = False
        self.failed_cell = (0, 0)
        self.remember = remember
        self.growth = 0
        self.plan: Plan | None = None
        self.leg = 0


class _ReferenceRun:
    """A run of simulate_reference: the steps of SPEC R15 one after another."""

    def __init__(self, s: Scenario) -> None:
        self.s = s
        self.n, self.dim = s.n_agents, s.dim
        self.res = s.world.resolution
        self.origin = np.asarray(s.world.origin, np.float64)
        self.target = np.asarray(s.target.position, np.float64)
        self.D = s.switch_radius
        self.planner = ReferencePlanner(s.world.shape, *planning_world(s))
        truth = obstacle_grid(s)
        self.maps = [ReferenceMap(truth, s) for _ in range(self.n)]
        self.agents = [_Agent(s.sim.memory == "static") for _ in range(self.n)]
        self.phase = [1] * self.n  # 1: transit, 2: formation
        self.rank = [0] * self.n
        self.heading = []  # each law's last unit direction (SPEC R14)
        for start in s.agents.starts:
            dx, dy = self.target[0] - start[0], self.target[1] - start[1]
            norm = math.hypot(dx, dy)
            self.heading.append((dx / norm, dy / norm) if norm > GUARD else (1.0, 0.0))
        self.events: list[Event] = []
        self.t = np.arange(s.steps + 1) * s.sim.dt
        self.positions = np.empty((s.steps + 1, self.n, self.dim))
        self.positions[0] = s.start_positions
        self.phase_log = np.empty((s.steps + 1, self.n), np.int8)
        self.heading_log = np.empty((s.steps + 1, self.n))
        self.turn_log = np.full((s.steps + 1, self.n), np.nan)
        given = s.initial_headings
        self.psi = list(given) if given else [math.nan] * self.n
        self.omega = [0.0] * self.n
        self.gusts = np.random.default_rng(s.sim.seed) if s.wind.gust > 0 else None
        self.window = max(1, round(s.sim.deadlock_window / s.sim.dt))
        self.threshold = s.agents.speed * s.sim.deadlock_window / 10.0
        self.best = [math.inf] * self.n  # R8: best distance so far, and its history
        self.history: list[list[float]] = []
        self.since = [0] * self.n
        self.params = params_of(s)  # the scalars the laws' kernels read
        self.table = new_table()  # SPEC R28's time phases in the (still) wind
        fill_table(*s.wind.velocity, s.agents.speed, s.formation.radius, self.table)

    def step(self, k: int) -> None:
        """Step k of SPEC R15; the last step only switches phases."""
        p = self.positions[k]
        t = float(self.t[k])
        last = np.array(self.s.world.shape) - 1
        cells = [(min(max(math.floor((p[i, 0] - self.origin[0]) / self.res), 0), last[0]),
                  min(max(math.floor((p[i, 1] - self.origin[1]) / self.res), 0), last[1]))
                 for i in range(self.n)]  # fmt: skip
        d = [_hypot(p[i, 0] - self.target[0], p[i, 1] - self.target[1]) for i in range(self.n)]
        self.switch_phases(t, d)
        self.phase_log[k] = self.phase
        if k == self.s.steps:
            self.heading_log[k] = self.psi
            return
        if self.s.sim.deadlock != "off":
            self.check_deadlocks(k, t, d)
        for i in range(self.n):
            if self.phase[i] == 1:
                self.sense_and_plan(i, t, p, cells)
        v = np.array([self.velocity(i, p) for i in range(self.n)])
        gust = (self.gusts.normal(0.0, self.s.wind.gust, (self.n, 2)) if self.gusts
                else np.zeros((self.n, 2)))  # fmt: skip
        self.positions[k + 1], self.heading_log[k], turn = plant(self.s, p, v, self.psi,
                                                                 self.omega, gust)  # fmt: skip
        if self.s.records_turn_rate:
            self.turn_log[k] = turn

    def switch_phases(self, t: float, d: list[float]) -> None:
        """SPEC R9: ranks in order of entry into B(p_g, D), ties to the lower index."""
        for i in range(self.n):
            if self.phase[i] == 1 and d[i] <= self.D:
                self.phase[i] = 2
                self.rank[i] = max(self.rank) + 1
                self.events.append(phase_switch(t, i, self.rank[i]))

    def check_deadlocks(self, k: int, t: float, d: list[float]) -> None:
        """SPEC R8: a phase-1 agent whose best distance improved by less than vbar T_dl
        / 10 over T_dl; resolving grows its block by a cell and makes it remember."""
        self.best = [min(b, x) for b, x in zip(self.best, d, strict=True)]
        self.history.append(list(self.best))
        if k < self.window:
            return
        before = self.history[k - self.window]
        for i in range(self.n):
            stalled = before[i] - self.best[i] < self.threshold
            if self.phase[i] == 1 and k - self.since[i] >= self.window and stalled:
                self.since[i] = k
                self.events.append(deadlock(t, i, self.best[i], self.s.sim.deadlock_window))
                if self.s.sim.deadlock == "resolve":
                    a = self.agents[i]
                    a.growth = min(a.growth + 1, MAX_GROWTH)
                    a.remember = True
                    self.events.append(resolution(t, i, a.growth))

    def agent_cells(self, i: int, p: np.ndarray, cells: list) -> list[tuple[int, int]]:
        """R1 and R8: the cells of the agents within r_d of agent i, each grown."""
        out = []
        nx, ny = self.s.world.shape
        for j in range(self.n):
            d2 = 0.0
            for c in range(self.dim):
                d2 += (p[i, c] - p[j, c]) * (p[i, c] - p[j, c])
            r_d = self.s.agents.detection_radius
            if j == i or d2 > r_d * r_d:
                continue
            g = self.agents[j].growth
            out += [(a, b) for a in range(cells[j][0] - g, cells[j][0] + g + 1)
                    for b in range(cells[j][1] - g, cells[j][1] + g + 1)
                    if 0 <= a < nx and 0 <= b < ny]  # fmt: skip
        return out

    def sense_and_plan(self, i: int, t: float, p: np.ndarray, cells: list) -> None:
        """SPEC R1, R2, R6, R7, R13: agent i senses, then replans when a plan is due."""
        a, amap = self.agents[i], self.maps[i]
        amap.sense(p[i], np.array(self.agent_cells(i, p, cells), np.int64), a.remember)
        cell = cells[i]
        if not a.attempted:
            due = True
        elif a.failed:
            due = amap.changed or cell != a.failed_cell
        elif self.s.sim.replan == "on-change":
            due = amap.changed
        else:
            due = not self.planner.clear_from(a.plan, a.leg, amap.colour, cell)
        if not due:
            return
        reason = "initial" if not a.attempted else "map-change"
        if a.plan is not None and self.s.sim.replan == "on-conflict":
            reason = "conflict"
        plan = self.planner.plan(amap.colour, cell)
        amap.mark_planned()
        a.attempted = True
        a.failed = plan is None
        if plan is None:
            a.failed_cell = cell
            self.events.append(no_path(t, i, a.plan is not None))
            return
        a.plan, a.leg = plan, (1 if len(plan.targets) > 1 else 0)
        self.events.append(replanned(t, i, reason, plan.targets.tolist()))

    def velocity(self, i: int, p: np.ndarray) -> tuple[float, ...]:
        """Agent i's velocity: law (9) in phase 1; in phase 2 its formation law's own
        kernel (ctrsim.registry.LAWS: the production code, which its own tests hold to
        SPEC sections 4, 5 and 9), called on the ranks this engine assigned."""
        speed = self.s.agents.speed
        if self.phase[i] == 1:
            vx, vy = transit(self.s, self.agents[i], p, i, self.heading[i])
            self.heading[i] = (vx / speed, vy / speed)
            return (vx, vy) if self.dim == 2 else (vx, vy, 0.0)
        order = sorted(range(self.n), key=lambda j: (self.rank[j] == 0, self.rank[j], j))
        vx, vy, vz, hx, hy = self.s.law_slot.command(
            i, p, np.array(self.rank, np.int64), np.array(order, np.int64),
            np.array(self.heading, np.float64), self.target, self.params, self.table)  # fmt: skip
        self.heading[i] = (hx, hy)
        return (vx, vy) if self.dim == 2 else (vx, vy, vz)


def simulate_reference(
    scenario: Scenario, progress: Callable[[int, int], None] | None = None
) -> Result:
    """Run scenario with the reference engine (see the module's docstring); progress, if
    given, is called as progress(step, steps) every 100 steps."""
    if scenario.noisy:
        raise ValueError("the reference engine has no imperfect sensing (SPEC R22): run "
                         "a scenario with [sensing] noise on the compiled engine")  # fmt: skip
    if scenario.has("moves") or scenario.has_airspeed_band:
        raise ValueError(
            "the reference engine has no moving target (SPEC R26) and no "
            "airspeed band (R27): run such a scenario on the compiled engine"
        )
    began = time.perf_counter()
    run = _ReferenceRun(scenario)
    for k in range(scenario.steps + 1):
        if progress is not None and k % 100 == 0 and k < scenario.steps:
            progress(k, scenario.steps)
        run.step(k)
    logs = {"positions": run.positions, "phase": run.phase_log, "heading": run.heading_log,
            "turn_rate": run.turn_log}  # fmt: skip
    fields = {c.name: (logs[c.name][:-1] if c.between_steps else logs[c.name])
              if c.present(scenario) else None for c in COLUMNS}  # fmt: skip
    fields["t"] = run.t
    if scenario.sim.record_every > 1:  # every step was kept; record as the engine does
        recorder = Recorder(scenario)
        recorder.take(logs, 0, np.array(run.rank, np.int64))
        fields = recorder.finish()
    return Result(scenario=scenario, rank=np.array(run.rank, np.int64), events=run.events,
                  wall_time=time.perf_counter() - began, **fields)  # fmt: skip
