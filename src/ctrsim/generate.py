"""Random scenarios: obstacles at a requested density, a free target, spread-out starts.

`random_scenario(rng, **params)` draws everything from `rng` alone, so one Generator
state gives one scenario. What it returns passes the file validation (it is built by
`scenario_from_dict`) and never warns: no obstacle inflated by rho meets B(p_g, D)
(SPEC R14) and the target keeps `target_border` from the border. Every start lies in a
white cell of the full-knowledge map (obstacles inflated by rho, SPEC R3), outside
B(p_g, D + start_clearance), at least `min_start_spacing` from the others, and the
target's cell can be reached from it. Parameters that make this impossible raise a
`ScenarioError` naming the parameters and their values.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any

import numpy as np
from scipy import ndimage

from .errors import ScenarioError
from .geometry import cell_of
from .scenario import MAX_AGENTS, Agents, Formation, Scenario, Sim, Target, Vec2, World
from .scenario import scenario_from_dict as _from_dict

SOURCE = "random_scenario"
LAYOUTS = 5  # obstacle layouts (and random targets) drawn before giving up
TRIES_PER_OBSTACLE = 200  # rectangle draws allowed per smallest obstacle of the density
_TOL = 1e-6  # relative slack on distance bounds, so that float rounding never warns


@dataclass(frozen=True)
class GeneratorParams:
    """The parameters of random_scenario with their defaults (lengths in metres)."""

    name: str = "generated"
    origin: Vec2 = (0.0, 0.0)  # x0, y0: multiples of resolution
    size: Vec2 = (200.0, 200.0)  # L, W: multiples of resolution
    resolution: float = 1.0  # delta_r
    n_agents: int = 3
    obstacle_density: float = 0.1  # fraction of the cells covered by obstacles, in [0, 1)
    obstacle_size: Vec2 = (5.0, 30.0)  # least and greatest side, rounded inwards to cells
    no_fly_fraction: float = 0.25  # share of the obstacles that are no-fly zones
    min_start_spacing: float = 20.0  # least distance between two starts
    start_clearance: float = 10.0  # starts lie outside B(p_g, D + start_clearance)
    start_border: float | None = None  # starts within this of the border; None: anywhere
    target: Vec2 | None = None  # p_g; None: a random cell centre
    target_border: float | None = None  # least distance from p_g to the border; None: D
    radius: float = 10.0  # L_g
    eps_g: float = 1.0
    eps_a: float | None = None  # None: min(2, l/4)
    speed: float = 1.0  # vbar
    detection_radius: float = 15.0  # r_d
    rho: float = 3.0
    eps_w: float = 0.5
    dt: float = 0.1
    t_max: float = 800.0
    memory: str = "none"  # SPEC R2
    replan: str = "on-change"  # SPEC R6
    sim_extra: tuple[tuple[str, Any], ...] = ()  # other [sim] keys, e.g. formation_tol

    def __post_init__(self) -> None:
        """Check every parameter; raise ScenarioError listing all the problems."""
        problems = _check_params(self)
        if problems:
            raise ScenarioError(problems, SOURCE)

    @property
    def shape(self) -> tuple[int, int]:
        """Number of grid cells along x and y."""
        return (round(self.size[0] / self.resolution), round(self.size[1] / self.resolution))

    @property
    def side_cells(self) -> tuple[int, int]:
        """Least and greatest obstacle side in whole cells."""
        lo, hi = (v / self.resolution for v in self.obstacle_size)
        return (max(1, math.ceil(lo - 1e-9)), math.floor(hi + 1e-9))


_NUMBERS = ("resolution", "obstacle_density", "no_fly_fraction", "min_start_spacing",
            "start_clearance", "radius", "eps_g", "speed", "detection_radius", "rho", "eps_w",
            "dt", "t_max")  # fmt: skip
_OPTIONAL_NUMBERS = ("start_border", "target_border", "eps_a")
_PAIRS = ("origin", "size", "obstacle_size")
_POSITIVE = ("resolution", "radius", "eps_g", "rho", "min_start_spacing", "start_border",
             "target_border", "eps_a")  # fmt: skip


def _is_number(v: Any) -> bool:
    return isinstance(v, Real) and not isinstance(v, bool) and math.isfinite(v)


def _is_pair(v: Any) -> bool:
    return isinstance(v, tuple | list) and len(v) == 2 and all(_is_number(x) for x in v)


def _check_params(p: GeneratorParams) -> list[str]:
    """Every problem with the parameters, each naming the parameter, the value and the bound."""
    out: list[str] = []
    if not isinstance(p.name, str) or not p.name:
        out.append(f"generator.name = {p.name!r} must be a non-empty string")
    for key in (*_NUMBERS, *_OPTIONAL_NUMBERS):
        v = getattr(p, key)
        if not _is_number(v) and not (v is None and key in _OPTIONAL_NUMBERS):
            out.append(f"generator.{key} = {v!r} must be a finite number")
    for key in _PAIRS:
        if not _is_pair(getattr(p, key)):
            out.append(f"generator.{key} = {getattr(p, key)!r} must be a pair of finite numbers")
    if p.target is not None and not _is_pair(p.target):
        out.append(f"generator.target = {p.target!r} must be None or a pair of finite numbers")
    if not isinstance(p.n_agents, Integral) or isinstance(p.n_agents, bool):
        out.append(f"generator.n_agents = {p.n_agents!r} must be an integer")
    passable = _sim_keys()
    for pair in p.sim_extra:
        if not (isinstance(pair, tuple) and len(pair) == 2 and pair[0] in passable):
            out.append(
                f"generator.sim_extra item {pair!r} must be a (key, value) pair with key one of "
                f"{', '.join(passable)}"
            )
    if out:  # the bounds below need the types
        return out
    for key in _POSITIVE:
        v = getattr(p, key)
        if v is not None and v <= 0:
            out.append(f"generator.{key} = {v!r} must be > 0")
    if not 2 <= p.n_agents <= MAX_AGENTS:
        out.append(f"generator.n_agents = {p.n_agents!r} must lie in [2, {MAX_AGENTS}]")
    if not 0 <= p.obstacle_density < 1:
        out.append(f"generator.obstacle_density = {p.obstacle_density!r} must lie in [0, 1)")
    if not 0 <= p.no_fly_fraction <= 1:
        out.append(f"generator.no_fly_fraction = {p.no_fly_fraction!r} must lie in [0, 1]")
    if p.start_clearance < 0:
        out.append(f"generator.start_clearance = {p.start_clearance!r} must be >= 0")
    if p.resolution > 0:
        _check_grid(p, out)
    return out


def _check_grid(p: GeneratorParams, out: list[str]) -> None:
    """The area and the obstacle sizes against the resolution."""
    res = p.resolution
    for k in range(2):
        q = p.size[k] / res
        if p.size[k] <= 0 or abs(q - round(q)) > 1e-9 * max(1.0, q):
            out.append(
                f"generator.size[{k}] = {p.size[k]!r} must be a positive multiple of "
                f"generator.resolution = {res!r}"
            )
    lo, hi = p.obstacle_size
    if not 0 < lo <= hi:
        out.append(f"generator.obstacle_size = {p.obstacle_size!r} must satisfy 0 < min <= max")
    elif p.side_cells[0] > p.side_cells[1]:
        out.append(
            f"generator.obstacle_size = {p.obstacle_size!r} holds no whole number of cells of "
            f"generator.resolution = {res!r}"
        )
    elif not out and p.side_cells[0] > min(p.shape):
        out.append(
            f"generator.obstacle_size = {p.obstacle_size!r}: the least side exceeds the area "
            f"generator.size = {p.size!r}"
        )


def _own_keys() -> list[str]:
    """The GeneratorParams fields that are passed as keyword arguments."""
    return [f.name for f in dataclasses.fields(GeneratorParams) if f.name != "sim_extra"]


def _sim_keys() -> list[str]:
    """The Sim fields without a GeneratorParams field of their own: passed through."""
    own = _own_keys()
    return [f.name for f in dataclasses.fields(Sim) if f.name not in own]


def _params(params: dict[str, Any]) -> GeneratorParams:
    """GeneratorParams from keyword arguments; the other keys of Sim go to sim_extra."""
    own, sim_keys = _own_keys(), _sim_keys()
    known = own + sim_keys
    unknown = [key for key in params if key not in known]
    if unknown:
        problems = []
        for key in unknown:
            close = difflib.get_close_matches(key, known, n=1)
            hint = f"did you mean {close[0]}? " if close else ""
            problems.append(f"generator.{key}: unknown parameter ({hint}known: {', '.join(known)})")
        raise ScenarioError(problems, SOURCE)
    extra = tuple((key, params[key]) for key in sim_keys if key in params)
    return GeneratorParams(**{k: v for k, v in params.items() if k in own}, sim_extra=extra)


def random_scenario(rng: np.random.Generator, **params: Any) -> Scenario:
    """A random valid scenario drawn from rng alone; params are GeneratorParams fields."""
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
    n_free = len(free)
    starts: list[Vec2] = []
    while len(starts) < p.n_agents and len(free):
        x, y = free[rng.integers(len(free))]
        starts.append((float(x), float(y)))
        free = free[np.hypot(free[:, 0] - x, free[:, 1] - y) >= p.min_start_spacing]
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
