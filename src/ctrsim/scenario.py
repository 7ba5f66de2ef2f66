"""Scenarios: frozen dataclasses, TOML load and dump, validation (SPEC sections 1 and 6)."""

from __future__ import annotations

import dataclasses
import math
import tomllib
import warnings
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from .errors import ScenarioError, ScenarioWarning

MEMORY_MODES = ("none", "static")  # SPEC R2
REPLAN_POLICIES = ("on-change", "on-conflict")  # SPEC R6
DEADLOCK_MODES = ("off", "detect", "resolve")  # SPEC R8
OBSTACLE_KINDS = ("obstacle", "no-fly")
MAX_CELLS = 25_000_000
MAX_STEPS = 20_000_000
MAX_BYTES = 8 * 2**30  # trajectory plus agent maps
MAX_MARGIN_CELLS = 100
MAX_AGENTS = 255

Vec2 = tuple[float, float]


def _kind(kind: str, **extra: Any) -> Any:
    """Field metadata telling the generic TOML reader how to parse a key."""
    return {"kind": kind, **extra}


@dataclass(frozen=True)
class World:
    """Area of interest Omega_E = [x0, x0+L] x [y0, y0+W] on a grid of step delta_r (eq. 3)."""

    origin: Vec2 = field(metadata=_kind("vec2"))
    size: Vec2 = field(metadata=_kind("vec2"))
    resolution: float = field(metadata=_kind("float"))

    @property
    def shape(self) -> tuple[int, int]:
        """Number of grid cells along x and y."""
        return (round(self.size[0] / self.resolution), round(self.size[1] / self.resolution))


@dataclass(frozen=True)
class Obstacle:
    """An axis-aligned rectangle on the grid (eq. 4): an obstacle or a no-fly zone."""

    corner: Vec2 = field(metadata=_kind("vec2"))
    size: Vec2 = field(metadata=_kind("vec2"))
    kind: str = field(default="obstacle", metadata=_kind("choice", choices=OBSTACLE_KINDS))

    def inflated(self, rho: float) -> tuple[float, float, float, float]:
        """The rectangle grown by rho on every side (eq. 6) as (xmin, ymin, xmax, ymax)."""
        x, y = self.corner
        return (x - rho, y - rho, x + self.size[0] + rho, y + self.size[1] + rho)


@dataclass(frozen=True)
class Target:
    """The stationary target p_g, known to every agent."""

    position: Vec2 = field(metadata=_kind("vec2"))


@dataclass(frozen=True)
class Formation:
    """Circle radius L_g and the bands eps_g (eq. 12) and eps_a (eq. 17)."""

    radius: float = field(metadata=_kind("float"))
    eps_g: float = field(metadata=_kind("float"))
    eps_a: float = field(metadata=_kind("float"))
    altitude: float | None = field(default=None, metadata=_kind("float"))  # z_d, 3D only
    eps_z: float | None = field(default=None, metadata=_kind("float"))  # 3D only


@dataclass(frozen=True)
class Agents:
    """Constant speed vbar, detection radius r_d, inflation rho, waypoint ball eps_w, starts."""

    speed: float = field(metadata=_kind("float"))
    detection_radius: float = field(metadata=_kind("float"))
    rho: float = field(metadata=_kind("float"))
    eps_w: float = field(metadata=_kind("float"))
    starts: tuple[Vec2, ...] = field(metadata=_kind("points"))
    altitudes: tuple[float, ...] | None = field(default=None, metadata=_kind("floats"))  # 3D
    climb_speed: float | None = field(default=None, metadata=_kind("float"))  # vbar_z, 3D


@dataclass(frozen=True)
class Sim:
    """Step, horizon, memory mode (R2), replan policy (R6) and the formation criterion."""

    dt: float = field(metadata=_kind("float"))
    t_max: float = field(metadata=_kind("float"))
    memory: str = field(default="none", metadata=_kind("choice", choices=MEMORY_MODES))
    replan: str = field(default="on-change", metadata=_kind("choice", choices=REPLAN_POLICIES))
    formation_tol: float = field(default=0.05, metadata=_kind("float"))
    hold_time: float | None = field(default=None, metadata=_kind("float"))
    deadlock: str = field(default="detect", metadata=_kind("choice", choices=DEADLOCK_MODES))
    deadlock_window: float = field(default=60.0, metadata=_kind("float"))  # T_dl, SPEC R8


@dataclass(frozen=True)
class Scenario:
    """A whole scenario as read from its TOML file; derived values are properties."""

    name: str
    world: World
    target: Target
    formation: Formation
    agents: Agents
    sim: Sim
    obstacles: tuple[Obstacle, ...] = ()
    description: str = ""

    @property
    def n_agents(self) -> int:
        """Number of agents n."""
        return len(self.agents.starts)

    @property
    def dim(self) -> int:
        """2, or 3 when agents.altitudes is given (Section VI)."""
        return 2 if self.agents.altitudes is None else 3

    @property
    def start_positions(self) -> tuple[tuple[float, ...], ...]:
        """Starts as (x, y) or, in 3D, (x, y, z)."""
        if self.agents.altitudes is None:
            return self.agents.starts
        return tuple(
            (*p, z) for p, z in zip(self.agents.starts, self.agents.altitudes, strict=False)
        )

    @property
    def side(self) -> float:
        """Polygon side l = 2 L_g sin(pi/n) (sqrt(3) L_g for n = 3)."""
        return 2.0 * self.formation.radius * math.sin(math.pi / self.n_agents)

    @property
    def l_a(self) -> float:
        """Avoidance distance l_a = l/2 - eps_a (so that l_a + eps_a = l/2)."""
        return self.side / 2.0 - self.formation.eps_a

    @property
    def switch_radius(self) -> float:
        """Phase-switch radius D = 2 l + L_g."""
        return 2.0 * self.side + self.formation.radius

    @property
    def hold_time(self) -> float:
        """Time the formation must hold to count as reached (default one revolution)."""
        if self.sim.hold_time is not None:
            return self.sim.hold_time
        return 2.0 * math.pi * self.formation.radius / self.agents.speed

    @property
    def steps(self) -> int:
        """Number of Euler steps, round(t_max / dt)."""
        return round(self.sim.t_max / self.sim.dt)

    @property
    def margin_cells(self) -> int:
        """Gray margin width in cells, ceil(rho / delta_r) (SPEC R3)."""
        q = self.agents.rho / self.world.resolution
        return max(1, math.ceil(q - 1e-9 * max(1.0, q))) if q > 0 else 0

    def validate(self, warn: bool = True) -> Scenario:
        """Check every bound of SPEC section 6; raise ScenarioError listing all problems."""
        problems = _check_bounds(self)
        if problems:
            raise ScenarioError(problems, self.name)
        if warn:
            _warn_obstacles_near_target(self)
        return self

    def to_dict(self) -> dict[str, Any]:
        """The scenario as plain TOML-ready data (optional keys at their value omitted if None)."""
        out: dict[str, Any] = {"name": self.name, "description": self.description}
        for section in ("world", "target", "formation", "agents", "sim"):
            out[section] = _table_to_dict(getattr(self, section))
        if self.obstacles:
            out["obstacles"] = [_table_to_dict(o) for o in self.obstacles]
        return out

    def to_toml(self) -> str:
        """Serialise to TOML text that load_scenario reads back to an equal Scenario."""
        return dump_toml(self.to_dict())


def _table_to_dict(obj: Any) -> dict[str, Any]:
    """Dataclass fields as lists/scalars, None values dropped."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if value is None:
            continue
        if f.metadata["kind"] == "points":
            value = [list(p) for p in value]
        elif f.metadata["kind"] in ("vec2", "floats"):
            value = list(value)
        out[f.name] = value
    return out


# ---------------------------------------------------------------- TOML writing


_TOML_ESCAPES = {"\\": "\\\\", '"': '\\"', "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f",
                 "\r": "\\r"}  # fmt: skip


def _toml_char(c: str) -> str:
    """One character of a TOML basic string, escaped where TOML requires it."""
    if c in _TOML_ESCAPES:
        return _TOML_ESCAPES[c]
    if ord(c) < 0x20 or ord(c) == 0x7F:
        return f"\\u{ord(c):04x}"
    return c


def _toml_value(value: Any) -> str:
    """One TOML value: strings, booleans, finite numbers and nested lists."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return '"' + "".join(_toml_char(c) for c in value) + '"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {type(value).__name__} to TOML")


def dump_toml(data: dict[str, Any]) -> str:
    """Write a dict of scalars, tables and arrays of tables as TOML (enough for ctrsim files)."""
    lines: list[str] = []
    tables: list[tuple[str, dict[str, Any]]] = []
    arrays: list[tuple[str, list[dict[str, Any]]]] = []
    for key, value in data.items():
        if isinstance(value, dict):
            tables.append((key, value))
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            arrays.append((key, value))
        else:
            lines.append(f"{key} = {_toml_value(value)}")
    for key, table in tables:
        lines.append(f"\n[{key}]")
        lines.extend(f"{k} = {_toml_value(v)}" for k, v in table.items())
    for key, items in arrays:
        for item in items:
            lines.append(f"\n[[{key}]]")
            lines.extend(f"{k} = {_toml_value(v)}" for k, v in item.items())
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------- TOML reading


class _Reader:
    """Collects every problem while converting raw TOML data into dataclasses."""

    def __init__(self) -> None:
        self.problems: list[str] = []
        self.failed: list[str] = []  # key paths that could not be read

    def number(self, path: str, value: Any) -> float | None:
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.problems.append(f"{path} = {value!r} must be a number")
            return None
        try:
            number = float(value)
        except OverflowError:
            number = math.inf
        if not math.isfinite(number):
            shown = (
                value
                if isinstance(value, float)
                else f"{number} (an integer of {len(str(value))} digits)"
            )
            self.problems.append(f"{path} = {shown} must be finite")
            return None
        return number

    def vec2(self, path: str, value: Any) -> Vec2 | None:
        if not isinstance(value, list | tuple) or len(value) != 2:
            self.problems.append(f"{path} = {value!r} must be a list of 2 numbers [x, y]")
            return None
        x, y = (self.number(f"{path}[{k}]", v) for k, v in enumerate(value))
        return None if x is None or y is None else (x, y)

    def points(self, path: str, value: Any) -> tuple[Vec2, ...] | None:
        if not isinstance(value, list | tuple):
            self.problems.append(f"{path} = {value!r} must be a list of [x, y] points")
            return None
        pts = [self.vec2(f"{path}[{k}]", v) for k, v in enumerate(value)]
        if any(p is None for p in pts):
            return None
        return tuple(p for p in pts if p is not None)

    def floats(self, path: str, value: Any) -> tuple[float, ...] | None:
        if not isinstance(value, list | tuple):
            self.problems.append(f"{path} = {value!r} must be a list of numbers")
            return None
        values = [self.number(f"{path}[{k}]", v) for k, v in enumerate(value)]
        if any(v is None for v in values):
            return None
        return tuple(v for v in values if v is not None)

    def convert(self, path: str, meta: dict[str, Any], value: Any) -> Any:
        kind = meta["kind"]
        if kind == "float":
            return self.number(path, value)
        if kind == "vec2":
            return self.vec2(path, value)
        if kind == "points":
            return self.points(path, value)
        if kind == "floats":
            return self.floats(path, value)
        if kind == "choice":
            if value not in meta["choices"]:
                allowed = ", ".join(repr(c) for c in meta["choices"])
                self.problems.append(f"{path} = {value!r} must be one of {allowed}")
                return None
            return value
        raise AssertionError(kind)

    def table(self, cls: type, path: str, raw: Any) -> Any:
        """Build dataclass cls from the TOML table raw.

        A key that is missing or unreadable gets a stand-in value and its path goes into
        self.failed, so the bounds of the other keys can still be checked (and problems
        that involve a failed key are not reported twice).
        """
        fields = {f.name: f for f in dataclasses.fields(cls)}
        if not isinstance(raw, dict):
            if raw is None:
                self.problems.append(f"[{path}]: missing required table")
            else:
                self.problems.append(f"{path} must be a table, got {raw!r}")
            raw = {}
        for key in raw:
            if key not in fields:
                known = ", ".join(fields)
                self.problems.append(f"{path}.{key}: unknown key (known keys: {known})")
        values: dict[str, Any] = {}
        for name, f in fields.items():
            value = None
            if name in raw:
                value = self.convert(f"{path}.{name}", f.metadata, raw[name])
            elif f.default is dataclasses.MISSING:
                self.problems.append(f"{path}.{name}: missing required key")
            else:
                continue
            if value is None:
                self.failed.append(f"{path}.{name}")
                value = (
                    _STAND_IN[f.metadata["kind"]] if f.default is dataclasses.MISSING else f.default
                )
            values[name] = value
        return cls(**values)


_STAND_IN = {"float": 1.0, "vec2": (0.0, 0.0), "points": ((0.0, 0.0), (1.0, 1.0)), "floats": None}

_SECTIONS: dict[str, type] = {
    "world": World,
    "target": Target,
    "formation": Formation,
    "agents": Agents,
    "sim": Sim,
}


def scenario_from_dict(data: dict[str, Any], source: str | None = None) -> Scenario:
    """Build and validate a Scenario from parsed TOML data; raise ScenarioError on any problem."""
    reader = _Reader()
    known = {"name", "description", "obstacles", *_SECTIONS}
    for key in data:
        if key not in known:
            reader.problems.append(f"{key}: unknown top-level key (known: {', '.join(known)})")
    name = data.get("name")
    if name is None:
        reader.problems.append("name: missing required key")
    elif not isinstance(name, str) or not name:
        reader.problems.append(f"name = {name!r} must be a non-empty string")
    description = data.get("description", "")
    if not isinstance(description, str):
        reader.problems.append(f"description = {description!r} must be a string")
    sections = {key: reader.table(cls, key, data.get(key)) for key, cls in _SECTIONS.items()}
    raw_obstacles = data.get("obstacles", [])
    if not isinstance(raw_obstacles, list):
        reader.problems.append("obstacles must be an array of tables [[obstacles]]")
        raw_obstacles = []
    obstacles = tuple(
        reader.table(Obstacle, f"obstacles[{k}]", o) for k, o in enumerate(raw_obstacles)
    )
    scenario = Scenario(name=name if isinstance(name, str) and name else "unnamed",
                        description=description if isinstance(description, str) else "",
                        obstacles=obstacles, **sections)  # fmt: skip
    # bounds of everything that could be read; those involving an unreadable key are moot
    problems = reader.problems + [
        p for p in _check_bounds(scenario) if not any(key in p for key in reader.failed)
    ]
    if problems:
        raise ScenarioError(problems, source)
    _warn_obstacles_near_target(scenario)
    return scenario


def packaged_names(folder: str) -> list[str]:
    """Names of the .toml files shipped in one of ctrsim's data folders."""
    entries = (resources.files("ctrsim") / folder).iterdir()
    return sorted(p.name[:-5] for p in entries if p.name.endswith(".toml"))


def read_toml_source(path_or_name: str | Path, folder: str) -> tuple[bytes, str] | None:
    """(bytes, source) of a .toml path or of a name shipped in folder; None if neither.

    A path that looks like a file (ends in .toml, or exists) but is not one raises
    FileNotFoundError.
    """
    text_path = str(path_or_name)
    path = Path(text_path)
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise FileNotFoundError(text_path)
        return path.read_bytes(), text_path
    if text_path in packaged_names(folder):
        data = (resources.files("ctrsim") / folder / f"{text_path}.toml").read_bytes()
        return data, f"built-in {text_path}"
    return None


def builtin_names() -> list[str]:
    """Names of the scenarios shipped with ctrsim."""
    return packaged_names("scenarios")


def load_scenario(path_or_name: str | Path) -> Scenario:
    """Load a scenario from a .toml path or a built-in name (see builtin_names())."""
    text_path = str(path_or_name)
    try:
        found = read_toml_source(text_path, "scenarios")
    except FileNotFoundError:
        raise ScenarioError([f"{text_path}: no such scenario file"], text_path) from None
    if found is None:
        names = ", ".join(builtin_names())
        raise ScenarioError(
            [f"{text_path!r} is neither a .toml file nor a built-in scenario ({names})"],
            text_path,
        )
    raw, source = found
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError([f"{text_path}: not UTF-8 text ({exc.reason} at byte {exc.start})"],
                            text_path) from None  # fmt: skip
    return loads_scenario(text, source)


def loads_scenario(text: str, source: str | None = None) -> Scenario:
    """Parse scenario TOML text."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError([f"not valid TOML: {exc}"], source) from None
    return scenario_from_dict(data, source)


# ---------------------------------------------------------------- bounds


def _on_grid(value: float, res: float) -> bool:
    """Is value an integer multiple of res (to 1e-9 relative)?"""
    q = value / res
    return abs(q - round(q)) <= 1e-9 * max(1.0, abs(q))


def _fmt(v: Any) -> str:
    if isinstance(v, tuple):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return f"{v:g}" if isinstance(v, float) else repr(v)


def _check_bounds(s: Scenario) -> list[str]:
    """Every semantic bound of SPEC section 6 (types are already checked)."""
    p: list[str] = []
    w, f, a, sim = s.world, s.formation, s.agents, s.sim
    res = w.resolution
    positive = [
        ("world.resolution", res),
        ("world.size[0]", w.size[0]),
        ("world.size[1]", w.size[1]),
        ("formation.radius", f.radius),
        ("formation.eps_g", f.eps_g),
        ("formation.eps_a", f.eps_a),
        ("agents.speed", a.speed),
        ("agents.detection_radius", a.detection_radius),
        ("agents.rho", a.rho),
        ("agents.eps_w", a.eps_w),
        ("sim.dt", sim.dt),
        ("sim.t_max", sim.t_max),
        ("sim.formation_tol", sim.formation_tol),
        ("sim.deadlock_window", sim.deadlock_window),
    ]
    if sim.hold_time is not None:
        positive.append(("sim.hold_time", sim.hold_time))
    bad = {key for key, v in positive if v <= 0}
    p.extend(f"{key} = {_fmt(v)} must be > 0" for key, v in positive if key in bad)
    grid_ok = not bad & {"world.resolution", "world.size[0]", "world.size[1]"}
    if grid_ok:  # the grid checks divide by the resolution
        _check_world(s, p)
    if not bad & {"agents.speed", "sim.dt"}:
        _check_motion(s, p, grid_ok)
        _check_3d(s, p)
    _check_agents(s, p)
    if s.n_agents >= 2 and not bad & {"agents.rho", "formation.radius", "formation.eps_a"}:
        _check_placement(s, p, grid_ok)
    return p


def _check_world(s: Scenario, p: list[str]) -> None:
    w = s.world
    res = w.resolution
    for k, name in enumerate(("x0", "y0")):
        if not _on_grid(w.origin[k], res):
            p.append(
                f"world.origin[{k}] = {_fmt(w.origin[k])} ({name}) must be a multiple of "
                f"world.resolution = {_fmt(res)}"
            )
    for k, name in enumerate(("L", "W")):
        if not _on_grid(w.size[k], res):
            p.append(
                f"world.size[{k}] = {_fmt(w.size[k])} ({name}) must be a multiple of "
                f"world.resolution = {_fmt(res)}"
            )
    nx, ny = w.shape
    if nx * ny > MAX_CELLS:
        p.append(f"world: {nx} x {ny} = {nx * ny} cells exceeds the limit of {MAX_CELLS}")
    x1, y1 = w.origin[0] + w.size[0], w.origin[1] + w.size[1]
    for k, o in enumerate(s.obstacles):
        key = f"obstacles[{k}]"
        for axis in range(2):
            if not _on_grid(o.corner[axis] - w.origin[axis], res):
                p.append(
                    f"{key}.corner[{axis}] = {_fmt(o.corner[axis])} is off the grid "
                    f"(origin {_fmt(w.origin[axis])} + multiples of {_fmt(res)})"
                )
            if o.size[axis] <= 0:
                p.append(f"{key}.size[{axis}] = {_fmt(o.size[axis])} must be > 0")
            elif not _on_grid(o.size[axis], res):
                p.append(
                    f"{key}.size[{axis}] = {_fmt(o.size[axis])} must be a multiple of "
                    f"world.resolution = {_fmt(res)}"
                )
        ox1, oy1 = o.corner[0] + o.size[0], o.corner[1] + o.size[1]
        if o.corner[0] < w.origin[0] or o.corner[1] < w.origin[1] or ox1 > x1 or oy1 > y1:
            p.append(
                f"{key} = corner {_fmt(o.corner)} size {_fmt(o.size)} extends outside the "
                f"area [{_fmt(w.origin[0])}, {_fmt(x1)}] x [{_fmt(w.origin[1])}, {_fmt(y1)}]"
            )


def _check_agents(s: Scenario, p: list[str]) -> None:
    if s.n_agents < 2:
        p.append(f"agents.starts has {s.n_agents} agent(s); at least 2 are needed")
    if s.n_agents > MAX_AGENTS:
        p.append(f"agents.starts has {s.n_agents} agents; at most {MAX_AGENTS} are supported")


def _check_motion(s: Scenario, p: list[str], grid_ok: bool) -> None:
    f, a, sim = s.formation, s.agents, s.sim
    step = a.speed * sim.dt
    for key, v in (
        ("agents.eps_w", a.eps_w),
        ("formation.eps_g", f.eps_g),
        ("formation.eps_a", f.eps_a),
    ):
        if v > 0 and not step < v:
            p.append(
                f"{key} = {_fmt(v)} must exceed agents.speed * sim.dt = {_fmt(step)} "
                "(SPEC section 6)"
            )
    if 0 < sim.deadlock_window < 10 * sim.dt:
        p.append(
            f"sim.deadlock_window = {_fmt(sim.deadlock_window)} must be at least "
            f"10 * sim.dt = {_fmt(10 * sim.dt)}"
        )
    if sim.t_max > 0 and sim.t_max < sim.dt:
        p.append(f"sim.t_max = {_fmt(sim.t_max)} must be >= sim.dt = {_fmt(sim.dt)}")
    if sim.t_max > 0 and s.steps > MAX_STEPS:
        p.append(f"sim.t_max / sim.dt = {s.steps} steps exceeds the limit of {MAX_STEPS}")
    elif grid_ok and sim.t_max > 0:
        nx, ny = s.world.shape
        need = (s.steps + 1) * s.n_agents * (s.dim * 8 + 1) + s.n_agents * nx * ny * 8
        if need > MAX_BYTES:
            p.append(
                f"the run needs about {need / 2**30:.1f} GiB (trajectory of {s.steps} steps "
                f"and {s.n_agents} maps of {nx} x {ny} cells); the limit is "
                f"{MAX_BYTES / 2**30:.0f} GiB: shorten sim.t_max or coarsen world.resolution"
            )
    if sim.formation_tol >= 1:
        p.append(
            f"sim.formation_tol = {_fmt(sim.formation_tol)} must be < 1 (relative to L_g and l)"
        )
    if grid_ok and a.rho > 0 and s.margin_cells > MAX_MARGIN_CELLS:
        p.append(
            f"agents.rho = {_fmt(a.rho)} is {s.margin_cells} cells; at most "
            f"{MAX_MARGIN_CELLS} cells of world.resolution = {_fmt(s.world.resolution)}"
        )


def _check_3d(s: Scenario, p: list[str]) -> None:
    """Section VI keys: all of them with agents.altitudes, none without."""
    a, f = s.agents, s.formation
    keys = {"agents.climb_speed": a.climb_speed, "formation.altitude": f.altitude,
            "formation.eps_z": f.eps_z}  # fmt: skip
    if a.altitudes is None:
        p.extend(f"{k} = {_fmt(v)} is only meaningful with agents.altitudes (a 3D run)"
                 for k, v in keys.items() if v is not None)  # fmt: skip
        return
    p.extend(f"{k}: missing required key for a 3D run (agents.altitudes is set)"
             for k, v in keys.items() if v is None)  # fmt: skip
    if len(a.altitudes) != len(a.starts):
        p.append(
            f"agents.altitudes has {len(a.altitudes)} values; one per agent "
            f"({len(a.starts)} starts) is needed"
        )
    if a.climb_speed is not None and not 0 < a.climb_speed < a.speed:
        p.append(
            f"agents.climb_speed = {_fmt(a.climb_speed)} must lie in (0, agents.speed = "
            f"{_fmt(a.speed)}) (SPEC section 5)"
        )
    if f.eps_z is not None and f.eps_z <= 0:
        p.append(f"formation.eps_z = {_fmt(f.eps_z)} must be > 0")
    elif (
        f.eps_z is not None and a.climb_speed is not None and not a.climb_speed * s.sim.dt < f.eps_z
    ):
        p.append(
            f"formation.eps_z = {_fmt(f.eps_z)} must exceed agents.climb_speed * sim.dt = "
            f"{_fmt(a.climb_speed * s.sim.dt)}"
        )


def _inside_area(s: Scenario, pt: Vec2) -> bool:
    (x0, y0), (L, W) = s.world.origin, s.world.size
    return x0 <= pt[0] < x0 + L and y0 <= pt[1] < y0 + W


def _cell_rect(s: Scenario, pt: Vec2) -> tuple[float, float, float, float]:
    """World rectangle of the grid cell containing pt."""
    res = s.world.resolution
    (x0, y0) = s.world.origin
    i = math.floor((pt[0] - x0) / res)
    j = math.floor((pt[1] - y0) / res)
    return (x0 + i * res, y0 + j * res, x0 + (i + 1) * res, y0 + (j + 1) * res)


def _rects_meet_open(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
    """Do the interiors of two (xmin, ymin, xmax, ymax) rectangles intersect?"""
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _check_placement(s: Scenario, p: list[str], grid_ok: bool) -> None:
    f = s.formation
    if f.eps_a >= s.side / 2 and s.n_agents >= 2:
        p.append(
            f"formation.eps_a = {_fmt(f.eps_a)} must be < l/2 = {s.side / 2:g} "
            f"(n = {s.n_agents}, l = {s.side:g}) so that l_a = l/2 - eps_a > 0"
        )
    (x0, y0), (L, W) = s.world.origin, s.world.size
    area = f"[{_fmt(x0)}, {_fmt(x0 + L)}) x [{_fmt(y0)}, {_fmt(y0 + W)})"
    tgt = s.target.position
    if not _inside_area(s, tgt):
        p.append(f"target.position = {_fmt(tgt)} lies outside the area {area}")
    elif grid_ok:
        cell = _cell_rect(s, tgt)
        for k, o in enumerate(s.obstacles):
            if _rects_meet_open(cell, o.inflated(0.0)):
                p.append(
                    f"target.position = {_fmt(tgt)} lies inside obstacles[{k}] "
                    f"(corner {_fmt(o.corner)}, size {_fmt(o.size)})"
                )
    rho = s.agents.rho
    for n, start in enumerate(s.agents.starts):
        key = f"agents.starts[{n}]"
        if not _inside_area(s, start):
            p.append(f"{key} = {_fmt(start)} lies outside the area {area}")
            continue
        if not grid_ok:
            continue
        cell = _cell_rect(s, start)
        for k, o in enumerate(s.obstacles):
            box = o.inflated(rho)
            if _rects_meet_open(cell, box):
                p.append(
                    f"{key} = {_fmt(start)} lies inside obstacles[{k}] inflated by "
                    f"agents.rho = {_fmt(rho)} (x in [{box[0]:g}, {box[2]:g}], "
                    f"y in [{box[1]:g}, {box[3]:g}]); its grid cell must be white"
                )


def _warn_obstacles_near_target(s: Scenario) -> None:
    """SPEC R14: obstacles are not avoided inside B(p_g, D); warn when one is there.

    Also warn when the formation circle (with the avoidance band) leaves the area: the
    agents would fly outside Omega_E, where a map marks them on the nearest border cell.
    """
    gx, gy = s.target.position
    (x0, y0), (L, W) = s.world.origin, s.world.size
    reach = s.formation.radius + s.formation.eps_g + s.side / 2
    if min(gx - x0, x0 + L - gx, gy - y0, y0 + W - gy) < reach:
        warnings.warn(
            f"{s.name}: the formation circle L_g + eps_g + l/2 = {reach:g} around the target "
            "reaches outside the area; agents may leave it",
            ScenarioWarning,
            stacklevel=3,
        )
    D = s.switch_radius
    for k, o in enumerate(s.obstacles):
        xmin, ymin, xmax, ymax = o.inflated(s.agents.rho)
        dx = max(xmin - gx, 0.0, gx - xmax)
        dy = max(ymin - gy, 0.0, gy - ymax)
        if math.hypot(dx, dy) <= D:
            warnings.warn(
                f"{s.name}: obstacles[{k}] inflated by rho meets B(p_g, D = {D:g}); "
                "phase 2 does not avoid obstacles (SPEC R14)",
                ScenarioWarning,
                stacklevel=3,
            )


def with_overrides(scenario: Scenario, overrides: dict[str, Any]) -> Scenario:
    """A copy of scenario with dotted keys (e.g. "sim.memory") set, validated again."""
    data = scenario.to_dict()
    problems = []
    for dotted, value in overrides.items():
        section, _, key = dotted.partition(".")
        if not key:
            data[section] = value
        elif isinstance(data.get(section), dict):
            data[section][key] = value
        else:
            problems.append(f"{dotted}: no such table [{section}] to set a key in")
    if problems:
        raise ScenarioError(problems, scenario.name)
    return scenario_from_dict(data, f"{scenario.name} with overrides")
