"""What a run reports (SPEC section 6): formation reached, errors and safety figures."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ..scenario.world import cell_indices, obstacle_grid
from .comms import comms_figures
from .formed import (
    formation_ok,
    held_rows,
    radius_errors,
    side_errors,
    slot_errors,
    slot_order_ok,
    target_states,
    wrapped,
)
from .plans import plan_figures
from .trajectory import PHASE_FORMATION

if TYPE_CHECKING:
    from ..scenario import Scenario
    from .result import Result


CHUNK_ROWS = 4096  # steps a Tally takes at once: its temporaries stay a few MB
SATURATED = 1e-6  # a turn rate within this share of omega_max counts as saturated (a
# lagged turn rate only approaches its clipped command)


# the columns a Tally takes, with the width of a row (n times this) and whether a
# column has one row per step flown (ctrsim.results.trajectory)
TALLIED = (("heading", 1, False), ("turn_rate", 1, True), ("phase", 1, False),
           ("airspeed", 1, True))  # fmt: skip


class Tally:
    """The figures of SPEC section 6 that need every step, taken in order a chunk of
    consecutive steps at a time, so that a run that records only every k-th step
    (sim.record_every) still reports them over all its steps: the first step of a
    formation held for hold_time (the slot order too, SPEC R21b), the least inter-agent
    distance (m, in space in 3D), the least distance to a true obstacle cell (m, 0
    inside; None without obstacles), the steps with an agent inside one, each agent's
    path length (m), ground speeds (from the vehicles' velocities, R21b), turn rates and
    airspeeds (R27)."""

    def __init__(self, s: Scenario) -> None:
        self.s = s
        need = held_rows(s)  # beyond the run (or inf): never held long enough
        self.need = need if need <= s.steps + 2 else None
        self.grid = obstacle_grid(s)
        self.rows = 0  # steps taken so far
        self.streak = 0  # steps in formation at the end of what was taken
        self.found: int | None = None
        self.held_after = 0  # steps in formation from the first formed one on
        self.last_loose = -1  # the last step off by 1 % of a side (time spacing: a slot)
        self.pair = math.inf
        self.clearance = math.inf
        self.inside = 0
        self.length = np.zeros(s.n_agents)
        self.last: np.ndarray | None = None  # the last step taken (packed), for the motion
        self.ground = (math.inf, 0.0)  # least and greatest ground speed, m/s
        self.air = (math.inf, 0.0)  # least and greatest airspeed, m/s (R27)
        self.turn_max = -math.inf  # the greatest turn rate from the headings, rad/s
        self.rated = self.saturated = 0  # agent-steps with a turn rate, and at omega_max
        self.flown = self.air_saturated = 0  # agent-steps flown, and at the band's ends
        self.pending: list[np.ndarray] = []  # steps taken but not yet worked on
        self.held = 0

    def add(self, rows: dict[str, np.ndarray], rank: np.ndarray) -> None:
        """Take the next steps of the run: rows of its columns (ctrsim.results.trajectory)
        by name, positions (m, n, dim), m >= 0, and those of TALLIED it has (the turn
        rates and airspeeds: m or m - 1 rows), with the run's ranks (n,) as they stand
        (an agent in phase 2 at a step has its rank then: ranks do not change).

        Steps are worked on in blocks of CHUNK_ROWS counted from step 0, whatever the
        sizes handed in, so that the figures (the path lengths' float sums too) do not
        depend on how a run was cut; a partial block is copied until it fills."""
        self.rank = np.asarray(rank, np.int64).copy()
        m, begin = len(rows["positions"]), 0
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

    def _pack(self, rows: dict[str, np.ndarray], a: int, b: int) -> np.ndarray:
        """Steps a .. b - 1 as one array (b - a, n (dim + len(TALLIED))): positions, then
        each column of TALLIED side by side, nan where not known."""
        n, dim = self.s.n_agents, self.s.dim
        out = np.full((b - a, n * (dim + len(TALLIED))), np.nan)
        out[:, : n * dim] = rows["positions"][a:b].reshape(b - a, n * dim)
        for c, (name, _, _) in enumerate(TALLIED):
            column = rows.get(name)
            if column is not None and min(b, len(column)) > a:
                at = n * (dim + c)
                out[: min(b, len(column)) - a, at : at + n] = column[a:b]
        return out

    def _column(self, packed: np.ndarray, name: str) -> np.ndarray:
        """The rows (m, n) of a TALLIED column in packed rows."""
        n, dim = self.s.n_agents, self.s.dim
        at = n * (dim + [c[0] for c in TALLIED].index(name))
        return packed[:, at : at + n]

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
        s = self.s
        n, dim = s.n_agents, s.dim
        pos = packed[:, : n * dim].reshape(len(packed), n, dim)
        where = target_states(s, np.arange(self.rows, self.rows + len(packed)))
        target, velocity = where[:, :2], where[:, 2:]
        ranks = np.where(self._column(packed, "phase") == PHASE_FORMATION, self.rank, 0)
        if s.spacing == "time":  # SPEC R28: slots by time phase, in place of the sides
            loose = slot_errors(s, pos, ranks, target, velocity).max(axis=-1) >= 0.01
            sides = None
        else:
            sides = side_errors(pos, target, s.side)
            loose = sides.max(axis=-1) >= 0.01 * s.side
        bad = np.flatnonzero(loose)
        if len(bad):
            self.last_loose = self.rows + int(bad[-1])
        if self.need is not None:
            ok = formation_ok(s, pos, ranks, target, velocity, sides)
            if self.found is None:
                self._hold(ok)
            if self.found is not None:  # the steps in formation from t_f on
                self.held_after += int(ok[max(0, self.found - self.rows) :].sum())
        self.pair = min(self.pair, _pairwise_min(pos))
        if s.obstacles:
            self.clearance = _obstacle_clearance(s, pos, self.clearance)
        self.inside += _steps_inside(s, self.grid, pos)
        joined = packed if self.last is None else np.concatenate([self.last[None], packed])
        self._motion(joined, n, dim)
        self.last = packed[-1].copy()
        self.rows += len(packed)

    def _motion(self, joined: np.ndarray, n: int, dim: int) -> None:
        """Path lengths, ground speeds, airspeeds, turn rates and saturation of the steps
        between joined's rows (packed rows, the last step before them first)."""
        s, dt = self.s, self.s.sim.dt
        pos = joined[:, : n * dim].reshape(len(joined), n, dim)
        step = np.diff(pos, axis=0)
        flown = np.sqrt((step**2).sum(axis=-1))
        self.length += flown.sum(axis=0)
        fresh = joined[1 if self.last is not None else 0 :]
        if len(flown):
            air = self._airspeeds(joined[:-1], step)
            speeds = self._ground_speeds(joined[:-1], step, flown, air)
            self.ground = (min(self.ground[0], float(speeds.min())),
                           max(self.ground[1], float(speeds.max())))  # fmt: skip
            self.air = (min(self.air[0], float(air.min())), max(self.air[1], float(air.max())))
            self.flown += air.size
            band = s.vehicle.airspeed_range
            if band is not None:
                lo, hi = band
                edge = (air <= lo * (1.0 + SATURATED)) | (air >= hi * (1.0 - SATURATED))
                self.air_saturated += int(edge.sum())
        turns = np.diff(self._column(joined, "heading"), axis=0)
        turns = np.abs(wrapped(turns)) / dt
        if np.isfinite(turns).any():
            self.turn_max = max(self.turn_max, float(np.nanmax(turns)))
        rates = np.abs(self._column(fresh, "turn_rate"))
        known = np.isfinite(rates)
        self.rated += int(known.sum())
        self.saturated += int((rates[known] >= s.max_turn_rate * (1.0 - SATURATED)).sum())

    def _airspeeds(self, before: np.ndarray, step: np.ndarray) -> np.ndarray:
        """The horizontal airspeed flown in each step (m, n), m/s: the recorded one with a
        band (R27), else vbar less the climb (R16: sqrt(vbar^2 - v_z^2))."""
        if self.s.has_airspeed_band:
            return self._column(before, "airspeed")
        speed = self.s.agents.speed
        if self.s.dim == 2:
            return np.full(step.shape[:2], speed)
        climb = step[..., 2] / self.s.sim.dt
        return np.sqrt(np.maximum(speed * speed - climb * climb, 0.0))

    def _ground_speeds(self, before: np.ndarray, step: np.ndarray, flown: np.ndarray,
                       air: np.ndarray) -> np.ndarray:  # fmt: skip
        """Each agent's ground speed in each step (m, n), m/s (SPEC R21b): its velocity,
        the air velocity along the heading flown plus the mean wind (and the climb), not
        the chord over dt, which reads low in a turn; the chord where no heading is
        known (air: the airspeeds of those steps, _airspeeds)."""
        dt, (wx, wy) = self.s.sim.dt, self.s.wind.velocity
        psi = self._column(before, "heading")
        vx, vy = air * np.cos(psi) + wx, air * np.sin(psi) + wy
        speed = np.hypot(vx, vy)
        if self.s.dim == 3:
            speed = np.hypot(speed, step[..., 2] / dt)
        return np.where(np.isfinite(psi), speed, flown / dt)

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
        """The first time (s) from which every side error (time spacing: slot error)
        stays below 1 % (of l, of a slot) to the last step taken; None if it is not
        below at that step."""
        if self.last_loose == self.rows - 1:
            return None
        return (self.last_loose + 1) * self.s.sim.dt

    def figures(self) -> dict[str, Any]:
        """The figures as metrics.json names them (time_to_formation in s, None if never)."""
        if self.held:
            self._flush()
        moved = self.rows > 1
        return {
            "time_to_formation": None if self.found is None else self.found * self.s.sim.dt,
            "formation_time_1pct": self._tight_from(),
            "formation_held_fraction": None
            if self.found is None
            else self.held_after / (self.rows - self.found),
            "min_interagent_distance": self.pair,
            "min_obstacle_clearance": self.clearance if self.s.obstacles else None,
            "steps_inside_obstacle": self.inside,
            "path_length": [float(x) for x in self.length],
            "max_turn_rate": None if self.turn_max == -math.inf else self.turn_max,
            "turn_saturation_fraction": self._saturation(),
            "ground_speed_min": self.ground[0] if moved else None,
            "ground_speed_max": self.ground[1] if moved else None,
            "airspeed_min": self.air[0] if moved else None,
            "airspeed_max": self.air[1] if moved else None,
            "airspeed_saturation_fraction": self.air_saturated / self.flown if moved else None,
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


def _obstacle_clearance(scenario: Scenario, positions: np.ndarray, known: float) -> float:
    """The smaller of known (m) and the smallest distance from any agent to any true
    obstacle (0 inside) over these steps, positions (m, n, dim). An obstacle no nearer
    to the steps' bounding box than known is not looked at point by point: the box's gap
    is computed with the same roundings as each point's and is at most each point's
    distance (less a margin for hypot's last bit), so it cannot change the answer."""
    p = positions[..., :2]
    if not p.size:
        return known
    lo, hi = p.min(axis=(0, 1)), p.max(axis=(0, 1))
    best = known
    for o in scenario.obstacles:
        x0, y0, x1, y1 = o.inflated(0.0)
        gap_x = max(max(x0 - float(hi[0]), 0.0), float(lo[0]) - x1)
        gap_y = max(max(y0 - float(hi[1]), 0.0), float(lo[1]) - y1)
        if float(np.hypot(gap_x, gap_y)) * (1.0 - 1e-12) >= best:  # 1e-12: hypot's ulp
            continue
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


def _final_slot_error(s: Scenario, final: np.ndarray, rank: np.ndarray,
                      target: np.ndarray) -> float | None:  # fmt: skip
    """The largest follower's slot error at the end, in slots (SPEC R21, R28: by angle or
    by time phase); None unless every agent has a rank."""
    if sorted(int(k) for k in rank) != list(range(1, s.n_agents + 1)):
        return None
    errors = slot_errors(s, final[None], np.asarray(rank)[None], target[None, :2],
                         target[None, 2:])  # fmt: skip
    return float(errors.max())


def compute_metrics(result: Result) -> dict[str, Any]:
    """The metrics.json dictionary of a run (keys are part of the public interface).

    The figures of every step come from result.streamed when the run kept only every
    k-th step (sim.record_every > 1), else from a Tally of result.positions."""
    s = result.scenario
    pos = result.positions
    figures = result.streamed
    if figures is None:
        tally = Tally(s)
        tally.add({c: getattr(result, c) for c in ("positions", *(c[0] for c in TALLIED))},
                  result.rank)  # fmt: skip
        figures = tally.figures()
    kinds = [e.kind for e in result.events]
    last = target_states(s, np.array([round(result.t[-1] / s.sim.dt)]))[0]
    target = last[:2]
    order_ok = slot_order_ok(s, pos[-1], result.rank, target, last[2:])
    unique = len(set(result.rank.tolist())) == s.n_agents  # SPEC R29: no rank held twice
    formed = figures["time_to_formation"]
    stale = formed is not None and any(e.time <= formed + s.hold_time for e in result.events
                                       if e.kind == "lost")  # SPEC R24: a frozen agent  # fmt: skip
    out = {
        "formation_reached": formed is not None and order_ok and unique and not stale,
        "time_to_formation": figures["time_to_formation"],
        "formation_time_1pct": figures["formation_time_1pct"],
        "formation_held_fraction": figures["formation_held_fraction"],
        "slot_order_ok": order_ok,
        "final_radius_error_max": float(radius_errors(pos[-1], target, s.formation.radius).max()),
        "final_side_error_max": float(side_errors(pos[-1], target, s.side).max()),
        "final_slot_error_max": _final_slot_error(s, pos[-1], result.rank, last),
        "min_interagent_distance": figures["min_interagent_distance"],
        "min_obstacle_clearance": figures["min_obstacle_clearance"],
        "steps_inside_obstacle": figures["steps_inside_obstacle"],
        "replans": kinds.count("replan"),
        "no_path_events": kinds.count("no_path"),
        "deadlocks": kinds.count("deadlock"),
        **plan_figures(result),
        "path_length": figures["path_length"],
        "max_turn_rate": figures["max_turn_rate"],
        "turn_saturation_fraction": figures["turn_saturation_fraction"],
        "ground_speed_min": figures["ground_speed_min"],
        "ground_speed_max": figures["ground_speed_max"],
        "airspeed_min": figures["airspeed_min"],
        "airspeed_max": figures["airspeed_max"],
        "airspeed_saturation_fraction": figures["airspeed_saturation_fraction"],
        **comms_figures(result),
        "ranks": [int(r) for r in result.rank],
        "sim_time": float(result.t[-1]),
        "steps": figures["steps"],
        "wall_time": float(result.wall_time),
    }
    if s.dim == 3:
        out["final_altitude_error_max"] = float(np.abs(pos[-1, :, 2] - s.formation.altitude).max())
    return out
