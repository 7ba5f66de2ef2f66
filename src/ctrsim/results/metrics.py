"""What a run reports (SPEC section 6): formation reached, errors and safety figures."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ..scenario.world import cell_indices, obstacle_grid

if TYPE_CHECKING:
    from ..scenario import Scenario
    from .result import Result


def radius_errors(positions: np.ndarray, target: np.ndarray, radius: float) -> np.ndarray:
    """| ||p_i - p_g|| - L_g | for every step and agent, shape (T, n)."""
    offset = positions[..., :2] - np.asarray(target)[:2]
    return np.abs(np.hypot(offset[..., 0], offset[..., 1]) - radius)


def neighbour_pairs(positions: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Indices (T, m, 2) of angular neighbours around the target: the polygon's sides."""
    offset = positions[..., :2] - np.asarray(target)[:2]
    order = np.argsort(np.arctan2(offset[..., 1], offset[..., 0]), axis=-1, kind="stable")
    n = positions.shape[-2]
    m = 1 if n == 2 else n
    nxt = np.roll(order, -1, axis=-1)
    return np.stack([order[..., :m], nxt[..., :m]], axis=-1)


def side_errors(positions: np.ndarray, target: np.ndarray, side: float) -> np.ndarray:
    """| ||p_i - p_j|| - l | for each pair of angular neighbours, shape (T, m)."""
    pairs = neighbour_pairs(positions, target)
    a = np.take_along_axis(positions[..., :2], pairs[..., 0, None], axis=-2)
    b = np.take_along_axis(positions[..., :2], pairs[..., 1, None], axis=-2)
    d = a - b
    return np.abs(np.hypot(d[..., 0], d[..., 1]) - side)


def formation_ok(
    scenario: Scenario, positions: np.ndarray, sides: np.ndarray | None = None
) -> np.ndarray:
    """Per step: every agent within tol_r of C(p_g, L_g) and every side within tol_l of l
    (sides: the side errors of these steps, if already computed)."""
    tol = scenario.sim.formation_tol
    target = np.asarray(scenario.target.position)
    r_ok = (radius_errors(positions, target, scenario.formation.radius)
            <= tol * scenario.formation.radius).all(axis=-1)  # fmt: skip
    if sides is None:
        sides = side_errors(positions, target, scenario.side)
    s_ok = (sides <= tol * scenario.side).all(axis=-1)
    if scenario.dim == 3:  # in 3D the polygon must also lie in the plane z = z_d
        z_err = np.abs(positions[..., 2] - scenario.formation.altitude)
        r_ok &= (z_err <= tol * scenario.formation.radius).all(axis=-1)
    return r_ok & s_ok


def held_rows(s: Scenario, hold_time: float | None = None) -> float:
    """The steps in a row in formation that count as the formation reached: those of
    hold_time (s; default s.hold_time), both ends included (inf when hold_time is inf).
    The metrics, the env's termination and the bridge's end of a flight all count so."""
    hold = (s.hold_time if hold_time is None else hold_time) / s.sim.dt
    return math.ceil(hold - 1e-9) + 1 if math.isfinite(hold) else math.inf


def wrapped(angles: np.ndarray) -> np.ndarray:
    """Angles (rad, any shape) wrapped into [-pi, pi) (numpy; ctrsim.angles.wrap_kernel
    is the compiled form, into (-pi, pi], for the step)."""
    return (angles + np.pi) % (2.0 * np.pi) - np.pi


CHUNK_ROWS = 4096  # steps a Tally takes at once: its temporaries stay a few MB
SATURATED = 1e-6  # a turn rate within this share of omega_max counts as saturated (a
# lagged turn rate only approaches its clipped command)


class Tally:
    """The figures of SPEC section 6 that need every step, taken in order a chunk of
    consecutive steps at a time, so that a run that records only every k-th step
    (sim.record_every) still reports them over all its steps: the first step of a
    formation held for hold_time, the least inter-agent distance (m, in space in 3D),
    the least distance to a true obstacle cell (m, 0 inside; None without obstacles),
    the steps with an agent inside one, and each agent's path length (m)."""

    def __init__(self, s: Scenario) -> None:
        self.s = s
        need = held_rows(s)  # beyond the run (or inf): never held long enough
        self.need = need if need <= s.steps + 2 else None
        self.grid = obstacle_grid(s)
        self.rows = 0  # steps taken so far
        self.streak = 0  # steps in formation at the end of what was taken
        self.found: int | None = None
        self.last_loose = -1  # the last step with a side error of 1 % of l or more
        self.pair = math.inf
        self.clearance = math.inf
        self.inside = 0
        self.length = np.zeros(s.n_agents)
        self.last: np.ndarray | None = None  # the last step taken (packed), for the motion
        self.ground = (math.inf, 0.0)  # least and greatest ground speed, m/s
        self.turn_max = -math.inf  # the greatest turn rate from the headings, rad/s
        self.rated = self.saturated = 0  # agent-steps with a turn rate, and at omega_max
        self.pending: list[np.ndarray] = []  # steps taken but not yet worked on
        self.held = 0

    def add(
        self, positions: np.ndarray, heading: np.ndarray | None = None,
        turn: np.ndarray | None = None,
    ) -> None:  # fmt: skip
        """Take the next steps of the run: positions (m, n, dim), m >= 0, with the
        headings flown (m, n, rad) and the turn rates (m or m - 1 rows, rad/s) if known.

        Steps are worked on in blocks of CHUNK_ROWS counted from step 0, whatever the
        sizes handed in, so that the figures (the path lengths' float sums too) do not
        depend on how a run was cut; a partial block is copied until it fills."""
        rows = (positions, heading, turn)
        m, begin = len(positions), 0
        if self.held:
            begin = min(CHUNK_ROWS - self.held, m)
            self._hold_back(self._pack(rows, 0, begin))
        whole = begin + (m - begin) // CHUNK_ROWS * CHUNK_ROWS
        for row in range(begin, whole, CHUNK_ROWS):
            self._add(self._pack(rows, row, row + CHUNK_ROWS))
        if whole < m:
            self._hold_back(self._pack(rows, whole, m))

    @property
    def received(self) -> int:
        """Steps taken so far (worked on or held back)."""
        return self.rows + self.held

    def _pack(self, rows: tuple, a: int, b: int) -> np.ndarray:
        """Steps a .. b - 1 as one array (b - a, n (dim + 2)): positions, headings and
        turn rates side by side, nan where not known."""
        positions, heading, turn = rows
        n, dim = self.s.n_agents, self.s.dim
        out = np.full((b - a, n * (dim + 2)), np.nan)
        out[:, : n * dim] = positions[a:b].reshape(b - a, n * dim)
        if heading is not None:
            out[:, n * dim : n * (dim + 1)] = heading[a:b]
        if turn is not None and min(b, len(turn)) > a:
            out[: min(b, len(turn)) - a, n * (dim + 1) :] = turn[a:b]
        return out

    def _hold_back(self, rows: np.ndarray) -> None:
        """Keep rows until the block fills; then work on the block."""
        self.pending.append(rows)
        self.held += len(rows)
        if self.held == CHUNK_ROWS:
            self._flush()

    def _flush(self) -> None:
        self._add(np.concatenate(self.pending))
        self.pending, self.held = [], 0

    def _add(self, packed: np.ndarray) -> None:
        n, dim = self.s.n_agents, self.s.dim
        pos = packed[:, : n * dim].reshape(len(packed), n, dim)
        sides = side_errors(pos, np.asarray(self.s.target.position), self.s.side)
        bad = np.flatnonzero(sides.max(axis=-1) >= 0.01 * self.s.side)
        if len(bad):
            self.last_loose = self.rows + int(bad[-1])
        if self.found is None and self.need is not None:
            self._hold(formation_ok(self.s, pos, sides))
        self.pair = min(self.pair, _pairwise_min(pos))
        if self.s.obstacles:
            self.clearance = min(self.clearance, _obstacle_clearance(self.s, pos))
        self.inside += _steps_inside(self.s, self.grid, pos)
        joined = packed if self.last is None else np.concatenate([self.last[None], packed])
        self._motion(joined, n, dim)
        self.last = packed[-1].copy()
        self.rows += len(packed)

    def _motion(self, joined: np.ndarray, n: int, dim: int) -> None:
        """Path lengths, ground speeds, turn rates and saturation of these steps (joined:
        packed rows, the last step before them first)."""
        pos = joined[:, : n * dim].reshape(len(joined), n, dim)
        flown = np.sqrt((np.diff(pos, axis=0) ** 2).sum(axis=-1))
        self.length += flown.sum(axis=0)
        if len(flown):
            speeds = flown / self.s.sim.dt
            self.ground = (min(self.ground[0], float(speeds.min())),
                           max(self.ground[1], float(speeds.max())))  # fmt: skip
        turns = np.diff(joined[:, n * dim : n * (dim + 1)], axis=0)
        turns = np.abs(wrapped(turns)) / self.s.sim.dt
        if np.isfinite(turns).any():
            self.turn_max = max(self.turn_max, float(np.nanmax(turns)))
        rates = np.abs(joined[1 if self.last is not None else 0 :, n * (dim + 1) :])
        known = np.isfinite(rates)
        self.rated += int(known.sum())
        self.saturated += int((rates[known] >= self.s.max_turn_rate * (1.0 - SATURATED)).sum())

    def _hold(self, ok: np.ndarray) -> None:
        """The first step from which ok holds for `need` steps in a row, across chunks."""
        idx = np.arange(len(ok))
        last_false = np.maximum.accumulate(np.where(ok, -1, idx))
        streak = np.where(last_false < 0, idx + 1 + self.streak, idx - last_false)
        hits = np.flatnonzero(streak >= self.need)
        if len(hits):
            self.found = self.rows + int(hits[0]) + 1 - self.need
        self.streak = int(streak[-1])

    def _saturation(self) -> float | None:
        """Share of the agent-steps turning at omega_max: 0 for the point model, None
        for a fixed-wing whose turn rates are not known."""
        if not self.s.records_turn_rate:
            return 0.0
        return self.saturated / self.rated if self.rated else None

    def _tight_from(self) -> float | None:
        """The first time (s) from which every side error stays below 1 % of l to the
        last step taken; None if it is not below at that step."""
        if self.last_loose == self.rows - 1:
            return None
        return (self.last_loose + 1) * self.s.sim.dt

    def figures(self) -> dict[str, Any]:
        """The figures as metrics.json names them (time_to_formation in s, None if never)."""
        if self.held:
            self._flush()
        return {
            "time_to_formation": None if self.found is None else self.found * self.s.sim.dt,
            "formation_time_1pct": self._tight_from(),
            "min_interagent_distance": self.pair,
            "min_obstacle_clearance": self.clearance if self.s.obstacles else None,
            "steps_inside_obstacle": self.inside,
            "path_length": [float(x) for x in self.length],
            "max_turn_rate": None if self.turn_max == -math.inf else self.turn_max,
            "turn_saturation_fraction": self._saturation(),
            "ground_speed_min": self.ground[0] if self.rows > 1 else None,
            "ground_speed_max": self.ground[1] if self.rows > 1 else None,
            "steps": self.rows - 1,
        }


def _pairwise_min(positions: np.ndarray) -> float:
    """Smallest distance between two agents over these steps (in 3D, in space; hypot, so
    that an altitude of 1e300 m gives its distance, not an overflow)."""
    best = math.inf
    for i in range(positions.shape[1] - 1):
        d = positions[:, i + 1 :] - positions[:, i : i + 1]
        gap = np.hypot(d[..., 0], d[..., 1])
        if d.shape[-1] == 3:
            gap = np.hypot(gap, d[..., 2])
        best = min(best, float(gap.min()))
    return best


def _obstacle_clearance(scenario: Scenario, positions: np.ndarray) -> float:
    """Smallest distance from any agent to any true obstacle (0 inside) over these steps."""
    p = positions[..., :2]
    best = math.inf
    for o in scenario.obstacles:
        x0, y0, x1, y1 = o.inflated(0.0)
        dx = np.maximum(np.maximum(x0 - p[..., 0], 0.0), p[..., 0] - x1)
        dy = np.maximum(np.maximum(y0 - p[..., 1], 0.0), p[..., 1] - y1)
        best = min(best, float(np.hypot(dx, dy).min()))
    return best


def in_obstacle(scenario: Scenario, grid: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """Is each position (..., dim, m) in a true obstacle cell of grid (world.obstacle_grid):
    a bool array of shape positions.shape[:-1]."""
    i, j = cell_indices(positions, *scenario.world.origin, scenario.world.resolution)
    inside = (i >= 0) & (i < grid.shape[0]) & (j >= 0) & (j < grid.shape[1])
    hit = np.zeros(i.shape, bool)
    hit[inside] = grid[i[inside], j[inside]] == 1
    return hit


def _steps_inside(scenario: Scenario, grid: np.ndarray, positions: np.ndarray) -> int:
    """Number of these steps in which some agent is in a true obstacle cell of grid."""
    return int(in_obstacle(scenario, grid, positions).any(axis=-1).sum())


def slot_order_ok(s: Scenario, final: np.ndarray, rank: np.ndarray) -> bool:
    """SPEC R21: at the end every follower of rank k lies within formation_tol * 2 pi / n
    of the angle -2 pi (k - 1) / n from the leader, about p_g (final: positions (n, dim),
    rank (n,), 0 for an agent that never entered: then False)."""
    n = s.n_agents
    if sorted(int(k) for k in rank) != list(range(1, n + 1)):
        return False
    gx, gy = s.target.position
    angle = np.arctan2(final[:, 1] - gy, final[:, 0] - gx)
    leader = angle[int(np.flatnonzero(rank == 1)[0])]
    want = leader - 2.0 * np.pi * (np.asarray(rank) - 1) / n
    off = wrapped(angle - want)
    return bool(np.all(np.abs(off) <= s.sim.formation_tol * 2.0 * np.pi / n))


def compute_metrics(result: Result) -> dict[str, Any]:
    """The metrics.json dictionary of a run (keys are part of the public interface).

    The figures of every step come from result.streamed when the run kept only every
    k-th step (sim.record_every > 1), else from a Tally of result.positions."""
    s = result.scenario
    pos = result.positions
    target = np.asarray(s.target.position)
    figures = result.streamed
    if figures is None:
        tally = Tally(s)
        tally.add(pos, result.heading, result.turn_rate)
        figures = tally.figures()
    kinds = [e.kind for e in result.events]
    order_ok = slot_order_ok(s, pos[-1], result.rank)
    out = {
        "formation_reached": figures["time_to_formation"] is not None and order_ok,
        "time_to_formation": figures["time_to_formation"],
        "formation_time_1pct": figures["formation_time_1pct"],
        "slot_order_ok": order_ok,
        "final_radius_error_max": float(radius_errors(pos[-1], target, s.formation.radius).max()),
        "final_side_error_max": float(side_errors(pos[-1], target, s.side).max()),
        "min_interagent_distance": figures["min_interagent_distance"],
        "min_obstacle_clearance": figures["min_obstacle_clearance"],
        "steps_inside_obstacle": figures["steps_inside_obstacle"],
        "replans": kinds.count("replan"),
        "no_path_events": kinds.count("no_path"),
        "deadlocks": kinds.count("deadlock"),
        "path_length": figures["path_length"],
        "max_turn_rate": figures["max_turn_rate"],
        "turn_saturation_fraction": figures["turn_saturation_fraction"],
        "ground_speed_min": figures["ground_speed_min"],
        "ground_speed_max": figures["ground_speed_max"],
        "ranks": [int(r) for r in result.rank],
        "sim_time": float(result.t[-1]),
        "steps": figures["steps"],
        "wall_time": float(result.wall_time),
    }
    if s.dim == 3:
        out["final_altitude_error_max"] = float(np.abs(pos[-1, :, 2] - s.formation.altitude).max())
    return out
