"""The reference engine, the test oracle: SPEC R1-R15 in plain Python, slowly and plainly,
with the vehicle models (R16-R18b) and the moving frame (R26-R28: a moving target, its
goal cell, the target's frame, time phases, the airspeed band).

`simulate(scenario, engine="reference")` runs simulate_reference: a Python loop over
the steps of R15, a plain-Python A* (heapq, ctrsim.oracle.planner), maps recoloured
whole at every step with numpy, a fresh plan whenever R6 asks for one (no reuse), the
R8 detector in lists. It
shares no step rule with the compiled engine (ctrsim.engine.stepper) and must give the same
trajectories, phases, ranks and events bit for bit (the tests compare them); the
benchmarks time it to measure the speed-up.

Where bit-equality needs the compiled engine's floats it calls compiled float kernels:
the laws' scalar kernels (ctrsim.control), the vehicles' (ctrsim.vehicles.kernels), the
target's track (ctrsim.targets.moving.state_kernel), the time-phase table and `_hypot`,
libm's hypot (Python's math.hypot rounds differently). Algorithm 1 and the supercover
test run as the plain Python of their kernels (`.py_func`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
from scipy import ndimage

from ..control.formation import GUARD
from ..control.time_phase import fill_table, new_table, table_wind
from ..engine.deadlock import MAX_GROWTH
from ..engine.events import deadlock, no_path, phase_switch, replanned, resolution
from ..engine.recording import Recorder
from ..engine.state import params_of
from ..geometry import BLACK, GRAY, WHITE
from ..planning import Plan
from ..planning.plan import planning_world
from ..results.result import Event, Result
from ..results.trajectory import COLUMNS
from ..scenario import Scenario
from ..scenario.world import obstacle_grid
from ..targets.moving import state_kernel
from .laws import _hypot, airspeed, plant, transit
from .planner import ReferencePlanner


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
        self.plan_goal: tuple[int, int] | None = None  # the goal cell of its last attempt


class _ReferenceRun:
    """A run of simulate_reference: the steps of SPEC R15 one after another."""

    def __init__(self, s: Scenario) -> None:
        self.s = s
        self.n, self.dim = s.n_agents, s.dim
        self.res = s.world.resolution
        self.origin = np.asarray(s.world.origin, np.float64)
        self.target = np.asarray(s.target.position, np.float64)
        self.D = s.switch_radius
        self.planner = ReferencePlanner(s.world.shape, *planning_world(s), moving=s.has("moves"))
        self.track = s.target_slot.track(s)  # SPEC R26: where the target is, step by step
        self.target_velocity = np.zeros(2)
        self.goal = self.planner.goal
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
        self.table, self.table_wind = new_table(), None  # SPEC R28's time phases
        self.airspeed_log = np.full((s.steps + 1, self.n), np.nan)

    def move_target(self, k: int) -> None:
        """SPEC R26: p_g and v_T at step k (the track's compiled kernel, for its floats),
        p_g's cell (the plans' goal) and, with time spacing, the time phases of the
        circle as flown (R28: in w - v_T, or in no wind with an airspeed band)."""
        s = self.s
        if s.has("moves"):
            x, y, vx, vy = state_kernel(k * s.sim.dt, self.track)
            self.target = np.array([x, y])
            self.target_velocity = np.array([vx, vy])
            last = np.array(s.world.shape) - 1
            self.goal = (
                min(max(math.floor((x - self.origin[0]) / self.res), 0), last[0]),
                min(max(math.floor((y - self.origin[1]) / self.res), 0), last[1]),
            )
        wind = table_wind(s.has_airspeed_band, s.wind.velocity, self.target_velocity)
        if s.spacing == "time" and wind != self.table_wind:
            fill_table(*wind, s.agents.speed, s.formation.radius, self.table)
            self.table_wind = wind

    def frames(self) -> list[tuple[float, float]]:
        """The wind each agent's heading corrects for: w, or w - v_T in phase 2 (R26)."""
        wx, wy = self.s.wind.velocity
        vx, vy = self.target_velocity
        return [(wx - vx, wy - vy) if ph == 2 else (wx, wy) for ph in self.phase]

    def step(self, k: int) -> None:
        """Step k of SPEC R15; the last step only switches phases."""
        p = self.positions[k]
        t = float(self.t[k])
        self.move_target(k)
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
        frames = self.frames()
        if self.s.has_airspeed_band:  # SPEC R27: the command scaled to the band's airspeed
            for i in range(self.n):
                air, h = airspeed(self.s, v[i], frames[i]), _hypot(v[i, 0], v[i, 1])
                if h > 0.0:
                    v[i, 0], v[i, 1] = v[i, 0] / h * air, v[i, 1] / h * air
                self.airspeed_log[k, i] = air
        self.positions[k + 1], self.heading_log[k], turn = plant(
            self.s, p, v, self.psi, self.omega, gust, frames)  # fmt: skip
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
        if not a.attempted or a.plan_goal != self.goal:  # R26: the goal cell moved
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
        plan = self.planner.plan(amap.colour, cell, self.goal)
        amap.mark_planned()
        a.attempted, a.plan_goal = True, self.goal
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
            vx, vy = transit(self.s, self.agents[i], p, i, self.heading[i], self.target)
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
    if scenario.planning.method != "grid":
        raise ValueError(f"the reference engine plans by the grid only (SPEC R4-R5): run "
                         f'planning.method = "{scenario.planning.method}" on the compiled '
                         "engine; tests hold the hybrid A* to its own checks")  # fmt: skip
    if scenario.has("hears"):
        raise ValueError("the reference engine has the paper's perfect link only (SPEC "
                         "R29): run a scenario with a [comms] table on the compiled engine; "
                         "tests hold the radio to its own checks")  # fmt: skip
    began = time.perf_counter()
    run = _ReferenceRun(scenario)
    for k in range(scenario.steps + 1):
        if progress is not None and k % 100 == 0 and k < scenario.steps:
            progress(k, scenario.steps)
        run.step(k)
    logs = {"positions": run.positions, "phase": run.phase_log, "heading": run.heading_log,
            "turn_rate": run.turn_log, "airspeed": run.airspeed_log}  # fmt: skip
    fields = {c.name: (logs[c.name][:-1] if c.between_steps else logs[c.name])
              if c.present(scenario) else None for c in COLUMNS}  # fmt: skip
    fields["t"] = run.t
    if scenario.sim.record_every > 1:  # every step was kept; record as the engine does
        recorder = Recorder(scenario)
        recorder.take(logs, 0, np.array(run.rank, np.int64))
        fields = recorder.finish()
    return Result(scenario=scenario, rank=np.array(run.rank, np.int64), events=run.events,
                  wall_time=time.perf_counter() - began, **fields)  # fmt: skip
