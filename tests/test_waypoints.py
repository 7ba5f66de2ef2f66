"""Waypoint pruning, Algorithm 1 as repaired by SPEC R5."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from ctrsim.planning import astar, waypoints

Cell = tuple[int, int]


def exact_cells(start: Cell, end: Cell) -> set[Cell]:
    """Cells whose closed square meets the closed segment between the two centres.

    Exact separating-axis test in doubled integer coordinates (independent of ctrsim).
    """
    px, py = 2 * start[0] + 1, 2 * start[1] + 1
    dx, dy = 2 * (end[0] - start[0]), 2 * (end[1] - start[1])
    out = set()
    for i in range(min(start[0], end[0]), max(start[0], end[0]) + 1):
        for j in range(min(start[1], end[1]), max(start[1], end[1]) + 1):
            sides = [dx * (2 * j + b - py) - dy * (2 * i + a - px) for a in (0, 2) for b in (0, 2)]
            if not (all(s > 0 for s in sides) or all(s < 0 for s in sides)):
                out.add((i, j))
    return out


def unobstructed(blocked: np.ndarray, a: Cell, b: Cell, free: set[Cell]) -> bool:
    """SPEC R5: every supercover cell is unblocked or one of the free (escape) cells."""
    return all(not blocked[c] or c in free for c in exact_cells(a, b))


def reference_indices(path: list[Cell], blocked: np.ndarray, free: int) -> list[int]:
    """The R5 loop verbatim (consecutive path cells always count as unobstructed)."""
    free_cells = set(path[:free])
    w = [0]
    i = 1
    while i < len(path):
        if i == w[-1] + 1 or unobstructed(blocked, path[w[-1]], path[i], free_cells):
            i += 1
        else:
            w.append(i - 1)
    if w[-1] != len(path) - 1:
        w.append(len(path) - 1)
    return w


def random_path(rng: np.random.Generator) -> tuple[np.ndarray, list[Cell]]:
    """A random grid (up to 14x14, density up to 35 %) and an A* path of at least one cell."""
    while True:
        shape = (int(rng.integers(1, 15)), int(rng.integers(1, 15)))
        blocked = rng.random(shape) < rng.uniform(0.0, 0.35)
        s = (int(rng.integers(shape[0])), int(rng.integers(shape[1])))
        g = (int(rng.integers(shape[0])), int(rng.integers(shape[1])))
        blocked[s] = blocked[g] = False
        path = astar(blocked, s, g)
        if path is not None:
            return blocked, path


def with_escape_prefix(
    rng: np.random.Generator, blocked: np.ndarray, path: list[Cell]
) -> tuple[np.ndarray, int]:
    """Choose a free prefix length and block some of its cells (as an R4b escape would be)."""
    free = int(rng.integers(0, len(path) + 1))
    out = blocked.copy()
    for c in path[:free]:
        if rng.random() < 0.6:
            out[c] = True
    return out, free


def indices_of(path: list[Cell], wps: list[Cell]) -> list[int]:
    """Positions in path of the waypoints, matched in order (fails if not a subsequence)."""
    idx, k = [], 0
    for w in wps:
        while k < len(path) and path[k] != w:
            k += 1
        assert k < len(path), f"waypoint {w} is not in path order"
        idx.append(k)
        k += 1
    return idx


@pytest.mark.parametrize("seed", range(4))
def test_matches_reference_algorithm(seed: int) -> None:
    """On random grids and A* paths the waypoints are exactly those of the R5 loop."""
    rng = np.random.default_rng(seed)
    n_inner = 0
    for _ in range(60):
        blocked, path = random_path(rng)
        if rng.random() < 0.5:
            blocked, free = with_escape_prefix(rng, blocked, path)
        else:
            free = 0
        got = waypoints(path, blocked, free)
        expected = [path[k] for k in reference_indices(path, blocked, free)]
        assert got == expected, (path, free)
        n_inner += len(got) > 2
    assert n_inner >= 5


def random_walk(rng: np.random.Generator) -> tuple[np.ndarray, list[Cell]]:
    """A random grid and a random 8-connected walk on it with long runs of one move,
    crossing blocked cells and cutting blocked corners (not an A* path)."""
    shape = (int(rng.integers(4, 16)), int(rng.integers(4, 16)))
    blocked = rng.random(shape) < rng.uniform(0.0, 0.3)
    path = [(int(rng.integers(shape[0])), int(rng.integers(shape[1])))]
    move = (1, 1)
    for _ in range(int(rng.integers(1, 40))):
        if rng.random() < 0.3:
            move = (int(rng.integers(-1, 2)), int(rng.integers(-1, 2)))
        nxt = (path[-1][0] + move[0], path[-1][1] + move[1])
        if move != (0, 0) and 0 <= nxt[0] < shape[0] and 0 <= nxt[1] < shape[1]:
            path.append(nxt)
    return blocked, path


@pytest.mark.parametrize("seed", range(4))
def test_matches_reference_on_any_walk(seed: int) -> None:
    """Any neighbour path (runs of one move, blocked cells on it, cut corners) gives the
    waypoints of the R5 loop: the shortcut along repeated moves checks what it skips."""
    rng = np.random.default_rng(100 + seed)
    n_long = 0
    for _ in range(150):
        blocked, path = random_walk(rng)
        free = int(rng.integers(0, len(path) + 1)) if rng.random() < 0.3 else 0
        got = waypoints(path, blocked, free)
        expected = [path[k] for k in reference_indices(path, blocked, free)]
        assert got == expected, (path, free, blocked.astype(int).tolist())
        n_long += len(path) > 10
    assert n_long > 50


@pytest.mark.parametrize("seed", range(4, 8))
def test_first_and_last_kept_and_subsequence(seed: int) -> None:
    """W_1 = S_1, W_M = S_N and the waypoints are a subsequence of the path in order."""
    rng = np.random.default_rng(seed)
    for _ in range(60):
        blocked, path = random_path(rng)
        blocked, free = with_escape_prefix(rng, blocked, path)
        wps = waypoints(path, blocked, free)
        assert wps[0] == path[0]
        assert wps[-1] == path[-1]
        idx = indices_of(path, wps)
        assert idx == sorted(set(idx))


@pytest.mark.parametrize("seed", range(8, 12))
def test_segments_between_waypoints_unobstructed(seed: int) -> None:
    """Every segment W_j -> W_j+1 passes only unblocked cells or free prefix cells."""
    rng = np.random.default_rng(seed)
    for _ in range(60):
        blocked, path = random_path(rng)
        blocked, free = with_escape_prefix(rng, blocked, path)
        wps = waypoints(path, blocked, free)
        for a, b in itertools.pairwise(wps):
            assert unobstructed(blocked, a, b, set(path[:free])), (path, free, a, b)


@pytest.mark.parametrize("seed", range(12, 16))
def test_each_inner_waypoint_is_forced(seed: int) -> None:
    """An inner waypoint S_i-1 is added only because the segment W_j -> S_i is obstructed."""
    rng = np.random.default_rng(seed)
    for _ in range(60):
        blocked, path = random_path(rng)
        blocked, free = with_escape_prefix(rng, blocked, path)
        wps = waypoints(path, blocked, free)
        idx = indices_of(path, wps)
        for m in range(1, len(idx) - 1):
            prev, k = idx[m - 1], idx[m]
            assert not unobstructed(blocked, path[prev], path[k + 1], set(path[:free]))


@pytest.mark.parametrize("seed", range(3))
def test_empty_grid_gives_start_and_goal(seed: int) -> None:
    """With no obstacles every A* path prunes to [start, goal]."""
    rng = np.random.default_rng(50 + seed)
    for _ in range(30):
        shape = (int(rng.integers(2, 15)), int(rng.integers(2, 15)))
        blocked = np.zeros(shape, bool)
        s = (int(rng.integers(shape[0])), int(rng.integers(shape[1])))
        g = (int(rng.integers(shape[0])), int(rng.integers(shape[1])))
        path = astar(blocked, s, g)
        assert path is not None
        assert waypoints(path, blocked) == ([s] if s == g else [s, g])


def test_straight_path_gives_endpoints() -> None:
    """A straight row path on an empty grid keeps only its two ends."""
    path = [(k, 2) for k in range(8)]
    assert waypoints(path, np.zeros((8, 5), bool)) == [(0, 2), (7, 2)]


def test_single_cell_path() -> None:
    """A one-cell path gives that cell (first and last coincide)."""
    assert waypoints([(1, 1)], np.zeros((3, 3), bool)) == [(1, 1)]


@pytest.mark.parametrize("path", [[(0, 0), (1, 0)], [(0, 0), (1, 1)], [(2, 2), (1, 1)]])
def test_two_cell_path(path: list[Cell]) -> None:
    """A two-cell path keeps both cells."""
    assert waypoints(path, np.zeros((3, 3), bool)) == path


def test_two_cell_path_between_blocked_corner_cells() -> None:
    """Consecutive path cells count as unobstructed (R5), even on a blocked corner."""
    blocked = np.zeros((3, 3), bool)
    blocked[1, 0] = True
    assert waypoints([(0, 0), (1, 1)], blocked) == [(0, 0), (1, 1)]


def test_l_shaped_wall_forces_inner_waypoint() -> None:
    """Around the corner of an L-shaped wall the path needs a waypoint at the bend."""
    blocked = np.zeros((8, 8), bool)
    blocked[2, 0:6] = True  # vertical arm of the L (along j)
    blocked[2:6, 5] = True  # horizontal arm of the L (along i)
    start, goal = (0, 0), (4, 0)
    path = astar(blocked, start, goal)
    assert path is not None
    wps = waypoints(path, blocked)
    assert wps[0] == start and wps[-1] == goal
    assert len(wps) >= 3
    assert not unobstructed(blocked, start, goal, set())
    for a, b in itertools.pairwise(wps):
        assert unobstructed(blocked, a, b, set())


def test_l_shaped_path_hand_case() -> None:
    """A path turning round a single blocked corner keeps exactly the bend cell."""
    blocked = np.zeros((3, 3), bool)
    blocked[1, 1] = True
    path = [(0, 0), (0, 1), (0, 2), (1, 2), (2, 2)]
    assert waypoints(path, blocked) == [(0, 0), (0, 2), (2, 2)]


def test_free_prefix_counts_as_white() -> None:
    """Blocked cells among the first `free` path cells do not obstruct a segment."""
    blocked = np.zeros((5, 1), bool)
    blocked[1, 0] = True
    path = [(k, 0) for k in range(5)]
    assert waypoints(path, blocked, free=0) == [(0, 0), (1, 0), (2, 0), (4, 0)]
    assert waypoints(path, blocked, free=1) == [(0, 0), (1, 0), (2, 0), (4, 0)]
    assert waypoints(path, blocked, free=2) == [(0, 0), (4, 0)]


def test_docstring_example() -> None:
    """The documented example prunes the diagonal to its ends."""
    assert waypoints([(0, 0), (1, 1), (2, 2)], np.zeros((3, 3), bool)) == [(0, 0), (2, 2)]


def test_input_not_modified() -> None:
    """waypoints leaves the caller's path and grid unchanged."""
    blocked = np.zeros((4, 4), bool)
    blocked[1, 1] = True
    path = [(0, 0), (0, 1), (0, 2), (1, 2), (2, 2)]
    before_path, before_grid = list(path), blocked.copy()
    waypoints(path, blocked, free=1)
    assert path == before_path
    assert np.array_equal(blocked, before_grid)


@pytest.mark.parametrize(
    ("path", "blocked", "free", "match"),
    [
        ([], np.zeros((3, 3), bool), 0, "path"),
        ([(0, 0), (1, 1)], np.zeros((3, 3), bool), -1, "free"),
        ([(0, 0), (1, 1)], np.zeros((3, 3), bool), 3, "free"),
        ([(0, 0), (3, 0)], np.zeros((3, 3), bool), 0, "outside"),
        ([(0, -1), (0, 0)], np.zeros((3, 3), bool), 0, "outside"),
        ([(0, 0), (1, 1)], np.zeros((3, 3), np.int64), 0, "blocked"),
        ([(0, 0), (1, 1)], np.zeros((3, 3, 1), bool), 0, "blocked"),
    ],
)
def test_bad_input_raises_value_error(
    path: list[Cell], blocked: np.ndarray, free: int, match: str
) -> None:
    """Empty paths, a free count out of range, outside cells and bad grids raise ValueError."""
    with pytest.raises(ValueError, match=match):
        waypoints(path, blocked, free)


def test_cells_not_pairs_raise_value_error() -> None:
    """Cells with three coordinates are not (i, j) cells and must be rejected."""
    with pytest.raises(ValueError):
        waypoints([(0, 0, 0), (1, 1, 1)], np.zeros((3, 3), bool))  # type: ignore[list-item]


def test_non_integer_free_raises_value_error() -> None:
    """The escape prefix length free must be an integer."""
    with pytest.raises(ValueError, match="free"):
        waypoints([(0, 0), (1, 1), (2, 2)], np.zeros((3, 3), bool), free=1.5)  # type: ignore[arg-type]
