"""Drawing one random scenario: target, obstacle rectangles, starts, then the file data."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from scipy import ndimage

from ..errors import ScenarioError
from ..geometry import cell_of
from ..scenario import Agents, Formation, Scenario, Sim, Target, Vec2, World
from ..scenario import scenario_from_dict as _from_dict
from .params import SOURCE, GeneratorParams, _params

LAYOUTS = 5  # obstacle layouts (and random targets) drawn before giving up
TRIES_PER_OBSTACLE = 200  # rectangle draws allowed per smallest obstacle of the density
_TOL = 1e-6  # relative slack on distance bounds, so that float rounding never warns


def random_scenario(rng: np.random.Generator, **params: Any) -> Scenario:
    """A random valid scenario drawn from ``rng`` alone.

    Grid-aligned obstacles (some of them no-fly zones) until ``obstacle_density`` of the
    cells are covered, none of them, inflated by ``rho``, within ``D`` of the target;
    starts in white cells that can reach the target, outside ``B(p_g, D +
    start_clearance)`` and at least ``min_start_spacing`` apart. The result passes the
    file validation and never warns.

    Parameters
    ----------
    rng : numpy.random.Generator
        The one source of randomness: the same generator state gives the same scenario.
    **params
        Fields of :class:`~ctrsim.generate.GeneratorParams` (lengths in m, times in s):
        ``n_agents``, ``obstacle_density``, ``size``, ``radius`` (``L_g``), ..., and any
        other ``[sim]`` key.

    Returns
    -------
    ctrsim.Scenario

    Raises
    ------
    ctrsim.ScenarioError
        For parameters that cannot be met (a density above what is free, too many
        agents for the spacing) or an unknown parameter, naming them.
    TypeError
        If ``rng`` is not a ``numpy.random.Generator``.

    Examples
    --------
    >>> import numpy as np
    >>> from ctrsim.generate import random_scenario
    >>> s = random_scenario(np.random.default_rng(1), n_agents=4, obstacle_density=0.05)
    >>> s.n_agents, s.world.size
    (4, (200.0, 200.0))
    >>> s == random_scenario(np.random.default_rng(1), n_agents=4, obstacle_density=0.05)
    True
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError(
            f"rng = {rng!r} must be a numpy.random.Generator, e.g. np.random.default_rng(seed)"
        )
    p = _params(params)
    frame = _frame(p)
    failure = ""
    for _ in range(LAYOUTS):
        target = frame.target.position if p.target is not None else _draw_target(rng, p, frame)
        try:
            rects = _place_obstacles(rng, p, frame, target)
            starts = _place_starts(rng, p, frame, target, rects)
        except _LayoutError as exc:
            failure = str(exc)
            continue
        return _build(rng, p, frame, target, rects, starts)
    raise ScenarioError([f"{failure} (the last of {LAYOUTS} layouts drawn; all failed)"], SOURCE)


class _LayoutError(Exception):
    """One drawn layout could not be completed; another may be."""


def _coord(v: float) -> float:
    """A coordinate rounded to 12 significant digits, so files read 0.3, not 0.30000000000000004."""
    return float(f"{v:.12g}")


def _frame(p: GeneratorParams) -> Scenario:
    """The fixed parts of the scenario (no obstacles, stand-in starts); checks the target."""
    formation = Formation(p.radius, p.eps_g, 1.0 if p.eps_a is None else p.eps_a)
    target = p.target if p.target is not None else (0.0, 0.0)
    frame = Scenario(
        name=p.name,
        world=World(tuple(map(float, p.origin)), tuple(map(float, p.size)), float(p.resolution)),
        target=Target(tuple(map(float, target))),
        formation=formation,
        agents=Agents(p.speed, p.detection_radius, p.rho, p.eps_w, ((0.0, 0.0),) * p.n_agents),
        sim=Sim(p.dt, p.t_max, p.memory, p.replan, **dict(p.sim_extra)),
    )
    if p.eps_a is None:
        eps_a = _coord(min(2.0, frame.side / 4))
        frame = dataclasses.replace(frame, formation=dataclasses.replace(formation, eps_a=eps_a))
    reach = p.radius + p.eps_g + frame.side / 2
    if p.target_border is not None and p.target_border < reach:
        problem = (
            f"generator.target_border = {p.target_border!r} must be >= L_g + eps_g + l/2 = "
            f"{reach:g} so that the formation circle stays inside the area"
        )
        raise ScenarioError([problem], SOURCE)
    if p.target is not None:
        room = min(float(_border_distance(p, target[k], k)) for k in range(2))
        margin = _target_margin(p, frame)
        if room < margin:
            problem = (
                f"generator.target = {p.target!r} is {room:g} from the border of the area "
                f"(< 0: outside); at least {margin:g} is needed (generator.target_border = "
                f"{p.target_border!r}; None means D)"
            )
            raise ScenarioError([problem], SOURCE)
    return frame


def _target_margin(p: GeneratorParams, frame: Scenario) -> float:
    """Least distance from the target to the border: target_border, or D when None."""
    return frame.switch_radius if p.target_border is None else p.target_border


def _border_distance(p: GeneratorParams, v: float | np.ndarray, axis: int) -> np.ndarray:
    """Distance of coordinates v along axis to the nearer side of the area (< 0 outside)."""
    x0 = p.origin[axis]
    return np.minimum(v - x0, x0 + p.size[axis] - v)


def _centres(p: GeneratorParams, axis: int) -> np.ndarray:
    """World coordinates of the cell centres along axis, rounded as written to files."""
    n = p.shape[axis]
    raw = p.origin[axis] + (np.arange(n) + 0.5) * p.resolution
    return np.array([_coord(v) for v in raw])


def _draw_target(rng: np.random.Generator, p: GeneratorParams, frame: Scenario) -> Vec2:
    """A random cell centre at least the target margin from the border."""
    margin = _target_margin(p, frame)
    out = []
    for axis in range(2):
        centres = _centres(p, axis)
        ok = np.flatnonzero(_border_distance(p, centres, axis) >= margin * (1 + _TOL))
        if ok.size == 0:
            problem = (
                f"generator.size = {p.size!r} leaves no target position {margin:g} from the "
                f"border (generator.target_border = {p.target_border!r}; None means D); "
                "enlarge the area"
            )
            raise ScenarioError([problem], SOURCE)
        out.append(float(centres[ok[rng.integers(ok.size)]]))
    return (out[0], out[1])


def _coverable(p: GeneratorParams, frame: Scenario, target: Vec2) -> np.ndarray:
    """Cells an obstacle may cover: inflated by rho, the cell stays out of B(p_g, D).

    A rectangle inflated by rho is the union of its cells inflated by rho, so it stays out
    of the ball exactly when every one of its cells does.
    """
    res, rho = p.resolution, p.rho
    gaps = []
    for axis in range(2):
        lo = p.origin[axis] + np.arange(p.shape[axis]) * res - rho
        hi = lo + res + 2 * rho
        gaps.append(np.maximum(np.maximum(lo - target[axis], 0.0), target[axis] - hi))
    dist = np.hypot(gaps[0][:, None], gaps[1][None, :])
    D = frame.switch_radius
    return dist > D + _TOL * max(1.0, D)


def _pick(u: float, lo: int, hi: int) -> int:
    """The integer of [lo, hi] that the uniform u in [0, 1) selects."""
    return lo + min(int(u * (hi - lo + 1)), hi - lo)


def _place_obstacles(
    rng: np.random.Generator, p: GeneratorParams, frame: Scenario, target: Vec2
) -> list[tuple[int, int, int, int]]:
    """Grid rectangles (i, j, width, height in cells) covering the density, to lo^2/2 cells.

    Rectangles may overlap. Each draw is capped so that it cannot overshoot the wanted
    count by more than half a smallest obstacle; drawing stops once the count is within
    that of the wanted one.
    """
    nx, ny = p.shape
    want = round(p.obstacle_density * nx * ny)
    lo, hi = p.side_cells
    half = lo * lo // 2
    if want <= half:
        return []
    coverable = _coverable(p, frame, target)
    room = int(np.count_nonzero(coverable))
    D = frame.switch_radius
    if want > room:
        raise _LayoutError(
            f"generator.obstacle_density = {p.obstacle_density!r} ({want} of {nx * ny} cells) "
            f"cannot be reached: obstacles inflated by generator.rho = {p.rho!r} must stay out "
            f"of B(p_g, D = {D:g}), which leaves {room} cells ({room / (nx * ny):.1%})"
        )
    covered = np.zeros((nx, ny), bool)
    rects: list[tuple[int, int, int, int]] = []
    deficit = want
    limit = TRIES_PER_OBSTACLE * (want // (lo * lo) + 1)
    for _ in range(limit):
        cap = deficit + half
        u = rng.random(4)
        w = _pick(u[0], lo, min(hi, nx, cap // lo))
        h = _pick(u[1], lo, min(hi, ny, cap // w))
        i, j = _pick(u[2], 0, nx - w), _pick(u[3], 0, ny - h)
        if not coverable[i : i + w, j : j + h].all():
            continue
        new = w * h - int(np.count_nonzero(covered[i : i + w, j : j + h]))
        if new == 0:
            continue
        covered[i : i + w, j : j + h] = True
        rects.append((i, j, w, h))
        deficit -= new
        if deficit <= half:
            return rects
    raise _LayoutError(
        f"generator.obstacle_density = {p.obstacle_density!r} not reached: {want - deficit} "
        f"of {want} cells covered after {limit} rectangles of generator.obstacle_size = "
        f"{p.obstacle_size!r} (the free room outside B(p_g, D = {D:g}) is too fragmented); "
        "lower the density or the obstacle size"
    )


def _inflate(rects: list[tuple[int, int, int, int]], m: int, shape: tuple[int, int]) -> np.ndarray:
    """Cells within m cells (in x and in y) of a rectangle, as a bool grid."""
    grid = np.zeros(shape, bool)
    for i, j, w, h in rects:
        grid[max(0, i - m) : i + w + m, max(0, j - m) : j + h + m] = True
    return grid


def _place_starts(
    rng: np.random.Generator,
    p: GeneratorParams,
    frame: Scenario,
    target: Vec2,
    rects: list[tuple[int, int, int, int]],
) -> list[Vec2]:
    """n cell centres, white, reachable, outside B(p_g, D + clearance), spaced (random order).

    White is the full-knowledge map of SPEC R3 (ceil(rho / delta_r) cells around each
    obstacle); starts keep one more cell away, so the validator's exact rectangle test can
    never put one on the margin's edge through rounding. A* forbids cutting corners, so a
    diagonal move needs both side cells white: the cells reachable from the target's cell
    are its 4-connected white component.
    """
    m = frame.margin_cells
    blocked = _inflate(rects, m, p.shape)
    labels, _ = ndimage.label(~blocked)
    xs, ys = _centres(p, 0), _centres(p, 1)
    ti, tj = cell_of(np.asarray(target), np.asarray(p.origin), p.resolution, p.shape)
    ok = (labels == labels[ti, tj]) & (labels > 0) & ~_inflate(rects, m + 1, p.shape)
    far = frame.switch_radius + p.start_clearance
    ok &= np.hypot(xs[:, None] - target[0], ys[None, :] - target[1]) > far * (1 + _TOL)
    if p.start_border is not None:
        bx, by = _border_distance(p, xs, 0), _border_distance(p, ys, 1)
        ok &= np.minimum(bx[:, None], by[None, :]) <= p.start_border
    ci, cj = np.nonzero(ok)
    free = np.column_stack([xs[ci], ys[cj]])
    # the validator refuses starts closer than l_a - eps_a (the formation's least distance)
    spacing = max(p.min_start_spacing, frame.safe_distance * (1 + _TOL))
    n_free = len(free)
    starts: list[Vec2] = []
    while len(starts) < p.n_agents and len(free):
        x, y = free[rng.integers(len(free))]
        starts.append((float(x), float(y)))
        free = free[np.hypot(free[:, 0] - x, free[:, 1] - y) >= spacing]
    if len(starts) < p.n_agents:
        where = "" if p.start_border is None else f" within {p.start_border!r} of the border"
        raise _LayoutError(
            f"could not place generator.n_agents = {p.n_agents!r} starts at least "
            f"generator.min_start_spacing = {p.min_start_spacing!r} apart: {len(starts)} fit "
            f"among the {n_free} white cells reachable from the target{where} outside "
            f"B(p_g, D + start_clearance = {far:g}); lower n_agents, min_start_spacing or "
            f"generator.obstacle_density = {p.obstacle_density!r}, or enlarge size"
        )
    return starts


def _build(
    rng: np.random.Generator,
    p: GeneratorParams,
    frame: Scenario,
    target: Vec2,
    rects: list[tuple[int, int, int, int]],
    starts: list[Vec2],
) -> Scenario:
    """The scenario as file data, built and validated by scenario_from_dict."""
    res, (x0, y0) = p.resolution, p.origin
    no_fly = set(rng.choice(len(rects), round(p.no_fly_fraction * len(rects)), replace=False))
    data = frame.to_dict()
    data["target"] = {"position": list(target)}
    data["agents"]["starts"] = [list(s) for s in starts]
    data["obstacles"] = [
        {"corner": [_coord(x0 + i * res), _coord(y0 + j * res)],
         "size": [_coord(w * res), _coord(h * res)],
         "kind": "no-fly" if k in no_fly else "obstacle"}
        for k, (i, j, w, h) in enumerate(rects)
    ]  # fmt: skip
    covered = np.count_nonzero(_inflate(rects, 0, p.shape)) / (p.shape[0] * p.shape[1])
    data["description"] = (
        f"Random scenario (ctrsim.generate.random_scenario): {p.n_agents} agents, "
        f"{len(rects)} obstacles ({len(no_fly)} no-fly) covering {covered:.1%} of the cells."
    )
    return _from_dict(data, SOURCE)
