"""The hybrid A* of SPEC R25 (ctrsim.planning.hybrid) and the following of its arcs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ctrsim.control.transit import arc_projection, follow_kernel
from ctrsim.geometry import BLACK, GRAY, WHITE
from ctrsim.planning.hybrid import (
    C_D,
    C_GX,
    C_GY,
    C_KMAX,
    C_RES,
    C_STEP,
    OCTILE_RATIO,
    SQRT2,
    STRAIGHT_COST,
    HybridWorkspace,
    arc_point,
    arcs_clear,
    cost_to_go,
)

R_PLAN = 4.0


def _world(seed: int, n: int = 60, boxes: int = 12) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A random map of n x n cells of 1 m, its search scalars and a start pose in a
    white cell."""
    rng = np.random.default_rng(seed)
    colour = np.zeros((n, n), np.uint8)
    for _ in range(boxes):
        i, j = rng.integers(0, n - 8, 2)
        w, h = rng.integers(2, 8, 2)
        colour[i : i + w, j : j + h] = BLACK
        colour[max(i - 1, 0) : i + w + 1, max(j - 1, 0) : j + h + 1] = np.maximum(
            colour[max(i - 1, 0) : i + w + 1, max(j - 1, 0) : j + h + 1], GRAY
        )
    sx, sy, gx, gy = rng.uniform(4, n - 4, 4)
    for x, y in ((sx, sy), (gx, gy)):
        colour[int(x) - 3 : int(x) + 4, int(y) - 3 : int(y) + 4] = WHITE
    conf = np.array([0.0, 0.0, 1.0, gx, gy, 3.0, 1.5 * SQRT2, 1.0 / R_PLAN, 72, 3])
    return colour, conf, np.array([sx, sy, rng.uniform(-math.pi, math.pi)])


def _samples(row: np.ndarray, res: float) -> list[tuple[float, float]]:
    """The points the validity rule samples along one row's arc (a quarter cell apart)."""
    x, y, psi, k, s = row
    m = max(1, math.ceil(s / (0.25 * res)))
    return [arc_point(x, y, psi, k, s * q / m)[:2] for q in range(1, m + 1)]


@pytest.mark.parametrize("seed", range(8))
def test_a_plan_is_flyable_arcs_through_free_cells_into_the_ball(seed: int) -> None:
    colour, conf, start = _world(seed)
    path = HybridWorkspace(colour.shape, 72).search(colour, conf, start)
    if path is None:
        pytest.skip("no path on this draw")
    assert np.array_equal(path[0, :3], start)
    for r in range(len(path) - 1):  # each row's arc ends at the next row's pose
        assert abs(path[r, 3]) <= conf[C_KMAX] * (1 + 1e-12)
        assert 0 < path[r, 4] <= conf[C_STEP] + 1e-12
        end = arc_point(*path[r, :3], path[r, 3], path[r, 4])
        assert np.allclose(end, path[r + 1, :3], atol=1e-9)
        for x, y in _samples(path[r], conf[C_RES]):
            assert colour[int(x), int(y)] == WHITE
    assert math.hypot(path[-1, 0] - conf[C_GX], path[-1, 1] - conf[C_GY]) <= conf[C_D]
    lower = math.hypot(start[0] - conf[C_GX], start[1] - conf[C_GY]) - conf[C_D]
    assert path[:, 4].sum() >= lower - 1e-9


def test_the_search_is_deterministic_and_independent_of_its_work_room() -> None:
    colour, conf, start = _world(3)
    ws = HybridWorkspace(colour.shape, 72)
    first = ws.search(colour, conf, start)
    other = _world(5)
    ws.search(other[0], other[1], other[2])  # work arrays left dirty by another search
    again = ws.search(colour, conf, start)
    small = HybridWorkspace(colour.shape, 72)
    small._room(4, 2, 72, 4)  # forces the search to grow its room several times
    grown = small.search(colour, conf, start)
    assert first is not None
    assert np.array_equal(first, again)
    assert np.array_equal(first, grown)


def test_an_enclosed_start_has_no_path() -> None:
    colour, conf, start = _world(1)
    i, j = int(start[0]), int(start[1])
    colour[i - 3 : i + 4, j - 3 : j + 4] = BLACK
    colour[i - 2 : i + 3, j - 2 : j + 3] = WHITE
    assert HybridWorkspace(colour.shape, 72).search(colour, conf, start) is None


def test_a_start_in_a_gray_cell_escapes_through_gray_then_stays_white() -> None:
    colour, conf, start = _world(2)
    i, j = int(start[0]), int(start[1])
    colour[i - 1 : i + 2, j - 1 : j + 2] = GRAY
    path = HybridWorkspace(colour.shape, 72).search(colour, conf, start)
    assert path is not None
    seen = [colour[int(x), int(y)] for row in path[:-1] for x, y in _samples(row, 1.0)]
    first_white = seen.index(WHITE)
    assert all(c == GRAY for c in seen[:first_white])
    assert all(c == WHITE for c in seen[first_white:])


@pytest.mark.parametrize("seed", range(6))
def test_the_heuristic_is_a_lower_bound_of_the_plan_length(seed: int) -> None:
    colour, conf, start = _world(seed)
    path = HybridWorkspace(colour.shape, 72).search(colour, conf, start)
    if path is None:
        pytest.skip("no path on this draw")
    dist = np.zeros(colour.size, np.int64)
    cost_to_go(colour, conf, dist, np.zeros((colour.size, 2), np.int64))
    for r in range(len(path)):  # from every pose of the plan, the rest of it
        i, j = int(path[r, 0]), int(path[r, 1])
        bound = (dist[i * colour.shape[1] + j] / STRAIGHT_COST - SQRT2) / OCTILE_RATIO
        assert bound <= path[r:, 4].sum() + 1e-9


def test_arcs_clear_sees_a_cell_blocked_on_the_remaining_arcs_only() -> None:
    colour, conf, start = _world(4)
    path = HybridWorkspace(colour.shape, 72).search(colour, conf, start)
    assert path is not None
    xy, arcs, m = path[:, :2].copy(), path[:, 2:].copy(), len(path)
    i, j = int(start[0]), int(start[1])
    assert arcs_clear(colour, 0.0, 0.0, 1.0, i, j, xy, arcs, 0, m, 0.0)
    x, y = _samples(path[m // 2], 1.0)[0]
    colour[int(x), int(y)] = BLACK
    assert not arcs_clear(colour, 0.0, 0.0, 1.0, i, j, xy, arcs, 0, m, 0.0)
    assert arcs_clear(colour, 0.0, 0.0, 1.0, i, j, xy, arcs, m // 2 + 2, m, 0.0)


@pytest.mark.parametrize("k", [0.0, 0.25, -0.25])
def test_arc_projection_gives_arc_length_cross_track_error_and_course(k: float) -> None:
    x, y, psi = 1.0, 2.0, 0.7
    for s in (0.3, 1.0, 2.0):
        px, py, course = arc_point(x, y, psi, k, s)
        left = (-math.sin(course), math.cos(course))
        for offset in (0.0, 0.5, -0.5):
            sigma, e, c = arc_projection(px + offset * left[0], py + offset * left[1], x, y,
                                         psi, k, 3.0)  # fmt: skip
            assert sigma == pytest.approx(s, abs=1e-9)
            assert e == pytest.approx(offset, abs=1e-9)
            assert c == pytest.approx(course, abs=1e-9)


def test_follow_moves_on_by_arc_length_and_steers_back_to_the_path() -> None:
    xy = np.array([[0.0, 0.0], [2.0, 0.0], [4.0, 0.0]])
    arcs = np.array([[0.0, 0.0, 2.0], [0.0, 0.25, 2.0], [0.0, 0.0, 0.0]])
    leg, course, feed = follow_kernel(0.5, 0.0, xy, arcs, 3, 0, 1.0, 0.0, 0.0, 0.5)
    assert (leg, course, feed) == (0, 0.0, 0.0)
    leg, course, feed = follow_kernel(2.5, 0.0, xy, arcs, 3, 0, 1.0, 0.0, 0.0, 0.5)
    assert leg == 1 and feed == pytest.approx(0.25)  # k v_g on the turning arc
    _, left_of_it, _ = follow_kernel(0.5, 1.0, xy, arcs, 3, 0, 1.0, 0.0, 0.0, 0.5)
    assert left_of_it == pytest.approx(-math.atan(0.5))  # back towards the path
    _, _, tail = follow_kernel(0.5, 0.0, xy, arcs, 3, 0, 1.0, 0.6, 0.0, 0.5)
    assert tail == 0.0
    leg, course, _ = follow_kernel(9.0, 9.0, xy, arcs, 3, 2, 1.0, 0.0, 0.0, 0.5)
    assert leg == 2 and course != course  # past the last arc: no course


def test_the_figures_arc_points_are_the_planners_arcs() -> None:
    """results.plans.arc_points (numpy, for the figures and the cross-track metric, in a
    module without numba) against arc_point, the planner's own arc: the oracle."""
    from ctrsim.results.plans import arc_points

    colour, conf, start = _world(6)
    path = HybridWorkspace(colour.shape, 72).search(colour, conf, start)
    assert path is not None
    points = arc_points(path, 0.1)
    at = 1
    for row in path[:-1]:
        m = max(1, math.ceil(row[4] / 0.1))
        for q in range(1, m + 1):
            want = arc_point(*row[:3], row[3], row[4] * q / m)[:2]
            assert np.allclose(points[at], want, rtol=0, atol=1e-9)
            at += 1
    assert at == len(points)


def test_arcs_near_the_worlds_origin_are_checked_too() -> None:
    """No goal ball in the on-conflict check: a blocked cell within 1 m of (0, 0) is
    seen (it once counted as inside a ball of radius 1 about the origin)."""
    colour = np.zeros((20, 20), np.uint8)
    xy = np.array([[0.2, 0.5], [5.2, 0.5]])
    arcs = np.array([[0.0, 0.0, 5.0], [0.0, 0.0, 0.0]])
    assert arcs_clear(colour, 0.0, 0.0, 1.0, 0, 0, xy, arcs, 0, 2, 0.0)
    colour[0, 0] = BLACK  # the agent's own cell, passed through while escaping
    colour[1, 0] = BLACK
    assert not arcs_clear(colour, 0.0, 0.0, 1.0, 0, 0, xy, arcs, 0, 2, 0.0)
    assert arcs_clear(colour, 0.0, 0.0, 1.0, 0, 0, xy, arcs, 0, 2, 2.0)  # already past it


def test_a_start_in_a_black_cell_escapes_as_the_grid_plan_does() -> None:
    """R4b opens the start cell whatever its colour: a fixed-wing that cut into an
    obstacle, or shares a cell with an agent it senses, still gets a plan."""
    colour, conf, start = _world(2)
    i, j = int(start[0]), int(start[1])
    colour[i - 1 : i + 2, j - 1 : j + 2] = GRAY
    colour[i, j] = BLACK
    path = HybridWorkspace(colour.shape, 72).search(colour, conf, start)
    assert path is not None
    seen = [colour[int(x), int(y)] for row in path[:-1] for x, y in _samples(row, 1.0)]
    left = next(k for k, c in enumerate(seen) if c != BLACK)
    assert all(c != BLACK for c in seen[left:])
