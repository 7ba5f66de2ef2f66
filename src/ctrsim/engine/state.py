"""The state of a run, as named records of arrays, built in one place from a Scenario.

The compiled step (ctrsim.engine.stepper) reads these records by field name; numba types each
NamedTuple from its fields, so what a compile needs is derived from a state
(numba.typeof, see ctrsim.engine.warmup). Every array is C-contiguous; positions are (n, dim)
per step, cells (i, j) rows, grids indexed [agent, i, j].

Records: Params (the scalars), Maps (every agent's map Psi_i, stacked), Agents (each
agent's planning state), Plans (each agent's waypoints), Team (phases, ranks, the laws'
memory and outputs), Detector (SPEC R8), Memo (plans kept for reuse), Log (events as
integer rows), Trajectory (what the run records), Craft (the vehicles' own state), Link
(what each agent has heard, SPEC R29). RunState holds one of each.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..control.phases import PHASE_TRANSIT
from ..control.time_phase import new_table
from ..geometry import cell_of
from ..links.comms import MESSAGE, slots
from ..results.trajectory import COLUMNS, ring_rows
from ..scenario import Scenario
from ..scenario.world import obstacle_grid
from .arrays import lazy_zeros
from .deadlock import MAX_GROWTH
from .params import Params, params_of
from .recording import GUST_ROWS

DIRTY_CAPACITY = 1 << 16  # cells an agent's map lists as changed since its last plan
N_DIRTY, N_DIFF, OVERFLOW, FINGERPRINT = range(4)  # columns of Maps.status
STEP, AGENT, N_LOG, PAUSE = range(4)  # Log.cursor: the step in progress, the agent, rows
# used, and the pause of ctrsim.Simulation.law_commands (PAUSE_ASKED, then PAUSED)
PAUSE_ASKED, PAUSED = 1, 2
KEEP = 128  # waypoints and escape cells of a plan the memo keeps (and the plan arrays hold)
ROWS_PER_AGENT = 5  # event rows an agent may log in one step


class Maps(NamedTuple):
    """Every agent's coloured map (SPEC R1-R3), row a for agent a (see ctrsim.engine.gridmap)."""

    truth: np.ndarray  # (nx, ny) uint8: the true obstacle cells
    r_d: float  # m
    x0: float
    y0: float
    res: float  # m per cell
    margin: int  # ceil(rho / res) cells
    seen: np.ndarray  # (n, nx, ny) uint8: static cells the agent sees (or remembers)
    black: np.ndarray  # (n, nx, ny) uint16: black sources per cell
    near: np.ndarray  # (n, nx, ny) uint16: black cells within the margin
    colour: np.ndarray  # (n, nx, ny) uint8: WHITE, GRAY, BLACK
    plan: np.ndarray  # (n, nx, ny) uint8: the colours at the last planning attempt
    dirty: np.ndarray  # (n, nx, ny) uint8: changed since then
    dirty_list: np.ndarray  # (n, DIRTY_CAPACITY) int64: those cells, linear
    status: np.ndarray  # (n, 4) int64: N_DIRTY, N_DIFF, OVERFLOW, FINGERPRINT
    sources: np.ndarray  # (n, most, 2) int64: the agent cells each agent sensed last
    n_sources: np.ndarray  # (n,) int64
    last: np.ndarray  # (n, 2) float64: where each agent sensed last
    has_last: np.ndarray  # (n,) bool


class Agents(NamedTuple):
    """Each agent's planning state (SPEC R6-R8, R26)."""

    attempted: np.ndarray  # (n,) bool: a plan was tried
    failed: np.ndarray  # (n,) bool: the last attempt found no path (R7)
    failed_cell: np.ndarray  # (n, 2) int64: from where
    remember: np.ndarray  # (n,) bool: keeps the static cells it saw (R2, R8)
    growth: np.ndarray  # (n,) int64: cells by which others enlarge it (R8)
    plan_goal: np.ndarray  # (n, 2) int64: the goal cell of its last attempt (R26)


class Plans(NamedTuple):
    """Each agent's plan: rows a of each array, n_wps[a] waypoints (0: no plan yet)."""

    wps: np.ndarray  # (n, m, 2) float64: the waypoints' cell centres, m
    wcell: np.ndarray  # (n, m, 2) int64: their cells
    n_wps: np.ndarray  # (n,) int64
    leg: np.ndarray  # (n,) int64: the waypoint being flown to
    escape: np.ndarray  # (n, m, 2) int64: the R4b escape prefix
    n_escape: np.ndarray  # (n,) int64
    arcs: np.ndarray  # (n, m, 3) float64: a hybrid plan's (SPEC R25) psi, curvature, length
    commit: np.ndarray  # (n, 2) int64: its committed horizon's row and loiter turn (-1: none)
    loiter: np.ndarray  # (n,) bool: it ends in a loiter circle, not in B(p_g, D)


class Team(NamedTuple):
    """Phases and ranks (SPEC R9), the laws' memory and their output."""

    phase: np.ndarray  # (n,) int8: PHASE_TRANSIT or PHASE_FORMATION
    in_transit: np.ndarray  # (n,) bool
    rank: np.ndarray  # (n,) int64: 0 until it enters B(p_g, D)
    by_rank: np.ndarray  # (n,) int64: agents by rank, the others last by index
    heading: np.ndarray  # (n, 2) float64: each law's last unit direction (R14 guards)
    target: np.ndarray  # (2,) float64: p_g
    command: np.ndarray  # (n, dim) float64: the laws' desired velocity vbar u_d, m/s
    cells: np.ndarray  # (n, 2) int64: each agent's cell this step
    distance: np.ndarray  # (n,) float64: its horizontal distance to p_g, m
    detected: np.ndarray  # (most, 2) int64: scratch for the agent cells one agent senses
    last_cell: np.ndarray  # (2,) int64: nx - 1, ny - 1
    steer: np.ndarray  # (n, 2) float64: a caller's unit planar direction for the step
    steered: np.ndarray  # (n,) bool: agents whose law steer replaces this step
    views: np.ndarray  # (n, n, dim) float64, m: agent i's view of all positions (R22)
    seen_cells: np.ndarray  # (n, 2) int64: the cells one agent senses the others in
    missed: np.ndarray  # (n,) bool: the agents one agent misses this step
    track: np.ndarray  # (m, 5) float64: the target's motion (ctrsim.targets), SPEC R26
    target_velocity: np.ndarray  # (2,) float64, m/s: v_T at this step
    goal: np.ndarray  # (2,) int64: p_g's cell this step, the plans' goal (R26)
    frame_wind: np.ndarray  # (n, 2) float64, m/s: the wind each agent's heading corrects
    # for (R17): w in phase 1, w_eff = w - v_T in the target's frame in phase 2 (R26)
    phase_table: np.ndarray  # (TABLE_STEPS + 1,) float64: time phases in w_eff (R28)
    table_wind: np.ndarray  # (3,) float64: the w_eff of phase_table, m/s (nan: none yet),
    # and the period T of a revolution in it, s
    feed: np.ndarray  # (n,) float64, rad/s: the laws' feed-forward turn rate (SPEC R25)
    avoid: np.ndarray  # (n,) float64, rad/s: the turn rate flown in place of the heading
    # controller's (a caller's, or R25b's separating turn; nan: none)
    avoiding: np.ndarray  # (n,) bool: in a separating turn (SPEC R25b)


class Detector(NamedTuple):
    """The cyclic-behaviour detector of SPEC R8 (see ctrsim.engine.deadlock)."""

    best: np.ndarray  # (n,) float64: best distance to p_g so far
    ring: np.ndarray  # (window + 1, n) float64: best of the last window steps
    since: np.ndarray  # (n,) int64: step from which each agent's window runs
    hits: np.ndarray  # (n,) int64: scratch, the agents found in deadlock


class Memo(NamedTuple):
    """Plans kept for reuse (see ctrsim.planning.memo): a table and s slots of copies."""

    keys: np.ndarray  # (size, 5) int64: fingerprint, i, j, and the goal cell gi, gj
    tags: np.ndarray  # (size,) int8: EMPTY, SEEN, KEPT
    slots: np.ndarray  # (size,) int64: the copy of a KEPT key
    copies: np.ndarray  # (s, nx, ny) uint8: the maps
    counts: np.ndarray  # (3,) int64: keys, copies, reuses
    kept_n_wp: np.ndarray  # (s,) int64: 0 for a kept "no path"
    kept_wp: np.ndarray  # (s, KEEP, 2) int64
    kept_xy: np.ndarray  # (s, KEEP, 2) float64
    kept_n_escape: np.ndarray  # (s,) int64
    kept_escape: np.ndarray  # (s, KEEP, 2) int64


class Log(NamedTuple):
    """Events as rows (step, agent, kind, a, b) with one float each; see ctrsim.engine.events."""

    rows: np.ndarray  # (capacity, 5) int64
    x: np.ndarray  # (capacity,) float64
    cursor: np.ndarray  # (4,) int64: STEP, AGENT, N_LOG, PAUSE


# What a run records, step k in row k % rows: every step (rows = steps + 1), or a ring the
# recorder empties (sim.record_every > 1): one array (rows, *row shape) per column of the
# trajectory schema, ctrsim.results.trajectory (a column the run does not record: one row,
# written and unused).
Trajectory = NamedTuple("Trajectory", [(c.name, np.ndarray) for c in COLUMNS])


class Craft(NamedTuple):
    """The vehicles' own state (SPEC R16) and the gusts of the steps to come (R18)."""

    psi: np.ndarray  # (n,) float64, rad: the heading (nan: none yet)
    omega: np.ndarray  # (n,) float64, rad/s: the turn rate
    gusts: np.ndarray  # (rows, n, 2) float64, m/s: step k's gust in row k % rows
    forced: np.ndarray  # (n,) float64, rad/s: a caller's turn-rate command (nan: none)


class Link(NamedTuple):
    """What each agent has heard of the others (SPEC R29, ctrsim.links.radio); rows i of
    an (n, n, ...) array are agent i's, columns j about agent j. With a perfect link,
    arrays of one row that the step leaves alone."""

    inbox: np.ndarray  # (n, n, slots, MESSAGE) float64: messages in flight to i from j
    belief: np.ndarray  # (n, n, MESSAGE) float64: the newest message i has of j
    chain: np.ndarray  # (n, n) int8: the pair's loss chain: -1 no message yet, 0 the last
    # delivered, 1 the last lost
    counts: np.ndarray  # (5,) float64: copies sent to agents in range, arrived, the sum
    # of the ages of beliefs used (s), their number, the largest (s)
    rank_views: np.ndarray  # (n, n) int64: the ranks as agent i believes them (0: none)
    order: np.ndarray  # (n, n) int64: agent i's agents by rank (as Team.by_rank)
    entered: np.ndarray  # (n,) int64: the step each agent entered B(p_g, D) (-1: not yet)
    news: np.ndarray  # (n, 4) int64: this step's rank claimed (0: none), the agent heard
    # holding the same rank (-1: none), the rank held and the rank taken
    last_p: np.ndarray  # (n, dim) float64, m: the positions of the step before (ground
    # velocities)
    age: np.ndarray  # (n,) float64, s: the age of the leader belief a law uses (nan: none)


def new_link(s: Scenario) -> Link:
    """Nothing heard yet (SPEC R29): no message in flight or held, no loss drawn."""
    n, m = (s.n_agents, s.n_agents) if s.has("hears") else (1, s.n_agents)
    return Link(
        inbox=np.full((m if n > 1 else 1, n, slots(s) if n > 1 else 1, MESSAGE), -1.0),
        belief=np.full((n, n, MESSAGE), -1.0), chain=np.full((n, n), -1, np.int8),
        counts=np.zeros(5), rank_views=np.zeros((n, m), np.int64),
        order=np.zeros((n, m), np.int64), entered=np.full(m, -1, np.int64),
        news=np.zeros((m, 4), np.int64), last_p=np.array(s.start_positions, np.float64),
        age=np.full(m, np.nan),
    )  # fmt: skip


class RunState(NamedTuple):
    """Everything the compiled step reads and writes."""

    params: Params
    maps: Maps
    agents: Agents
    plans: Plans
    team: Team
    detector: Detector
    memo: Memo
    log: Log
    trajectory: Trajectory
    craft: Craft
    link: Link


def hearing(state: RunState) -> np.int64 | None:
    """stepper.run_steps's hearing: the run's link slot index (params.link, registry.LINKS)
    when the agents hear each other (SPEC R29), else None (the step has no link stage)."""
    return np.int64(state.params.link) if state.params.hears else None


def flat(state: RunState) -> tuple:
    """The state as plain nested tuples, for calling a compiled kernel: numba types plain
    tuples on its fast path (about 5 us a call) and named tuples field by field in Python
    (about 14 us). stepper.run_steps makes the records again from it, Params(*f[0]) and
    so on in RunState's order (free at run time; a RunState built there, or records
    returned from an inlined function, cost seconds of compiling)."""
    return tuple(tuple(record) for record in state)


def new_craft(s: Scenario, gust_rows: int) -> Craft:
    """Headings from agents.headings (Scenario.initial_headings) or none yet (nan); no
    turn; no gusts drawn."""
    n = s.n_agents
    given = s.initial_headings
    psi = np.array(given, np.float64) if given is not None else np.full(n, np.nan)
    return Craft(psi=psi, omega=np.zeros(n), gusts=np.zeros((gust_rows, n, 2)),
                 forced=np.full(n, np.nan))  # fmt: skip


def most_sources(n: int) -> int:
    """The most agent cells one agent can sense at once: n blocks of the largest R8 growth."""
    return n * (2 * MAX_GROWTH + 1) ** 2


def new_maps(truth: np.ndarray, s: Scenario, n: int, n_sources: int) -> Maps:
    """n empty maps of scenario s's world (nothing seen yet: every cell white)."""
    shape = (n, *truth.shape)
    x0, y0 = (float(c) for c in s.world.origin)
    return Maps(
        truth=truth, r_d=s.sensing_reach, x0=x0, y0=y0,
        res=float(s.world.resolution), margin=int(s.margin_cells),
        seen=lazy_zeros(shape, np.uint8), black=lazy_zeros(shape, np.uint16),
        near=lazy_zeros(shape, np.uint16), colour=lazy_zeros(shape, np.uint8),
        plan=lazy_zeros(shape, np.uint8), dirty=lazy_zeros(shape, np.uint8),
        dirty_list=np.zeros((n, DIRTY_CAPACITY), np.int64), status=np.zeros((n, 4), np.int64),
        sources=np.zeros((n, max(n_sources, 1), 2), np.int64),
        n_sources=np.zeros(n, np.int64), last=np.zeros((n, 2)), has_last=np.zeros(n, np.bool_),
    )  # fmt: skip


def new_memo(shape: tuple[int, int], max_bytes: int, max_keys: int) -> Memo:
    """An empty memo for maps of shape (nx, ny): a table for max_keys keys, and as many
    copies as max_bytes holds (at least one)."""
    size = 1 << (2 * max_keys - 1).bit_length()  # a power of two, at least 2 max_keys
    n = max(1, max_bytes // copy_bytes(shape))  # 726 of 200 x 200 cells, 33 of 1e6
    return Memo(
        keys=lazy_zeros((size, 5), np.int64), tags=lazy_zeros((size,), np.int8),
        slots=lazy_zeros((size,), np.int64), copies=lazy_zeros((n, *shape), np.uint8),
        counts=np.zeros(3, np.int64), kept_n_wp=lazy_zeros((n,), np.int64),
        kept_wp=lazy_zeros((n, KEEP, 2), np.int64), kept_xy=lazy_zeros((n, KEEP, 2), np.float64),
        kept_n_escape=lazy_zeros((n,), np.int64), kept_escape=lazy_zeros((n, KEEP, 2), np.int64),
    )  # fmt: skip


def copy_bytes(shape: tuple[int, int]) -> int:
    """Bytes a kept copy takes: the map, and its plan's waypoints and escape prefix."""
    return shape[0] * shape[1] + 3 * 16 * KEEP + 16


def new_plans(n: int, size: int = KEEP) -> Plans:
    """No plan for any of n agents, room for size waypoints each."""
    return Plans(
        wps=np.zeros((n, size, 2)), wcell=np.zeros((n, size, 2), np.int64),
        n_wps=np.zeros(n, np.int64), leg=np.zeros(n, np.int64),
        escape=np.zeros((n, size, 2), np.int64), n_escape=np.zeros(n, np.int64),
        arcs=np.zeros((n, size, 3)), commit=np.full((n, 2), -1, np.int64),
        loiter=np.zeros(n, bool),
    )  # fmt: skip


def new_team(s: Scenario) -> Team:
    """Every agent in phase 1, unranked, heading for the target (R14's first heading)."""
    n = s.n_agents
    target = np.asarray(s.target.position, np.float64)
    heading = np.zeros((n, 2))
    for i, start in enumerate(np.asarray(s.agents.starts, np.float64)):
        to_target = target - start
        norm = math.hypot(*to_target)
        heading[i] = to_target / norm if norm > 1e-9 else (1.0, 0.0)  # control GUARD
    return Team(
        phase=np.full(n, PHASE_TRANSIT, np.int8), in_transit=np.ones(n, np.bool_),
        rank=np.zeros(n, np.int64), by_rank=np.arange(n, dtype=np.int64), heading=heading,
        target=target, command=np.zeros((n, s.dim)), cells=np.zeros((n, 2), np.int64),
        distance=np.zeros(n), detected=np.zeros((most_sources(n), 2), np.int64),
        last_cell=np.array(s.world.shape, np.int64) - 1, steer=np.zeros((n, 2)),
        steered=np.zeros(n, np.bool_),
        views=np.zeros((n if s.noisy or s.has("hears") else 1, n, s.dim)),
        seen_cells=np.zeros((n, 2), np.int64), missed=np.zeros(n, np.bool_),
        track=s.target_slot.track(s), target_velocity=np.zeros(2),
        phase_table=new_table() if s.spacing == "time" else np.zeros(2),
        table_wind=np.full(3, np.nan),
        goal=np.array(cell_of(target, np.asarray(s.world.origin), s.world.resolution,
                                 s.world.shape), np.int64), frame_wind=np.zeros((n, 2)),
        feed=np.zeros(n), avoid=np.full(n, np.nan), avoiding=np.zeros(n, np.bool_),
    )  # fmt: skip


def new_detector(n: int, window: int) -> Detector:
    """A detector with no history, for windows of window steps."""
    return Detector(
        best=np.full(n, np.inf), ring=np.full((window + 1, n), np.inf),
        since=np.zeros(n, np.int64), hits=np.zeros(n, np.int64),
    )  # fmt: skip


def build(s: Scenario, memo: Memo) -> RunState:
    """The state of scenario s at t = 0 (starts recorded, nothing sensed), with memo."""
    n = s.n_agents
    params = params_of(s)
    rows = ring_rows(s)  # every step, or a ring of them (ctrsim.results.trajectory)
    columns = {c.name: np.zeros((rows if c.present(s) else 1, *c.row_shape(s)), c.dtype)
               for c in COLUMNS}  # fmt: skip
    columns["positions"][0] = s.start_positions
    log_rows = max(1024, 8 * ROWS_PER_AGENT * n)
    return RunState(
        params=params,
        maps=new_maps(obstacle_grid(s), s, n, most_sources(n)),
        agents=Agents(
            attempted=np.zeros(n, np.bool_),
            failed=np.zeros(n, np.bool_),
            failed_cell=np.zeros((n, 2), np.int64),
            remember=np.full(n, s.sim.memory == "static"),
            growth=np.zeros(n, np.int64),
            plan_goal=np.zeros((n, 2), np.int64),
        ),
        plans=new_plans(n),
        team=new_team(s),
        detector=new_detector(n, params.window),
        memo=memo,
        log=Log(np.zeros((log_rows, 5), np.int64), np.zeros(log_rows), np.zeros(4, np.int64)),
        trajectory=Trajectory(**columns),
        craft=new_craft(s, GUST_ROWS),
        link=new_link(s),
    )
