"""A* (SPEC R4) and the planner's R4b escape, checked against a brute-force Dijkstra."""

from __future__ import annotations

import heapq
import itertools
import math

import numpy as np
import pytest
from scipy import ndimage

from ctrsim.geometry import BLACK, GRAY, WHITE
from ctrsim.planning import Plan, Planner, astar, waypoints

Cell = tuple[int, int]
SQRT2 = math.sqrt(2.0)
MOVES = [(di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1) if (di, dj) != (0, 0)]


def legal_move(passable: np.ndarray, a: Cell, b: Cell) -> bool:
    """Is a -> b one R4 move: 8-neighbours, b enterable, no corner cutting on a diagonal?"""
    di, dj = b[0] - a[0], b[1] - a[1]
    if max(abs(di), abs(dj)) != 1:
        return False
    nx, ny = passable.shape
    if not (0 <= b[0] < nx and 0 <= b[1] < ny) or not passable[b]:
        return False
    return not (di and dj) or bool(passable[a[0] + di, a[1]] and passable[a[0], a[1] + dj])


def dijkstra(passable: np.ndarray, start: Cell) -> dict[Cell, float]:
    """Least R4 cost from start to every reachable cell (start itself is always a source)."""
    dist = {start: 0.0}
    heap = [(0.0, start)]
    done = set()
    while heap:
        d, a = heapq.heappop(heap)
        if a in done:
            continue
        done.add(a)
        for di, dj in MOVES:
            b = (a[0] + di, a[1] + dj)
            if legal_move(passable, a, b):
                nd = d + (SQRT2 if di and dj else 1.0)
                if nd < dist.get(b, math.inf) - 1e-12:
                    dist[b] = nd
                    heapq.heappush(heap, (nd, b))
    return dist


def path_cost(path: list[Cell] | np.ndarray) -> float:
    """Sum of the R4 step costs along path."""
    return sum(SQRT2 if a[0] != b[0] and a[1] != b[1] else 1.0 for a, b in itertools.pairwise(path))


def assert_legal_path(passable: np.ndarray, path: list[Cell]) -> None:
    """Every step of path is a legal R4 move on passable (so no cell is entered illegally)."""
    for a, b in itertools.pairwise(path):
        assert legal_move(passable, tuple(a), tuple(b)), (a, b)


def random_case(rng: np.random.Generator) -> tuple[np.ndarray, Cell, Cell]:
    """A random grid of 1x1 to 12x12 cells, density 0-50 %, random start and goal."""
    shape = (int(rng.integers(1, 13)), int(rng.integers(1, 13)))
    blocked = rng.random(shape) < rng.uniform(0.0, 0.5)
    start = (int(rng.integers(shape[0])), int(rng.integers(shape[1])))
    goal = (int(rng.integers(shape[0])), int(rng.integers(shape[1])))
    if rng.random() < 0.7:  # most cases with free endpoints, so that paths are searched
        blocked[start] = blocked[goal] = False
    return blocked, start, goal


# ------------------------------------------------------------------ astar vs reference


@pytest.mark.parametrize("seed", range(6))
def test_random_grids_reachability_matches_reference(seed: int) -> None:
    """astar returns None exactly when the reference says the goal is unreachable."""
    rng = np.random.default_rng(seed)
    for _ in range(50):
        blocked, start, goal = random_case(rng)
        path = astar(blocked, start, goal)
        reachable = not blocked[start] and goal in dijkstra(~blocked, start) and not blocked[goal]
        assert (path is not None) == reachable, (blocked, start, goal)


@pytest.mark.parametrize("seed", range(6))
def test_random_grids_path_valid_and_optimal(seed: int) -> None:
    """A returned path runs start -> goal by legal moves and has the reference's least cost."""
    rng = np.random.default_rng(100 + seed)
    n_found = 0
    for _ in range(50):
        blocked, start, goal = random_case(rng)
        path = astar(blocked, start, goal)
        if path is None:
            continue
        n_found += 1
        assert path[0] == start
        assert path[-1] == goal
        assert all(isinstance(c, tuple) and len(c) == 2 for c in path)
        assert not any(blocked[c] for c in path)
        assert_legal_path(~blocked, path)
        assert abs(path_cost(path) - dijkstra(~blocked, start)[goal]) <= 1e-9
    assert n_found >= 20


def test_corner_cutting_between_two_diagonal_blocks_is_unreachable() -> None:
    """Two blocked cells touching diagonally seal the corner: (0,0) cannot reach (1,1)."""
    blocked = np.zeros((3, 3), bool)
    blocked[1, 0] = blocked[0, 1] = True
    assert astar(blocked, (0, 0), (1, 1)) is None
    assert astar(blocked, (1, 1), (0, 0)) is None


@pytest.mark.parametrize("side", [(1, 0), (0, 1)])
def test_single_corner_block_forces_detour(side: Cell) -> None:
    """One blocked side cell forbids the diagonal; the path goes around at cost 2."""
    blocked = np.zeros((2, 2), bool)
    blocked[side] = True
    other = (0, 1) if side == (1, 0) else (1, 0)
    assert astar(blocked, (0, 0), (1, 1)) == [(0, 0), other, (1, 1)]


def test_diagonal_wall_seals_without_corner_cutting() -> None:
    """A diagonal line of blocked cells from edge to edge cannot be crossed diagonally."""
    blocked = np.zeros((6, 6), bool)
    for k in range(5):
        blocked[k, 4 - k] = True  # anti-diagonal from (0,4) to (4,0)
    assert astar(blocked, (0, 0), (5, 5)) is None
    assert (5, 5) not in dijkstra(~blocked, (0, 0))


def test_diagonal_wall_with_gap_is_walked_around() -> None:
    """Opening one end of a diagonal wall gives an optimal detour through the gap."""
    blocked = np.zeros((6, 6), bool)
    for k in range(1, 5):
        blocked[k, 4 - k] = True  # anti-diagonal from (1,3) to (4,0); (0,4) open
    path = astar(blocked, (0, 0), (5, 5))
    assert path is not None
    assert (0, 4) in path
    assert_legal_path(~blocked, path)
    assert abs(path_cost(path) - dijkstra(~blocked, (0, 0))[(5, 5)]) <= 1e-9


def test_walled_in_goal_returns_none() -> None:
    """A goal surrounded by a ring of blocked cells is unreachable."""
    blocked = np.zeros((7, 7), bool)
    blocked[2:5, 2:5] = True
    blocked[3, 3] = False
    assert astar(blocked, (0, 0), (3, 3)) is None


def test_walled_in_start_returns_none() -> None:
    """A start surrounded by a ring of blocked cells reaches nothing but itself."""
    blocked = np.zeros((7, 7), bool)
    blocked[2:5, 2:5] = True
    blocked[3, 3] = False
    assert astar(blocked, (3, 3), (6, 6)) is None
    assert astar(blocked, (3, 3), (3, 3)) == [(3, 3)]


@pytest.mark.parametrize("cell", [(0, 0), (2, 3), (4, 4)])
def test_start_equals_goal_gives_single_cell(cell: Cell) -> None:
    """start == goal on a free cell gives the one-cell path [start]."""
    assert astar(np.zeros((5, 5), bool), cell, cell) == [cell]


@pytest.mark.parametrize(
    ("start", "goal"),
    [((1, 1), (3, 3)), ((3, 3), (1, 1)), ((1, 1), (1, 1))],
)
def test_blocked_endpoint_returns_none(start: Cell, goal: Cell) -> None:
    """A blocked start or goal is unreachable."""
    blocked = np.zeros((5, 5), bool)
    blocked[1, 1] = True
    assert astar(blocked, start, goal) is None


def test_straight_line_on_empty_grid() -> None:
    """On an empty grid the path to a cell in the same row is the straight row."""
    assert astar(np.zeros((6, 3), bool), (0, 1), (5, 1)) == [(k, 1) for k in range(6)]


def test_docstring_example() -> None:
    """The documented example: the diagonal of an empty 3x3 grid."""
    assert astar(np.zeros((3, 3), bool), (0, 0), (2, 2)) == [(0, 0), (1, 1), (2, 2)]


def test_accepts_numpy_integer_cells_and_returns_python_ints() -> None:
    """Cells given as numpy integers work; returned cells are tuples of Python ints."""
    path = astar(np.zeros((4, 4), bool), (np.int64(0), np.int64(0)), np.array([3, 2]))
    assert path is not None
    assert path[0] == (0, 0) and path[-1] == (3, 2)
    assert all(type(v) is int for c in path for v in c)


@pytest.mark.parametrize(
    ("blocked", "start", "goal", "name"),
    [
        (np.zeros((3, 3), np.int64), (0, 0), (1, 1), "blocked"),
        (np.zeros((3, 3), np.uint8), (0, 0), (1, 1), "blocked"),
        (np.zeros((3, 3, 2), bool), (0, 0), (1, 1), "blocked"),
        (np.zeros(9, bool), (0, 0), (1, 1), "blocked"),
        (np.zeros((3, 3), bool), (3, 0), (1, 1), "start"),
        (np.zeros((3, 3), bool), (-1, 0), (1, 1), "start"),
        (np.zeros((3, 3), bool), (0, 0), (1, 3), "goal"),
        (np.zeros((3, 3), bool), (0,), (1, 1), "start"),
        (np.zeros((3, 3), bool), (0, 0, 0), (1, 1), "start"),
        (np.zeros((3, 3), bool), None, (1, 1), "start"),
        (np.zeros((3, 3), bool), (0, 0), "goal", "goal"),
    ],
)
def test_bad_input_raises_value_error_naming_argument(
    blocked: np.ndarray, start: object, goal: object, name: str
) -> None:
    """Non-bool or non-2-D grids and bad cells raise ValueError naming the argument."""
    with pytest.raises(ValueError, match=name):
        astar(blocked, start, goal)  # type: ignore[arg-type]


@pytest.mark.parametrize("start", [(0.5, 0), (1.9, 2.0)])
def test_non_integer_cell_raises_value_error(start: tuple[float, float]) -> None:
    """A cell with non-integer coordinates is not an (i, j) pair of ints."""
    with pytest.raises(ValueError, match="start"):
        astar(np.zeros((3, 3), bool), start, (2, 2))  # type: ignore[arg-type]


def test_same_call_twice_gives_same_path() -> None:
    """astar is deterministic: repeated calls give identical paths."""
    rng = np.random.default_rng(42)
    for _ in range(50):
        blocked, start, goal = random_case(rng)
        assert astar(blocked, start, goal) == astar(blocked.copy(), start, goal)


def test_input_grid_not_modified() -> None:
    """astar leaves the caller's grid unchanged."""
    rng = np.random.default_rng(7)
    blocked = rng.random((10, 10)) < 0.3
    blocked[0, 0] = blocked[9, 9] = False
    copy = blocked.copy()
    astar(blocked, (0, 0), (9, 9))
    assert np.array_equal(blocked, copy)


# ------------------------------------------------------------------ Planner (R4, R4b)

X0, Y0, RES = -2.0, 1.0, 0.5


def coloured(black: np.ndarray, m: int) -> np.ndarray:
    """Colour grid from black cells: gray within Chebyshev distance m of a black cell."""
    near = ndimage.binary_dilation(black, np.ones((2 * m + 1, 2 * m + 1), bool))
    return np.where(black, BLACK, np.where(near, GRAY, WHITE)).astype(np.uint8)


def centre(cell: Cell) -> tuple[float, float]:
    """World coordinates of a cell centre for the test world."""
    return (X0 + (cell[0] + 0.5) * RES, Y0 + (cell[1] + 0.5) * RES)


def make_planner(shape: tuple[int, int], target: tuple[float, float], D: float) -> Planner:
    """A Planner on the test world with the goal at the target's cell."""
    goal = (int((target[0] - X0) // RES), int((target[1] - Y0) // RES))
    return Planner(shape, np.array([X0, Y0, RES, target[0], target[1], D]), goal)


def in_ball(cell: Cell, target: tuple[float, float], D: float) -> bool:
    """Does the centre of cell lie in the closed ball B(target, D)?"""
    cx, cy = centre(cell)
    return (cx - target[0]) ** 2 + (cy - target[1]) ** 2 <= D * D


def reference_plan(
    colour: np.ndarray, start: Cell, planner: Planner, target: tuple[float, float], D: float
) -> tuple[Cell | None, float, float] | None:
    """(escape end or None, escape cost, rest cost) of the R4/R4b plan, or None if no plan."""
    esc_end, esc_cost = None, 0.0
    if colour[start] != WHITE:
        dist = dijkstra(colour <= GRAY, start)
        whites = [(d, c[0] * colour.shape[1] + c[1], c) for c, d in dist.items()]
        whites = [w for w in whites if colour[w[2]] == WHITE]
        if not whites:
            return None
        best = min(w[0] for w in whites)
        esc_cost = best
        esc_end = min((w for w in whites if w[0] <= best + 1e-9), key=lambda w: w[1])[2]
        start = esc_end
    dist = dijkstra(colour == WHITE, start)
    if colour[planner.goal] == WHITE:
        goals = [planner.goal] if planner.goal in dist else []
    else:
        goals = [c for c in dist if colour[c] == WHITE and in_ball(c, target, D)]
    if not goals:
        return None
    return esc_end, esc_cost, min(dist[c] for c in goals)


def random_planner_case(
    rng: np.random.Generator, gray_start: bool
) -> tuple[np.ndarray, Cell, Planner, tuple[float, float], float]:
    """A random coloured grid, a start cell (non-white if gray_start) and a Planner."""
    shape = (int(rng.integers(3, 16)), int(rng.integers(3, 16)))
    black = rng.random(shape) < rng.uniform(0.02, 0.15)
    colour = coloured(black, int(rng.integers(1, 3)))
    candidates = np.argwhere((colour != WHITE) == gray_start)
    if len(candidates) == 0:
        candidates = np.argwhere(np.ones(shape, bool))
    start = tuple(int(v) for v in candidates[rng.integers(len(candidates))])
    target = (
        float(X0 + rng.uniform(0, shape[0]) * RES),
        float(Y0 + rng.uniform(0, shape[1]) * RES),
    )
    D = float(rng.uniform(0.3, 2.5))
    return colour, start, make_planner(shape, target, D), target, D


def check_plan(
    plan: Plan | None,
    ref: tuple[Cell | None, float, float] | None,
    colour: np.ndarray,
    start: Cell,
    planner: Planner,
    target: tuple[float, float],
    D: float,
) -> None:
    """Assert a plan has R4b's escape, R4's optimal rest and the right goal."""
    assert (plan is None) == (ref is None)
    if plan is None or ref is None:
        return
    cells = [(int(a), int(b)) for a, b in plan.cells]
    k = plan.n_escape
    esc_end, esc_cost, rest_cost = ref
    assert cells[0] == start
    if colour[start] == WHITE:
        assert k == 0
    else:
        assert k >= 1
        assert all(colour[c] == GRAY for c in cells[1:k])
        assert cells[k] == esc_end
        assert_legal_path(colour <= GRAY, cells[: k + 1])
        assert abs(path_cost(cells[: k + 1]) - esc_cost) <= 1e-9
    assert colour[cells[k]] == WHITE
    assert_legal_path(colour == WHITE, cells[k:])
    assert abs(path_cost(cells[k:]) - rest_cost) <= 1e-9
    if colour[planner.goal] == WHITE:
        assert cells[-1] == planner.goal
    else:
        assert colour[cells[-1]] == WHITE
        assert in_ball(cells[-1], target, D)


@pytest.mark.parametrize("seed", range(4))
def test_planner_escape_from_non_white_start(seed: int) -> None:
    """From a gray or black start the plan escapes to the nearest white cell (R4b), then A*."""
    rng = np.random.default_rng(200 + seed)
    n_plans = 0
    for _ in range(40):
        colour, start, planner, target, D = random_planner_case(rng, gray_start=True)
        ref = reference_plan(colour, start, planner, target, D)
        plan = planner.plan(colour, start)
        check_plan(plan, ref, colour, start, planner, target, D)
        n_plans += plan is not None and plan.n_escape > 0
    assert n_plans >= 10


@pytest.mark.parametrize("seed", range(4))
def test_planner_from_white_start(seed: int) -> None:
    """From a white start there is no escape and the plan is R4-optimal to the goal."""
    rng = np.random.default_rng(300 + seed)
    n_plans = 0
    for _ in range(40):
        colour, start, planner, target, D = random_planner_case(rng, gray_start=False)
        ref = reference_plan(colour, start, planner, target, D)
        plan = planner.plan(colour, start)
        check_plan(plan, ref, colour, start, planner, target, D)
        n_plans += plan is not None
    assert n_plans >= 10


def test_planner_escape_hand_case() -> None:
    """A gray start two cells inside a margin escapes straight out, n_escape = 2."""
    black = np.zeros((9, 9), bool)
    black[4, 4] = True
    colour = coloured(black, 2)  # gray: rows/cols 2..6 except the centre
    planner = make_planner((9, 9), centre((8, 4)), 0.1)
    plan = planner.plan(colour, (3, 4))
    assert plan is not None
    cells = [tuple(c) for c in plan.cells.tolist()]
    assert plan.n_escape == 2
    assert cells[:3] == [(3, 4), (2, 4), (1, 4)]
    assert colour[1, 4] == WHITE
    assert cells[-1] == (8, 4)


def test_planner_escape_ties_go_to_lower_cell_index() -> None:
    """Equally near white cells: the escape goes to the one of least linear index (R4b)."""
    black = np.zeros((7, 7), bool)
    black[3, 3] = True
    colour = coloured(black, 1)
    planner = make_planner((7, 7), centre((0, 0)), 0.1)
    plan = planner.plan(colour, (3, 3))  # own cell black; (1,3), (3,1), (3,5), (5,3) at cost 2
    assert plan is not None
    assert plan.n_escape == 2
    assert [tuple(c) for c in plan.cells[:3].tolist()] == [(3, 3), (2, 3), (1, 3)]


def test_planner_goal_ball_when_target_cell_not_white() -> None:
    """A non-white target cell makes any white cell with centre in B(p_g, D) a goal."""
    black = np.zeros((12, 12), bool)
    black[8:11, 8:11] = True
    colour = coloured(black, 1)
    target = centre((9, 9))
    D = 3.0 * RES
    planner = make_planner((12, 12), target, D)
    assert colour[planner.goal] == BLACK
    plan = planner.plan(colour, (0, 0))
    assert plan is not None
    end = tuple(int(v) for v in plan.cells[-1])
    assert colour[end] == WHITE
    assert in_ball(end, target, D)
    ref = reference_plan(colour, (0, 0), planner, target, D)
    assert ref is not None
    assert abs(path_cost(plan.cells) - ref[2]) <= 1e-9
    assert all(not in_ball(tuple(c), target, D) for c in plan.cells[:-1].tolist())


def test_planner_goal_ball_unreachable_returns_none() -> None:
    """With the target cell not white and no white cell in the ball, there is no plan."""
    black = np.zeros((12, 12), bool)
    black[6:11, 6:11] = True
    colour = coloured(black, 1)
    target = centre((8, 8))
    planner = make_planner((12, 12), target, 1.5 * RES)
    assert planner.plan(colour, (0, 0)) is None


def test_planner_black_pocket_without_white_returns_none() -> None:
    """A start sealed off from every white cell by black cells has no plan."""
    black = np.zeros((9, 9), bool)
    black[2:7, 2:7] = True
    black[3:6, 3:6] = False
    colour = coloured(black, 0)
    colour[3:6, 3:6] = GRAY
    planner = make_planner((9, 9), centre((0, 0)), 0.1)
    assert planner.plan(colour, (4, 4)) is None


def test_planner_waypoints_follow_r5_with_escape_free() -> None:
    """Plan.waypoints are the R5 waypoints of the cells with the escape prefix free."""
    rng = np.random.default_rng(400)
    n_checked = 0
    for _ in range(40):
        colour, start, planner, _, _ = random_planner_case(rng, gray_start=bool(rng.random() < 0.5))
        plan = planner.plan(colour, start)
        if plan is None:
            continue
        cells = [tuple(c) for c in plan.cells.tolist()]
        expected = waypoints(cells, colour != WHITE, free=plan.n_escape)
        assert [tuple(c) for c in plan.waypoints.tolist()] == expected
        n_checked += 1
    assert n_checked >= 10


def test_planner_reuse_matches_fresh_planner() -> None:
    """A Planner reused across many queries gives what a fresh Planner gives."""
    rng = np.random.default_rng(500)
    colour = coloured(rng.random((14, 14)) < 0.08, 1)
    target = centre((13, 13))
    shared = make_planner((14, 14), target, 1.0)
    starts = [tuple(int(v) for v in rng.integers(0, 14, 2)) for _ in range(30)]
    first = [shared.plan(colour, s) for s in starts]
    second = [shared.plan(colour, s) for s in reversed(starts)][::-1]
    for s, a, b in zip(starts, first, second, strict=True):
        c = make_planner((14, 14), target, 1.0).plan(colour, s)
        for p in (b, c):
            assert (a is None) == (p is None)
            if a is not None and p is not None:
                assert np.array_equal(a.cells, p.cells)
                assert a.n_escape == p.n_escape
                assert np.array_equal(a.waypoints, p.waypoints)


@pytest.mark.parametrize("seed", range(3))
def test_paths_equal_reference_cell_for_cell(seed: int) -> None:
    """The compiled search returns the reference engine's exact path, ties included.

    On 60 x 60 grids of random rectangles many open cells are reached again by a shorter
    way (their heap entry is lowered in place), and many cells tie on (f, h).
    """
    from ctrsim.oracle.planner import _search

    rng = np.random.default_rng(40 + seed)
    for _ in range(8):
        blocked = np.zeros((60, 60), bool)
        for _ in range(25):
            i, j = rng.integers(0, 58, 2)
            w, h = rng.integers(1, 10, 2)
            blocked[i : i + w, j : j + h] = True
        cells = np.argwhere(~blocked)
        start, goal = (tuple(int(v) for v in cells[k]) for k in rng.integers(len(cells), size=2))
        expected = _search(blocked.view(np.uint8), WHITE, start, goal=goal)
        assert astar(blocked, start, goal) == expected


def random_colours(rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    """A colour grid: gray and black rectangles on white, or scattered gray and black
    cells (about 12 % black), where many open cells are reached again by a shorter way."""
    if rng.random() < 0.5:
        choice = np.array([WHITE, GRAY, BLACK], np.uint8)
        return rng.choice(choice, size=shape, p=[0.68, 0.2, 0.12])
    colour = np.full(shape, WHITE, np.uint8)
    for _ in range(int(rng.integers(1, 2 * max(shape)))):
        i, j = int(rng.integers(shape[0])), int(rng.integers(shape[1]))
        w, h = (
            int(rng.integers(1, max(2, shape[0] // 3))),
            int(rng.integers(1, max(2, shape[1] // 3))),
        )
        colour[i : i + w, j : j + h] = GRAY if rng.random() < 0.5 else BLACK
    return colour


@pytest.mark.parametrize("seed", range(4))
def test_every_mode_and_the_planner_equal_the_reference(seed: int) -> None:
    """All three goal modes, through white or gray cells, and whole plans (escape, ball,
    waypoints) equal the reference engine's, cell for cell: the order of expansion, in
    which the stash, the heap's first entry and keys lowered in place all take part, is
    the reference's (f, h, index) order exactly."""
    from ctrsim.oracle.planner import ReferencePlanner, _search
    from ctrsim.planning.astar import GOAL_BALL, GOAL_CELL, GOAL_WHITE, Workspace, run_search

    def same(a: np.ndarray | list | None, b: list | None) -> bool:
        return (a is None and b is None) or (
            a is not None and b is not None and [tuple(map(int, c)) for c in a] == b
        )

    rng = np.random.default_rng(500 + seed)
    for _ in range(40):
        shape = (int(rng.integers(2, 40)), int(rng.integers(2, 40)))
        colour = random_colours(rng, shape)
        ws = Workspace(shape)
        for _ in range(4):
            start = (int(rng.integers(shape[0])), int(rng.integers(shape[1])))
            goal = (int(rng.integers(shape[0])), int(rng.integers(shape[1])))
            world = np.array([-1.0, 2.0, 0.5, rng.uniform(-1, shape[0] / 2 - 1),
                              rng.uniform(2, shape[1] / 2 + 2), rng.uniform(0.2, 4.0)])  # fmt: skip
            for max_pass in (WHITE, GRAY):
                for mode, kwargs in ((GOAL_CELL, {"goal": goal}), (GOAL_BALL, {"ball": world}),
                                     (GOAL_WHITE, {})):  # fmt: skip
                    ours = run_search(ws, colour, start, mode, goal, world, max_pass)
                    assert same(ours, _search(colour, max_pass, start, **kwargs))
            plan = Planner(shape, world, goal).plan(colour, start)
            ref = ReferencePlanner(shape, world, goal).plan(colour, start)
            assert (plan is None) == (ref is None)
            if plan is not None and ref is not None:
                assert np.array_equal(plan.cells, ref.cells)
                assert plan.n_escape == ref.n_escape
                assert np.array_equal(plan.waypoints, ref.waypoints)
                assert np.array_equal(plan.targets, ref.targets)
