"""The scenario model: frozen dataclasses and their derived values (SPEC section 1)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from ..errors import ScenarioError
from ..links.comms import Comms, hears
from .checks import _check_bounds
from .planning import Planning
from .reader import dump_toml
from .tables import default_params as _default_params
from .tables import table_to_dict as _table_to_dict
from .warn import warn_scenario

MEMORY_MODES = ("none", "static")  # SPEC R2
REPLAN_POLICIES = ("on-change", "on-conflict")  # SPEC R6
DEADLOCK_MODES = ("off", "detect", "resolve")  # SPEC R8
OBSTACLE_KINDS = ("obstacle", "no-fly")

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
    # [lat, lon, alt]: degrees, degrees, m above the ellipsoid, of the local ENU frame's
    # origin (SPEC R23); None: the area is not placed on the Earth
    geo_origin: tuple[float, ...] | None = field(default=None, metadata=_kind("floats"))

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
    """The target p_g, known to every agent: still (the paper's), or moving at a constant
    velocity or along a path (SPEC R26)."""

    position: Vec2 = field(metadata=_kind("vec2"))  # m: p_g at t = 0
    # m/s: a constant velocity (SPEC R26); None: still, unless a path is given
    velocity: Vec2 | None = field(default=None, metadata=_kind("vec2"))
    # [t, x, y] points (s, m, m), t increasing from > 0: piecewise linear from position at
    # t = 0, held after the last point (SPEC R26); None: still, unless a velocity is given
    path: tuple[tuple[float, float, float], ...] | None = field(
        default=None, metadata=_kind("timed_points"))  # fmt: skip


@dataclass(frozen=True)
class Formation:
    """Circle radius L_g and the bands eps_g (eq. 12) and eps_a (eq. 17)."""

    radius: float = field(metadata=_kind("float"))
    eps_g: float = field(metadata=_kind("float"))
    eps_a: float = field(metadata=_kind("float"))
    altitude: float | None = field(default=None, metadata=_kind("float"))  # z_d, 3D only
    eps_z: float | None = field(default=None, metadata=_kind("float"))  # 3D only
    law: str = field(default="paper", metadata=_kind("slot", slot="law", omit_default=True))
    params: Any = field(default=None, metadata=_kind("params"))  # the law's own keys

    def __post_init__(self) -> None:
        _default_params(self, "law", self.law)


@dataclass(frozen=True)
class Vehicle:
    """The vehicle model that turns each agent's command into motion (SPEC R16) and its
    own keys (the Params of its module in ctrsim.registry.VEHICLES)."""

    model: str = field(default="point", metadata=_kind("slot", slot="vehicle",
                                                       omit_default=True))  # fmt: skip
    params: Any = field(default=None, metadata=_kind("params"))  # the model's own keys
    # [v_min, v_max] (m/s): the airspeed varies within it to hold the speed vbar relative
    # to the frame of the law (SPEC R27); None: the airspeed is vbar always
    airspeed_range: tuple[float, ...] | None = field(default=None, metadata=_kind("floats"))

    def __post_init__(self) -> None:
        _default_params(self, "vehicle", self.model)


@dataclass(frozen=True)
class Sensing:
    """Imperfect sensing (SPEC R22): Gaussian sigmas (m, per axis and step) on the other
    agents' positions as sensed and on an agent's estimate of its own, and the per-step
    probabilities of missing an obstacle cell within r_d and of missing a sensed agent."""

    position_noise: float = field(default=0.0, metadata=_kind("float", omit_default=True))
    own_position_noise: float = field(default=0.0, metadata=_kind("float", omit_default=True))
    miss_probability: float = field(default=0.0, metadata=_kind("float", omit_default=True))
    agent_miss_probability: float = field(default=0.0,
                                          metadata=_kind("float", omit_default=True))  # fmt: skip


@dataclass(frozen=True)
class Wind:
    """A constant wind (m/s, SPEC R18) and the sigma of per-step Gaussian gusts (m/s)."""

    velocity: Vec2 = field(default=(0.0, 0.0), metadata=_kind("vec2", omit_default=True))
    gust: float = field(default=0.0, metadata=_kind("float", omit_default=True))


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
    headings: tuple[float, ...] | None = field(default=None, metadata=_kind("floats"))  # deg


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
    record_every: int = field(default=1, metadata=_kind("integer", omit_default=True))
    seed: int = field(default=0, metadata=_kind("integer", omit_default=True))  # gusts


# the tables a file may leave out (and a sweep vary whole), and the class of each
OPTIONAL_TABLES: dict[str, type] = {"vehicle": Vehicle, "wind": Wind, "sensing": Sensing,
                                     "planning": Planning, "comms": Comms}  # fmt: skip


@dataclass(frozen=True)
class Scenario:
    """A whole scenario as read from its TOML file; derived values are properties.

    Frozen: :func:`ctrsim.scenario.with_overrides` makes a changed copy. Every key of
    every table is in the documentation's scenario key reference.

    Attributes
    ----------
    name, description : str
    world, target, formation, agents, sim : World, Target, Formation, Agents, Sim
        The required tables.
    obstacles : tuple of Obstacle
        The ``[[obstacles]]`` tables (geographic ones already turned into rectangles).
    vehicle, wind, sensing, planning, comms : Vehicle, Wind, Sensing, Planning, Comms
        The optional tables, at their defaults when the file leaves them out.

    Examples
    --------
    >>> import ctrsim
    >>> s = ctrsim.load_scenario("ring-6")
    >>> s.n_agents, round(s.side, 9), round(s.l_a, 9)  # n; l = 2 L_g sin(pi/n), l_a (m)
    (6, 15.0, 5.5)
    >>> round(s.switch_radius, 9)  # D = 2 l + L_g (m)
    45.0
    >>> round(s.hold_time, 3)  # one revolution, 2 pi L_g / vbar (s)
    94.248
    >>> ctrsim.loads_scenario(s.to_toml()) == s
    True
    """

    name: str
    world: World
    target: Target
    formation: Formation
    agents: Agents
    sim: Sim
    obstacles: tuple[Obstacle, ...] = ()
    description: str = ""
    vehicle: Vehicle = field(default_factory=Vehicle)  # built when used: its Params need
    # the registry (and so numba), which importing this module does not load
    wind: Wind = Wind()
    sensing: Sensing = Sensing()
    planning: Planning = field(default_factory=Planning)
    comms: Comms = field(default_factory=Comms)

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
        return tuple((*p, z) for p, z in zip(self.agents.starts, self.agents.altitudes,
                                             strict=False))  # fmt: skip

    @property
    def side(self) -> float:
        """Polygon side l = 2 L_g sin(pi/n) (sqrt(3) L_g for n = 3)."""
        return 2.0 * self.formation.radius * math.sin(math.pi / self.n_agents)

    @property
    def l_a(self) -> float:
        """Avoidance distance l_a = l/2 - eps_a (so that l_a + eps_a = l/2)."""
        return self.side / 2.0 - self.formation.eps_a

    @property
    def safe_distance(self) -> float:
        """l_a - eps_a (m): the least distance the formation keeps between agents (Lemma
        2 (i)); the safety figures, the env's proximity penalty and the starts' check
        hold every run to it."""
        return self.l_a - self.formation.eps_a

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
    def law_slot(self) -> Any:
        """The module of formation.law (ctrsim.registry.LAWS)."""
        from ..registry import module  # numba: only once a scenario is built

        return module("law", self.formation.law)

    @property
    def vehicle_slot(self) -> Any:
        """The module of vehicle.model (ctrsim.registry.VEHICLES)."""
        from ..registry import module

        return module("vehicle", self.vehicle.model)

    @property
    def target_slot(self) -> Any:
        """The target's motion (ctrsim.registry.TARGETS): still (the paper's) unless
        target.velocity or target.path is given (SPEC R26)."""
        from ..registry import module

        return module("target", "moving" if self.moving_target else "still")

    @property
    def moving_target(self) -> bool:
        """target.velocity or target.path is given (SPEC R26); known without numba."""
        return self.target.velocity is not None or self.target.path is not None

    @property
    def link_slot(self) -> Any:
        """The agents' link (ctrsim.registry.LINKS): the radio of SPEC R29 when a [comms]
        key is given, else the paper's perfect link."""
        from ..registry import module

        return module("link", "radio" if hears(self) else "perfect")

    def has(self, capability: str) -> bool:
        """Whether one of the scenario's slot modules (its law, vehicle model, target
        motion, link) has capability (a name of ctrsim.registry.CAPABILITIES)."""
        slots = (self.law_slot, self.vehicle_slot, self.target_slot, self.link_slot)
        return any(capability in slot.CAPABILITIES for slot in slots)

    @property
    def min_turn_radius(self) -> float:
        """R_min (m) of the vehicle model (0: it turns at once; SPEC R16)."""
        return self.vehicle_slot.min_turn_radius(self)

    @property
    def max_turn_rate(self) -> float:
        """omega_max = vbar / R_min (rad/s); inf for a model that turns at once."""
        r_min = self.min_turn_radius
        return self.agents.speed / r_min if r_min > 0 else math.inf

    @property
    def initial_headings(self) -> tuple[float, ...] | None:
        """agents.headings in radians, wrapped into (-pi, pi] (None when not given)."""
        given = self.agents.headings
        if given is None:
            return None
        return tuple(math.radians(h - 360.0 * math.ceil((h - 180.0) / 360.0)) for h in given)

    @property
    def noisy(self) -> bool:
        """Any of R22's imperfections on: the engine then draws its noise (sim.seed)."""
        n = self.sensing
        return (n.position_noise, n.own_position_noise, n.miss_probability,
                n.agent_miss_probability) != (0.0, 0.0, 0.0, 0.0)  # fmt: skip

    @property
    def records_turn_rate(self) -> bool:
        """Each agent's turn rate is recorded (a vehicle with a turn-rate state, R16)."""
        return self.has("records_turn_rate")

    @property
    def spacing(self) -> str:
        """How the slots are spaced: "angle" (SPEC R11) or "time" (R28)."""
        return getattr(self.formation.params, "spacing", "angle")

    @property
    def has_airspeed_band(self) -> bool:
        """The airspeed varies within vehicle.airspeed_range (SPEC R27), and is recorded."""
        return self.vehicle.airspeed_range is not None

    @property
    def records_estimate(self) -> bool:
        """Each agent's own position estimate is recorded (own_position_noise > 0, R22)."""
        return self.sensing.own_position_noise > 0

    @property
    def calm(self) -> bool:
        """No wind, no gusts, a target that never moves relative to the air and no airspeed
        band: the point model's velocity is its command (SPEC R16, R26, R27)."""
        from .vehicle_checks import effective_wind  # the target's track: the registry's

        return self.wind.gust == 0.0 and not self.has_airspeed_band and effective_wind(self) == 0

    @property
    def waypoint_reach(self) -> float:
        """A waypoint counts reached within this (m): eps_w, for a fixed-wing
        max(eps_w, R_min) (SPEC R18b)."""
        return max(self.agents.eps_w, self.min_turn_radius)

    @property
    def sensing_reach(self) -> float:
        """r_d as the maps sense static obstacles with it (m, in the plane) and a view draws
        it: r_d, or a distance past which no cell can be when that is less (the same
        sensing, no overflow in the window's cell arithmetic); agents: r_d, in space."""
        (L, W), res = self.world.size, self.world.resolution
        far = math.hypot(L, W) + 2.0 * (self.switch_radius + self.formation.radius) + res
        return float(min(self.agents.detection_radius, far))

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
            warn_scenario(self)
        return self

    def to_dict(self) -> dict[str, Any]:
        """The scenario as plain TOML-ready data (optional keys at their value omitted if None)."""
        out: dict[str, Any] = {"name": self.name, "description": self.description}
        for section in ("world", "target", "formation", "agents", "sim"):
            out[section] = _table_to_dict(getattr(self, section))
        tables = {key: _table_to_dict(getattr(self, key)) for key in OPTIONAL_TABLES}
        out |= {key: table for key, table in tables.items() if table}  # left out when empty
        if self.obstacles:
            out["obstacles"] = [_table_to_dict(o) for o in self.obstacles]
        return out

    def to_toml(self) -> str:
        """Serialise to TOML text that load_scenario reads back to an equal Scenario."""
        return dump_toml(self.to_dict())
