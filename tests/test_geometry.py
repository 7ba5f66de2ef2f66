"""Supercover traversal and segment clearance (SPEC R5), checked against exact arithmetic."""

from __future__ import annotations

import itertools
from fractions import Fraction

import numpy as np
import pytest

from ctrsim.geometry import (
    BLACK,
    GRAY,
    WHITE,
    cell_centre,
    cell_of,
    segment_clear,
    supercover_cells,
)

Cell = tuple[int, int]
HALF = Fraction(1, 2)


def _clip(p0: Fraction, d: Fraction, lo: int, hi: int) -> tuple[Fraction, Fraction] | None:
    """Parameter interval of t in R where p0 + t d lies in [lo, hi] (None if empty)."""
    if d == 0:
        return (Fraction(-(10**9)), Fraction(10**9)) if lo <= p0 <= hi else None
    a, b = (lo - p0) / d, (hi - p0) / d
    return (min(a, b), max(a, b))


def entry_parameter(start: Cell, end: Cell, cell: Cell) -> Fraction | None:
    """Smallest t in [0, 1] at which the closed centre segment meets the closed cell square.

    Liang-Barsky clipping in exact rationals; None when the segment misses the square.
    """
    px, py = start[0] + HALF, start[1] + HALF
    dx, dy = Fraction(end[0] - start[0]), Fraction(end[1] - start[1])
    tx = _clip(px, dx, cell[0], cell[0] + 1)
    ty = _clip(py, dy, cell[1], cell[1] + 1)
    if tx is None or ty is None:
        return None
    lo = max(Fraction(0), tx[0], ty[0])
    hi = min(Fraction(1), tx[1], ty[1])
    return lo if lo <= hi else None


def brute_cells(start: Cell, end: Cell) -> set[Cell]:
    """Every cell whose closed square meets the closed segment (exact integer arithmetic).

    Separating-axis test in doubled coordinates: a closed square and a closed segment are
    disjoint iff their bounding boxes are, or all four square corners lie strictly on one
    side of the segment's line.
    """
    (i0, j0), (i1, j1) = start, end
    ii, jj = np.meshgrid(
        np.arange(min(i0, i1) - 1, max(i0, i1) + 2),
        np.arange(min(j0, j1) - 1, max(j0, j1) + 2),
        indexing="ij",
    )
    px, py, dx, dy = 2 * i0 + 1, 2 * j0 + 1, 2 * (i1 - i0), 2 * (j1 - j0)
    boxes = (
        (2 * ii <= max(px, px + dx))
        & (2 * ii + 2 >= min(px, px + dx))
        & (2 * jj <= max(py, py + dy))
        & (2 * jj + 2 >= min(py, py + dy))
    )
    sides = [dx * (2 * jj + b - py) - dy * (2 * ii + a - px) for a in (0, 2) for b in (0, 2)]
    positive = np.all([s > 0 for s in sides], axis=0)
    negative = np.all([s < 0 for s in sides], axis=0)
    hit = boxes & ~positive & ~negative
    return {(int(a), int(b)) for a, b in zip(ii[hit], jj[hit], strict=True)}


def brute_cells_lb(start: Cell, end: Cell) -> set[Cell]:
    """The same set by Liang-Barsky clipping in exact rationals (slow; small windows only)."""
    return {
        (i, j)
        for i in range(min(start[0], end[0]) - 1, max(start[0], end[0]) + 2)
        for j in range(min(start[1], end[1]) - 1, max(start[1], end[1]) + 2)
        if entry_parameter(start, end, (i, j)) is not None
    }


def _window_pairs() -> list[tuple[Cell, Cell]]:
    """All ordered pairs of cells in a 6x6 window around the origin (negative cells too)."""
    cells = list(itertools.product(range(-2, 4), repeat=2))
    return list(itertools.product(cells, cells))


def _random_pairs(n: int, seed: int) -> list[tuple[Cell, Cell]]:
    """Random longer segments, some with exactly representable rational corner passes."""
    rng = np.random.default_rng(seed)
    pairs = []
    for _ in range(n):
        s = tuple(int(v) for v in rng.integers(-30, 30, 2))
        e = tuple(int(v) for v in rng.integers(-30, 30, 2))
        pairs.append((s, e))
    # slopes p/q with small p, q give many exact corner and edge passes
    for _ in range(n):
        s = tuple(int(v) for v in rng.integers(-10, 10, 2))
        k = int(rng.integers(1, 5))
        q = int(rng.integers(1, 7)) * k
        p = int(rng.integers(-6, 7)) * k
        e = (s[0] + q, s[1] + p) if rng.random() < 0.5 else (s[0] + p, s[1] + q)
        pairs.append((s, e))
    return pairs


def test_references_agree() -> None:
    """The two exact references (separating axes, Liang-Barsky) agree on a small window."""
    for s, e in _window_pairs()[::3]:
        assert brute_cells(s, e) == brute_cells_lb(s, e), (s, e)


def test_window_pairs_match_exact_set() -> None:
    """On every pair of a small window the supercover is exactly the closed-square set."""
    for s, e in _window_pairs():
        got = supercover_cells(s, e)
        assert set(got) == brute_cells(s, e), (s, e, got)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_long_pairs_match_exact_set(seed: int) -> None:
    """On random longer segments the supercover is exactly the closed-square set."""
    for s, e in _random_pairs(150, seed):
        got = supercover_cells(s, e)
        assert set(got) == brute_cells(s, e), (s, e, got)


@pytest.mark.parametrize(
    ("start", "end", "expected"),
    [
        ((0, 0), (0, 0), {(0, 0)}),
        ((0, 0), (3, 0), {(0, 0), (1, 0), (2, 0), (3, 0)}),
        ((0, 0), (1, 1), {(0, 0), (0, 1), (1, 0), (1, 1)}),
        ((0, 0), (2, 2), {(0, 0), (0, 1), (1, 0), (1, 1), (1, 2), (2, 1), (2, 2)}),
        ((2, 2), (0, 0), {(0, 0), (0, 1), (1, 0), (1, 1), (1, 2), (2, 1), (2, 2)}),
        ((0, 2), (2, 0), {(0, 2), (0, 1), (1, 2), (1, 1), (1, 0), (2, 1), (2, 0)}),
        # passes exactly along the edge y = 1 at x = 1.5
        ((0, 0), (2, 1), {(0, 0), (1, 0), (1, 1), (2, 1)}),
        ((0, 0), (1, 2), {(0, 0), (0, 1), (1, 1), (1, 2)}),
        # passes exactly through the grid corner (2, 1)
        ((0, 0), (3, 1), {(0, 0), (1, 0), (2, 0), (1, 1), (2, 1), (3, 1)}),
        ((0, 0), (-3, -1), {(0, 0), (-1, 0), (-2, 0), (-1, -1), (-2, -1), (-3, -1)}),
        # no exact corner: plain 4-connected staircase
        ((0, 0), (3, 2), {(0, 0), (1, 0), (1, 1), (2, 1), (2, 2), (3, 2)}),
    ],
)
def test_known_cases(start: Cell, end: Cell, expected: set[Cell]) -> None:
    """Hand-checked cases, including exact corner and edge passes."""
    got = supercover_cells(start, end)
    assert set(got) == expected
    assert brute_cells(start, end) == expected
    assert brute_cells_lb(start, end) == expected


@pytest.mark.parametrize("seed", [3, 4])
def test_starts_with_start_and_ends_with_end(seed: int) -> None:
    """The traversal begins at the start cell and finishes at the end cell."""
    for s, e in _random_pairs(100, seed):
        got = supercover_cells(s, e)
        assert got[0] == s
        assert got[-1] == e


@pytest.mark.parametrize("seed", [5, 6])
def test_consecutive_cells_adjacent_and_distinct(seed: int) -> None:
    """Consecutive cells are 4- or 8-neighbours and no cell is listed twice."""
    for s, e in [*_random_pairs(100, seed), *_window_pairs()[::7]]:
        got = supercover_cells(s, e)
        assert len(got) == len(set(got)), (s, e, got)
        for a, b in itertools.pairwise(got):
            assert max(abs(a[0] - b[0]), abs(a[1] - b[1])) == 1, (s, e, got)


@pytest.mark.parametrize("seed", [7, 8])
def test_cells_in_order_of_traversal(seed: int) -> None:
    """Cells come in non-decreasing order of the parameter where the segment enters them."""
    for s, e in [*_random_pairs(100, seed), *_window_pairs()[::5]]:
        entries = [entry_parameter(s, e, c) for c in supercover_cells(s, e)]
        assert entries == sorted(entries), (s, e)


def test_symmetric_under_reversal() -> None:
    """The set of cells does not depend on the direction of the segment."""
    for s, e in _random_pairs(100, 9):
        assert set(supercover_cells(s, e)) == set(supercover_cells(e, s))


def _segment_clear(colour: np.ndarray, s: Cell, e: Cell, free: list[Cell]) -> bool:
    """Call the compiled segment_clear with the free cells as an (k, 2) array."""
    free_arr = np.asarray(free, np.int64).reshape(-1, 2)
    return bool(segment_clear(colour, s[0], s[1], e[0], e[1], free_arr))


@pytest.mark.parametrize("density", [0.0, 0.05, 0.2, 0.5])
def test_segment_clear_matches_definition(density: float) -> None:
    """segment_clear is true iff every exact supercover cell is white or listed in free."""
    rng = np.random.default_rng(int(density * 100) + 11)
    n_true = 0
    for _ in range(300):
        shape = (int(rng.integers(1, 13)), int(rng.integers(1, 13)))
        u = rng.random(shape)
        colour = np.where(u < density, BLACK, np.where(u < 2 * density, GRAY, WHITE))
        colour = colour.astype(np.uint8)
        s = (int(rng.integers(shape[0])), int(rng.integers(shape[1])))
        e = (int(rng.integers(shape[0])), int(rng.integers(shape[1])))
        cells = sorted(brute_cells(s, e))
        nonwhite = [c for c in cells if colour[c] != WHITE]
        free = [c for c in nonwhite if rng.random() < 0.7]
        if rng.random() < 0.5:  # decoys: free cells off the segment change nothing
            free.append((int(rng.integers(shape[0])), int(rng.integers(shape[1]))))
        expected = all(colour[c] == WHITE or c in free for c in cells)
        n_true += expected
        assert _segment_clear(colour, s, e, free) == expected, (s, e, free)
    assert 0 < n_true < 300 or density == 0.0


def test_segment_clear_empty_free_needs_all_white() -> None:
    """With no free cells a single gray cell on the segment makes it obstructed."""
    colour = np.zeros((5, 5), np.uint8)
    assert _segment_clear(colour, (0, 0), (4, 2), [])
    colour[2, 1] = GRAY  # on the segment (0.5,0.5)-(4.5,2.5)
    assert not _segment_clear(colour, (0, 0), (4, 2), [])
    assert _segment_clear(colour, (0, 0), (4, 2), [(2, 1)])


def test_segment_clear_corner_cell_obstructs_diagonal() -> None:
    """A diagonal segment through a grid corner is obstructed by either side cell."""
    for side in [(1, 0), (0, 1)]:
        colour = np.zeros((2, 2), np.uint8)
        colour[side] = BLACK
        assert not _segment_clear(colour, (0, 0), (1, 1), [])
        assert not _segment_clear(colour, (1, 1), (0, 0), [])


@pytest.mark.parametrize(
    ("point", "cell"),
    [
        ((0.0, 0.0), (0, 0)),
        ((1.99, 0.51), (3, 1)),
        ((-5.0, -5.0), (0, 0)),
        ((100.0, 2.0), (9, 4)),
        ((4.999, 2.5), (9, 5)),
    ],
)
def test_cell_of_floors_and_clips(point: tuple[float, float], cell: Cell) -> None:
    """cell_of floors (point - origin) / resolution and clips to the grid."""
    origin = np.array([0.0, 0.0])
    assert cell_of(np.array(point), origin, 0.5, (10, 6)) == cell


def test_cell_centre_round_trip() -> None:
    """The centre of a cell lies in that cell, half a resolution from its corner."""
    origin = np.array([-3.0, 2.0])
    for cell in [(0, 0), (4, 7), (9, 1)]:
        c = cell_centre(cell, origin, 0.25)
        assert np.allclose(c, origin + (np.array(cell) + 0.5) * 0.25)
        assert cell_of(c, origin, 0.25, (10, 10)) == cell
