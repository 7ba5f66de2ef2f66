"""Incremental agent maps (SPEC R1-R3, R6) against colourings rebuilt from scratch."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from ctrsim import Scenario, loads_scenario
from ctrsim.engine.gridmap import AgentMap
from ctrsim.geometry import BLACK, GRAY, WHITE
from ctrsim.scenario.world import obstacle_grid

Rect = tuple[float, float, float, float]  # corner x, corner y, size x, size y

OBSTACLES: list[tuple[Rect, str]] = [
    ((-1.0, 4.0, 3.0, 1.5), "obstacle"),
    ((4.0, 3.0, 1.0, 6.0), "obstacle"),
    ((0.0, 10.0, 5.0, 0.5), "obstacle"),
    ((7.5, 6.0, 2.0, 2.0), "no-fly"),
    ((-3.0, 14.0, 1.5, 3.0), "obstacle"),  # touches the left and top edges of the area
    ((12.0, 2.0, 0.5, 0.5), "obstacle"),  # a single cell on the bottom edge
]


def scenario_toml(rho: float, r_d: float, memory: str, obstacles: list[tuple[Rect, str]]) -> str:
    """TOML text of a 40 x 30 cell world (resolution 0.5, origin (-3, 2))."""
    blocks = "".join(
        f'[[obstacles]]\ncorner = [{x}, {y}]\nsize = [{w}, {h}]\nkind = "{kind}"\n'
        for (x, y, w, h), kind in obstacles
    )
    return f"""
name = "gridmap-test"
[world]
origin = [-3.0, 2.0]
size = [20.0, 15.0]
resolution = 0.5
{blocks}
[target]
position = [14.0, 14.0]
[formation]
radius = 1.0
eps_g = 0.2
eps_a = 0.2
[agents]
speed = 1.0
detection_radius = {r_d}
rho = {rho}
eps_w = 0.3
starts = [[12.0, 4.5], [15.0, 5.0], [10.0, 12.0]]
[sim]
dt = 0.1
t_max = 1.0
memory = "{memory}"
"""


def make_scenario(rho: float = 1.2, r_d: float = 2.5, memory: str = "none") -> Scenario:
    """The test scenario with the given margin, detection radius and memory mode."""
    return loads_scenario(scenario_toml(rho, r_d, memory, OBSTACLES))


def reference_truth(s: Scenario) -> np.ndarray:
    """Obstacle cells from the rectangles: a cell is an obstacle iff its centre is inside one."""
    nx, ny = s.world.shape
    res = s.world.resolution
    cx = s.world.origin[0] + (np.arange(nx)[:, None] + 0.5) * res
    cy = s.world.origin[1] + (np.arange(ny)[None, :] + 0.5) * res
    grid = np.zeros((nx, ny), bool)
    for o in s.obstacles:
        grid |= (
            (o.corner[0] < cx)
            & (cx < o.corner[0] + o.size[0])
            & (o.corner[1] < cy)
            & (cy < o.corner[1] + o.size[1])
        )
    return grid


def seen_now(s: Scenario, truth: np.ndarray, p: np.ndarray) -> np.ndarray:
    """SPEC R1: obstacle cells whose nearest point lies within r_d of p."""
    nx, ny = truth.shape
    res = s.world.resolution
    x0 = s.world.origin[0] + np.arange(nx)[:, None] * res
    y0 = s.world.origin[1] + np.arange(ny)[None, :] * res
    dx = np.maximum(np.maximum(x0 - p[0], 0.0), p[0] - (x0 + res))
    dy = np.maximum(np.maximum(y0 - p[1], 0.0), p[1] - (y0 + res))
    r = s.agents.detection_radius
    return truth.astype(bool) & (dx * dx + dy * dy <= r * r)


def reference_colour(black: np.ndarray, m: int) -> np.ndarray:
    """SPEC R3 on the grid: gray within Chebyshev distance m of a black cell, not black."""
    near = ndimage.binary_dilation(black, np.ones((2 * m + 1, 2 * m + 1), bool))
    return np.where(black, BLACK, np.where(near, GRAY, WHITE)).astype(np.uint8)


def random_walk(
    s: Scenario, rng: np.random.Generator, steps: int, jump: float = 0.0
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Positions moving ~0.1-3 cells a step, with agent cells appearing and disappearing.

    With probability jump a step teleports anywhere in the area.
    """
    nx, ny = s.world.shape
    res = s.world.resolution
    lo = np.array(s.world.origin)
    hi = lo + np.array(s.world.size)
    p = lo + rng.random(2) * (hi - lo)
    heading = rng.uniform(0, 2 * np.pi)
    agents: list[tuple[int, int]] = []
    out = []
    for _ in range(steps):
        if rng.random() < jump:
            p = lo + rng.random(2) * (hi - lo)
        else:
            heading += rng.normal(0.0, 0.8)
            p = p + rng.uniform(0.1, 3.0) * res * np.array([np.cos(heading), np.sin(heading)])
            for k in range(2):  # reflect at the area's edges, stay strictly inside
                if p[k] < lo[k]:
                    p[k] = 2 * lo[k] - p[k]
                if p[k] >= hi[k]:
                    p[k] = 2 * hi[k] - p[k] - 1e-9
            p = np.clip(p, lo, hi - 1e-9)
        agents = [
            (
                int(np.clip(a + rng.integers(-1, 2), 0, nx - 1)),
                int(np.clip(b + rng.integers(-1, 2), 0, ny - 1)),
            )
            for a, b in agents
            if rng.random() > 0.15
        ]
        if rng.random() < 0.3 and len(agents) < 4:
            here = np.floor((p - lo) / res).astype(int)
            near = here + rng.integers(-6, 7, 2)
            agents.append((int(np.clip(near[0], 0, nx - 1)), int(np.clip(near[1], 0, ny - 1))))
        if agents and rng.random() < 0.1:
            agents.append(agents[0])  # two agents in one cell
        out.append((p.copy(), np.array(agents, np.int64).reshape(-1, 2)))
    return out


# ---------------------------------------------------------------- obstacle_grid


def test_obstacle_grid_matches_rectangles() -> None:
    """obstacle_grid marks exactly the cells inside the obstacle and no-fly rectangles."""
    s = make_scenario()
    grid = obstacle_grid(s)
    assert grid.shape == s.world.shape == (40, 30)
    assert np.array_equal(grid.astype(bool), reference_truth(s))
    assert set(np.unique(grid).tolist()) == {0, 1}


@pytest.mark.filterwarnings("ignore::ctrsim.ScenarioWarning")
@pytest.mark.parametrize(
    ("rect", "cells"),
    [
        ((-3.0, 2.0, 0.5, 0.5), {(0, 0)}),
        ((16.5, 16.5, 0.5, 0.5), {(39, 29)}),
        ((0.0, 3.0, 1.0, 0.5), {(6, 2), (7, 2)}),
    ],
)
def test_obstacle_grid_single_rectangles(rect: Rect, cells: set[tuple[int, int]]) -> None:
    """Hand-checked rectangles at corners of the area map to the expected cells."""
    s = loads_scenario(scenario_toml(0.5, 2.5, "none", [(rect, "obstacle")]))
    got = {(int(a), int(b)) for a, b in np.argwhere(obstacle_grid(s))}
    assert got == cells


def test_obstacle_grid_fine_resolution() -> None:
    """Rounding survives a resolution that is not exact in binary (0.1)."""
    text = scenario_toml(0.5, 2.5, "none", [((0.3, 3.7, 0.7, 0.3), "obstacle")])
    text = text.replace("resolution = 0.5", "resolution = 0.1")
    s = loads_scenario(text)
    grid = obstacle_grid(s)
    assert grid.shape == (200, 150)
    assert np.array_equal(grid.astype(bool), reference_truth(s))
    assert int(grid.sum()) == 7 * 3


# ---------------------------------------------------------------- AgentMap


def test_fresh_map_is_white_and_unchanged() -> None:
    """A new map is all white and does not count as changed."""
    s = make_scenario()
    amap = AgentMap(obstacle_grid(s), s)
    assert amap.colour.shape == s.world.shape
    assert not amap.colour.any()
    assert not amap.changed


@pytest.mark.parametrize("memory", ["none", "static"])
@pytest.mark.parametrize(("rho", "r_d"), [(0.5, 2.5), (1.2, 2.5), (0.3, 4.0), (2.0, 1.3)])
@pytest.mark.parametrize("seed", [0, 1])
def test_colour_matches_reference_along_walk(
    memory: str, rho: float, r_d: float, seed: int
) -> None:
    """After every sense() the colours equal a from-scratch R1-R3 colouring."""
    s = make_scenario(rho, r_d, memory)
    truth = obstacle_grid(s)
    amap = AgentMap(truth, s)
    remember = memory == "static"
    ever = np.zeros(truth.shape, bool)
    rng = np.random.default_rng(1000 * seed + int(10 * rho) + int(10 * r_d))
    n_black = 0
    for p, cells in random_walk(s, rng, 150, jump=0.03):
        amap.sense(p, cells, remember)
        now = seen_now(s, truth, p)
        ever |= now
        black = (ever if remember else now).copy()
        black[cells[:, 0], cells[:, 1]] = True
        n_black += int(black.any())
        assert np.array_equal(amap.colour, reference_colour(black, s.margin_cells))
    assert n_black > 20


@pytest.mark.parametrize("memory", ["none", "static"])
def test_static_memory_keeps_seen_cells_and_none_forgets(memory: str) -> None:
    """Flying past an obstacle and away: "static" keeps it black, "none" forgets it (R2)."""
    s = make_scenario(0.5, 2.0, memory)
    amap = AgentMap(obstacle_grid(s), s)
    no_agents = np.zeros((0, 2), np.int64)
    cell = (15, 8)  # cell of (4.5, 6.0), inside obstacle (4..5, 3..9)
    amap.sense(np.array([5.5, 6.0]), no_agents, memory == "static")
    assert amap.colour[cell] == BLACK
    amap.sense(np.array([14.0, 12.0]), no_agents, memory == "static")
    assert amap.colour[cell] == (BLACK if memory == "static" else WHITE)


def test_agent_cells_are_black_and_current_only() -> None:
    """Agent cells are black with a gray margin while given, and vanish when dropped (R2)."""
    s = make_scenario(1.2, 2.5, "static")
    amap = AgentMap(obstacle_grid(s), s)
    far = np.array([15.0, 15.0])  # no static obstacle within r_d
    amap.sense(far, np.array([[20, 20], [20, 20], [0, 29]]), True)
    black = np.zeros(s.world.shape, bool)
    black[20, 20] = black[0, 29] = True
    assert np.array_equal(amap.colour, reference_colour(black, s.margin_cells))
    amap.sense(far, np.array([[0, 29]]), True)  # one of the two agents in (20, 20) left
    black[20, 20] = False
    assert np.array_equal(amap.colour, reference_colour(black, s.margin_cells))
    amap.sense(far, np.zeros((0, 2), np.int64), True)
    assert not amap.colour.any()


def test_agent_cell_on_obstacle_cell_keeps_it_black() -> None:
    """Removing an agent standing on a seen obstacle cell leaves the cell black."""
    s = make_scenario(0.5, 2.0, "none")
    truth = obstacle_grid(s)
    amap = AgentMap(truth, s)
    p = np.array([5.5, 6.0])
    cell = (15, 8)  # cell of (4.5, 6.0), inside obstacle (4..5, 3..9)
    assert truth[cell] == 1
    amap.sense(p, np.array([cell]), False)
    amap.sense(p, np.zeros((0, 2), np.int64), False)
    assert amap.colour[cell] == BLACK
    assert np.array_equal(amap.colour, reference_colour(seen_now(s, truth, p), s.margin_cells))


@pytest.mark.parametrize("memory", ["none", "static"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_changed_iff_colour_differs_from_last_mark(memory: str, seed: int) -> None:
    """changed is True exactly when colours differ from those at the last mark_planned()."""
    s = make_scenario(1.2, 2.5, memory)
    amap = AgentMap(obstacle_grid(s), s)
    remember = memory == "static"
    snapshot = np.zeros(s.world.shape, np.uint8)  # a fresh map counts as planned on white
    rng = np.random.default_rng(77 + seed)
    counts = [0, 0]
    for p, cells in random_walk(s, rng, 200, jump=0.02):
        amap.sense(p, cells, remember)
        differs = bool((amap.colour != snapshot).any())
        assert amap.changed == differs
        counts[differs] += 1
        if rng.random() < 0.4:
            amap.mark_planned()
            snapshot = amap.colour.copy()
            assert not amap.changed
            if rng.random() < 0.3:  # the same view again changes nothing
                amap.sense(p, cells, remember)
                assert not amap.changed
                counts[0] += 1
    assert min(counts) > 10


def test_changed_false_when_change_is_undone() -> None:
    """A colour change undone before the next plan leaves the map unchanged (R6)."""
    s = make_scenario(1.2, 2.5, "none")
    amap = AgentMap(obstacle_grid(s), s)
    far = np.array([15.0, 15.0])
    none = np.zeros((0, 2), np.int64)
    amap.sense(far, none, False)
    amap.mark_planned()
    amap.sense(far, np.array([[20, 20]]), False)
    assert amap.changed
    amap.sense(far, none, False)
    assert not amap.changed


def test_changed_tracking_survives_dirty_list_overflow() -> None:
    """More dirty cells than the dirty list holds: mark_planned and changed stay exact."""
    text = scenario_toml(0.35, 400.0, "none", [((-2.0, 3.0, 18.0, 13.0), "obstacle")])
    text = text.replace("resolution = 0.5", "resolution = 0.05")
    text = text.replace("starts = [[12.0, 4.5], [15.0, 5.0], [10.0, 12.0]]",
                        "starts = [[-2.9, 2.1], [16.9, 16.9], [16.9, 2.1]]")  # fmt: skip
    text = text.replace("position = [14.0, 14.0]", "position = [-2.9, 16.9]")
    with pytest.warns(UserWarning):  # the obstacle is near the target (R14)
        s = loads_scenario(text)
    truth = obstacle_grid(s)
    assert int(truth.sum()) > 1 << 16
    amap = AgentMap(truth, s)
    none = np.zeros((0, 2), np.int64)
    p = np.array([7.0, 9.0])
    amap.sense(p, none, False)
    assert amap.changed
    amap.mark_planned()
    assert not amap.changed
    amap.sense(p, np.array([[0, 0]]), False)
    assert amap.changed
    amap.sense(p, none, False)
    assert not amap.changed
    assert np.array_equal(amap.colour, reference_colour(truth.astype(bool), s.margin_cells))


# ---------------------------------------------------------------- fingerprint


@pytest.mark.parametrize("memory", ["none", "static"])
def test_fingerprint_is_a_function_of_the_colours(memory: str) -> None:
    """Along a random walk the incremental fingerprint always equals the XOR of every
    cell's share computed from the colours afresh, so equal maps have equal values
    whatever happened in between; different maps almost always differ."""
    from ctrsim.engine.gridmap import _cell_hash

    s = make_scenario(1.2, 2.5, memory)
    amap = AgentMap(obstacle_grid(s), s)
    ny = amap.colour.shape[1]
    assert amap.fingerprint == 0  # all white
    by_value: dict[int, bytes] = {}
    for p, cells in random_walk(s, np.random.default_rng(7), 200, jump=0.05):
        amap.sense(p, cells, memory == "static")
        fresh = 0
        for a, b in zip(*np.nonzero(amap.colour != WHITE), strict=True):
            fresh ^= int(_cell_hash(int(a) * ny + int(b), amap.colour[a, b]))
        assert amap.fingerprint == fresh
        seen = by_value.setdefault(amap.fingerprint, amap.colour.tobytes())
        assert seen == amap.colour.tobytes()  # no two different maps shared a value
    assert len(by_value) > 50
