"""A plan (SPEC R4, R4b, R5): A* on an agent's map, its escape prefix, Algorithm 1; or
a hybrid A* plan of arcs a fixed-wing can fly (R25)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ..geometry import GRAY, WHITE, cell_centre, cell_of, segment_clear
from ..scenario import Scenario
from ..scenario.planning import plan_radius, primitive_step
from .astar import GOAL_BALL, GOAL_CELL, GOAL_WHITE, Workspace, search
from .hybrid import CURVATURE, LENGTH, PSI, HybridWorkspace, X, Y
from .waypoints import prune


@njit(cache=True, no_cfunc_wrapper=True)
def _copy_path(lin, n, ny, out, at):
    """Append n linear cell indices as (i, j) rows of out from row at; return the new end."""
    for k in range(n):
        out[at + k, 0] = lin[k] // ny
        out[at + k, 1] = lin[k] % ny
    return at + n


@njit(cache=True, no_cfunc_wrapper=True)
def _make_plan(colour, si, sj, gi, gj, world, info, pos, heap, lin, generation, cells, wp, wc, xy):
    """R4 + R4b + R5 in one call: write S into cells, the waypoints' indices into wp,
    their cells into wc and their cell centres (world coordinates) into xy.

    Returns (len(S), escape prefix length, number of waypoints); len(S) = 0 when there is
    no path.
    """
    # SPEC R4b: a start that is not white first escapes through non-black cells to the
    # nearest white one; then SPEC R4: to the target's cell, or to any white cell inside
    # B(p_g, D) when that cell is not white. One search call site for both (each call
    # site of the big search kernel costs compile time), with int64 arguments only
    # (literals would each make numba compile a specialisation).
    ny = colour.shape[1]
    n_cells = np.int64(0)
    n_escape = np.int64(0)
    escape = colour[si, sj] != WHITE
    goal_mode = np.int64(GOAL_CELL if colour[gi, gj] == WHITE else GOAL_BALL)
    for leg in range(2 if escape else 1):
        first = escape and leg == 0
        max_pass = np.int64(GRAY if first else WHITE)
        mode = np.int64(GOAL_WHITE) if first else goal_mode
        n = search(colour, max_pass, si, sj, mode, gi, gj, world, info, pos, heap, lin, generation)
        if n == 0:
            return n, n, n
        # the escape's last cell starts the rest of the path, so it is copied once
        n_cells = _copy_path(lin, n - 1 if first else n, ny, cells, n_cells)
        if first:
            n_escape = n_cells
            si, sj = lin[n - 1] // ny, lin[n - 1] % ny
    n_wp = prune(cells[:n_cells], n_escape, colour, wp)
    for k in range(n_wp):  # xy as geometry.cell_centre: origin + (cell + 0.5) * resolution
        wc[k, 0] = cells[wp[k], 0]
        wc[k, 1] = cells[wp[k], 1]
        xy[k, 0] = world[0] + (wc[k, 0] + 0.5) * world[2]
        xy[k, 1] = world[1] + (wc[k, 1] + 0.5) * world[2]
    return n_cells, n_escape, n_wp


@njit(cache=True, no_cfunc_wrapper=True)
def plan_clear(colour, w, leg, ci, cj, free):
    """Are the agent's cell -> W_leg and every segment W_leg -> ... -> W_M unobstructed?"""
    if leg < w.shape[0] and not segment_clear(colour, ci, cj, w[leg, 0], w[leg, 1], free):
        return False
    for k in range(leg, w.shape[0] - 1):
        if not segment_clear(colour, w[k, 0], w[k, 1], w[k + 1, 0], w[k + 1, 1], free):
            return False
    return True


def aim(world: np.ndarray, goal: tuple[int, int], moving: bool) -> tuple[int, int]:
    """Centre the goal ball of world ((6,) or longer: x0, y0, res, gx, gy, D, ...) on the
    goal cell's centre when the target moves (SPEC R26: a plan is a function of the goal
    cell), in place; return the goal cell as ints."""
    cell = (int(goal[0]), int(goal[1]))
    if moving:
        world[3:5] = cell_centre(np.array(cell), world[:2], world[2])
    return cell


@dataclass(frozen=True)
class Plan:
    """A planned path S (cells), its R4b escape prefix length, its waypoints W (cells),
    and W's cell centres in world coordinates (what law (9) flies to). A hybrid plan
    (SPEC R25) has arcs, (m, 3): each row's heading psi (rad), the curvature (1/m) and
    length (m) of the arc flown from it; its targets are the arcs' start points (m, 2),
    its waypoints and cells their cells, with no escape prefix."""

    cells: np.ndarray
    n_escape: int
    waypoints: np.ndarray
    targets: np.ndarray
    arcs: np.ndarray | None = None


class Planner:
    """Plans on any agent map of one world; owns the reusable work arrays. Its goal is
    p_g's cell; a moving target's (SPEC R26) changes from plan to plan, and its ball
    B(p_g, D) is then centred on that cell, so that a plan is a function of the map,
    the start cell and the goal cell (the plan memo's key)."""

    def __init__(self, shape: tuple[int, int], world: np.ndarray, goal: tuple[int, int],
                 moving: bool = False) -> None:  # fmt: skip
        self.ws = Workspace(shape)
        n = shape[0] * shape[1]
        self.cells = np.zeros((n, 2), np.int64)
        self.wp = np.zeros(n + 1, np.int64)
        self.wc = np.zeros((n + 1, 2), np.int64)
        self.xy = np.zeros((n + 1, 2))
        self.world = np.array(world, np.float64)  # x0, y0, res, gx, gy, D
        self.moving = moving
        self.goal = goal
        self._aim(goal)

    def _aim(self, goal: tuple[int, int]) -> None:
        """Plan to goal from now on (a moving target's ball about the goal cell's centre)."""
        self.goal = aim(self.world, goal, self.moving)
        self._args = (self.goal[0], self.goal[1], self.world, *self.ws.arrays,
                      self.ws.generation, self.cells, self.wp, self.wc, self.xy)  # fmt: skip

    def plan(self, colour: np.ndarray, start: tuple[int, int],
             goal: tuple[int, int] | None = None) -> Plan | None:  # fmt: skip
        """A fresh plan from start on colour (R4, R4b, R5) to goal (a cell; None: the
        planner's goal as it stands), or None when no path exists."""
        if goal is not None and tuple(goal) != self.goal:
            if not self.moving:
                raise ValueError(f"goal {tuple(goal)}: this planner's target is still, at "
                                 f"cell {self.goal}")  # fmt: skip
            self._aim(goal)
        n, n_escape, n_wp = _make_plan(colour, start[0], start[1], *self._args)
        if n == 0:
            return None
        cells = self.cells[:n].copy()
        return Plan(cells, n_escape, self.wc[:n_wp].copy(), self.xy[:n_wp].copy())


def planning_world(s: Scenario) -> tuple[np.ndarray, tuple[int, int]]:
    """What a planner of scenario s needs: (x0, y0, delta_r, gx, gy, D) as a (6,) array,
    and the target's cell (i, j) at t = 0."""
    origin = np.asarray(s.world.origin, np.float64)
    target = np.asarray(s.target.position, np.float64)
    world = np.array([*origin, s.world.resolution, *target, s.switch_radius])
    return world, cell_of(target, origin, s.world.resolution, s.world.shape)


def planner_for(s: Scenario) -> Planner:
    """The planner of scenario s's world and target (every agent of a run shares it)."""
    return Planner(s.world.shape, *planning_world(s), moving=s.has("moves"))


class HybridPlanner:
    """Hybrid A* plans (SPEC R25) on any agent map of one world, from an agent's pose to
    B(p_g, D) about the target's position or, for a moving target, its cell's centre
    (as Planner)."""

    def __init__(self, s: Scenario) -> None:
        world, goal = planning_world(s)
        self.ws = HybridWorkspace(s.world.shape, s.planning.headings)
        self.conf = np.array([*world, primitive_step(s), 1.0 / plan_radius(s),
                              s.planning.headings, s.planning.curvatures], np.float64)  # fmt: skip
        self.moving = s.moving_target
        self.goal = aim(self.conf, goal, self.moving)

    def plan(self, colour: np.ndarray, pose: np.ndarray, goal: tuple[int, int]) -> Plan | None:
        """A fresh plan on colour from pose (x, y, psi; m, rad) to the goal cell goal, or
        None when no path exists (R7)."""
        if self.moving and tuple(goal) != self.goal:
            self.goal = aim(self.conf, goal, self.moving)
        rows = self.ws.search(colour, self.conf, np.asarray(pose, np.float64))
        if rows is None:
            return None
        return self.as_plan(rows[:, [X, Y]], rows[:, [PSI, CURVATURE, LENGTH]])

    def as_plan(self, xy: np.ndarray, arcs: np.ndarray) -> Plan:
        """The Plan of the arcs (m, 3: psi, curvature, length; rad, 1/m, m) flown from the
        points xy (m, 2; m)."""
        x0, y0, res = self.conf[:3]
        cells = np.array([cell_of(p, (x0, y0), res, self.ws.shape) for p in xy],
                         np.int64).reshape(-1, 2)  # fmt: skip
        return Plan(cells, 0, cells, xy, arcs)
