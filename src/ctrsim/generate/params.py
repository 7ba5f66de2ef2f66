"""The parameters of random_scenario: their defaults, their checks, keyword arguments."""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass
from numbers import Integral
from typing import Any

from ..errors import ScenarioError
from ..scenario import MAX_AGENTS, Sim, Vec2
from ..values import is_finite_number

SOURCE = "random_scenario"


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


def _is_pair(v: Any) -> bool:
    return isinstance(v, tuple | list) and len(v) == 2 and all(is_finite_number(x) for x in v)


def _check_params(p: GeneratorParams) -> list[str]:
    """Every problem with the parameters, each naming the parameter, the value and the bound."""
    out: list[str] = []
    if not isinstance(p.name, str) or not p.name:
        out.append(f"generator.name = {p.name!r} must be a non-empty string")
    for key in (*_NUMBERS, *_OPTIONAL_NUMBERS):
        v = getattr(p, key)
        if not is_finite_number(v) and not (v is None and key in _OPTIONAL_NUMBERS):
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
