"""Validation of the optional tables: the vehicle model, its airspeed band and the wind
(SPEC R16-R18b, R27), with the warnings for a circle the fixed-wing cannot fly in the
wind and a band the wind leaves, and imperfect
sensing (R22), and the area's place on the Earth (R23)."""

from __future__ import annotations

import math
import warnings
from typing import TYPE_CHECKING

from ..errors import ScenarioWarning
from ..targets import strongest_effective_wind
from ..values import fmt_value as _fmt

if TYPE_CHECKING:
    from .model import Scenario


def check_vehicle(s: Scenario, p: list[str]) -> None:
    """The vehicle model's own bounds (ctrsim.registry), those of the [wind] table, and
    agents.headings."""
    w = s.wind
    own = s.vehicle_slot.check(s)
    p.extend(own or settling_problems(s))
    speed = math.hypot(*w.velocity)
    if s.agents.speed > 0 and not speed < s.agents.speed:
        p.append(
            f"wind.velocity = [{_fmt(w.velocity[0])}, {_fmt(w.velocity[1])}] has a speed of "
            f"{speed:g} m/s; it must be < agents.speed = {_fmt(s.agents.speed)} (SPEC R18: "
            "an agent flying against it could not make headway)"
        )
    if not 0 <= w.gust < s.agents.speed - speed:
        p.append(f"wind.gust = {_fmt(w.gust)} must lie in [0, agents.speed - |wind.velocity| "
                 f"= {_fmt(s.agents.speed - speed)}) (the sigma of the gusts, m/s; SPEC R18: a "
                 "gust of one sigma against an agent must leave it headway)")  # fmt: skip
    band = s.vehicle.airspeed_range
    if band is not None and len(band) != 2:
        p.append(f"vehicle.airspeed_range = {_fmt(band)} must be [v_min, v_max] (m/s, SPEC R27)")
    elif band is not None and not 0 < band[0] <= s.agents.speed <= band[1]:
        p.append(f"vehicle.airspeed_range = {_fmt(band)} must hold 0 < v_min <= agents.speed = "
                 f"{_fmt(s.agents.speed)} <= v_max (m/s, SPEC R27)")  # fmt: skip
    headings = s.agents.headings
    if headings is not None and not s.has("turn_rate_state"):
        from ..registry import VEHICLES

        which = " or ".join(f'vehicle.model = "{m.NAME}"' for m in VEHICLES
                            if "turn_rate_state" in m.CAPABILITIES)  # fmt: skip
        p.append(f"agents.headings is only meaningful with {which} (a {s.vehicle.model} "
                 "vehicle turns at once)")  # fmt: skip
    elif headings is not None and len(headings) != s.n_agents:
        p.append(f"agents.headings has {len(headings)} values; one per agent "
                 f"({s.n_agents} starts) is needed")  # fmt: skip


def effective_wind(s: Scenario) -> float:
    """The strongest effective wind |w - v_T| (m/s) of the run (SPEC R26): |w| for a still
    target."""
    return strongest_effective_wind(s.target_slot.track(s), s.wind.velocity)


def warn_band(s: Scenario) -> None:
    """SPEC R27: warn when vbar +- |w_eff| leaves the airspeed band (it will saturate)."""
    band, need = s.vehicle.airspeed_range, effective_wind(s)
    if (
        band is not None
        and not band[0] <= s.agents.speed - need <= s.agents.speed + need <= band[1]
    ):
        warnings.warn(
            f"{s.name}: vehicle.airspeed_range = {_fmt(band)} does not hold agents.speed +- "
            f"|w_eff| = {s.agents.speed - need:g} .. {s.agents.speed + need:g} m/s (SPEC R27): "
            "the airspeed will saturate and the speed along the track fall short",
            ScenarioWarning,
            stacklevel=3,
        )


def circle_turn_rate(s: Scenario) -> float:
    """The largest turn rate (rad/s) a steady circle of radius r needs in the wind:
    (vbar + |w|)^2 / (vbar r), where the ground track runs downwind (SPEC R18b; the
    derivation is in docs/model/vehicles.md, "Fixed-wing aircraft and wind"), for the smallest
    circle a follower flies; about a moving target the strongest effective wind |w - v_T|
    (R26) takes w's place."""
    speed, wind = s.agents.speed, effective_wind(s)
    return (speed + wind) ** 2 / (speed * smallest_circle(s))


def smallest_circle(s: Scenario) -> float:
    """The tightest circle a follower flies (m), by the formation law."""
    return s.law_slot.smallest_circle(s)


def warn_wind_circle(s: Scenario) -> None:
    """Warn when a fixed-wing cannot hold C(p_g, L_g) in the wind: it needs more than
    omega_max downwind."""
    if s.has("turn_rate_state") and circle_turn_rate(s) > s.max_turn_rate:
        warnings.warn(
            f"{s.name}: a steady circle of radius {smallest_circle(s):g} m in a wind of "
            f"{effective_wind(s):g} m/s needs up to {circle_turn_rate(s):.4g} rad/s "
            f"downwind, more than omega_max = {s.max_turn_rate:.4g} rad/s (SPEC R18b): the "
            "formation will not hold there",
            ScenarioWarning,
            stacklevel=3,
        )


def check_sensing(s: Scenario, p: list[str]) -> None:
    """R22: sigmas in [0, the area's diagonal) (m: an error beyond the area places a
    position anywhere, and 1e308 overflowed the draws to inf), probabilities in [0, 1)
    (a sensor that always misses senses nothing: the scheme's premise is gone)."""
    n = s.sensing
    diagonal = math.hypot(*s.world.size)
    for key in ("position_noise", "own_position_noise"):
        value = getattr(n, key)
        if not 0 <= value < diagonal:
            p.append(f"sensing.{key} = {_fmt(value)} must lie in [0, {diagonal:.6g}) (a "
                     "sigma, m, below the area's diagonal)")  # fmt: skip
    for key in ("miss_probability", "agent_miss_probability"):
        value = getattr(n, key)
        if not 0 <= value < 1:
            p.append(f"sensing.{key} = {_fmt(value)} must lie in [0, 1) (a probability "
                     "per step)")  # fmt: skip
    if not p:
        p += _sensing_safety(s)


def settling_problems(s: Scenario) -> list[str]:
    """A turn-limited vehicle's heading loop settles within r_d - rho: v (1 / k_psi +
    tau) (m; a first-order loop's time constant and the turn lag, flown at the fastest
    ground speed v; k_psi the vehicle model's kernel value heading_gain). Beyond it the
    vehicle flies on past any obstacle it senses before it turns at all (a gain of 1e-6
    or a lag of 1e6 s validated and flew 633 steps through an obstacle)."""
    gain = s.vehicle_slot.kernel_values(s).get("heading_gain")
    if not s.has("turn_rate_state") or not gain:
        return []
    lag = getattr(s.vehicle.params, "turn_time_constant", None) or 0.0
    settling = fastest_ground_speed(s) * (1.0 / gain + lag)
    reach = s.agents.detection_radius - s.agents.rho
    if settling <= reach:
        return []
    return [f"vehicle: the heading loop settles over v (1 / heading_gain + "
            f"turn_time_constant) = {settling:.4g} m at the fastest ground speed v, beyond "
            f"agents.detection_radius - agents.rho = {reach:.4g} m: the vehicle would fly "
            "past what it senses before turning (raise vehicle.heading_gain or shorten "
            "vehicle.turn_time_constant)"]  # fmt: skip


def fastest_ground_speed(s: Scenario) -> float:
    """The fastest an agent goes over the ground (m/s): the largest airspeed (SPEC R27),
    the mean wind and three gust sigmas (R18)."""
    band = s.vehicle.airspeed_range
    airspeed = band[1] if band else s.agents.speed
    return airspeed + math.hypot(*s.wind.velocity) + 3.0 * s.wind.gust


MISSED_FOR_GOOD = 1e-3  # the largest chance that a cell is missed all the way in (R22)


def _sensing_safety(s: Scenario) -> list[str]:
    """What the scheme survives of R22's errors (m, steps). An obstacle cell comes into
    reach at r_d and the agent can be at its margin after N = (r_d - rho) / (v dt)
    steps, v the fastest ground speed (fastest_ground_speed): missed in every one of
    them (miss_probability^N) above MISSED_FOR_GOOD, the plan runs through it. An own
    position off by more than rho (one sigma) puts the vehicle past the margin in a
    third of the steps whatever it plans; another agent's off by more than l_a - eps_a
    (one sigma) leaves the avoidance nothing to keep (each of these validated and flew
    through obstacles, or pairs within 0.02 m)."""
    n, a, p = s.sensing, s.agents, []
    travel = fastest_ground_speed(s) * s.sim.dt
    ratio = (a.detection_radius - a.rho) / travel if travel > 0 else math.inf
    steps = max(1, math.floor(ratio)) if math.isfinite(ratio) else 0  # 0: endless, never all missed
    if steps and n.miss_probability > 0 and n.miss_probability**steps > MISSED_FOR_GOOD:
        most = MISSED_FOR_GOOD ** (1.0 / steps)
        p.append(f"sensing.miss_probability = {_fmt(n.miss_probability)} must be at most "
                 f"{most:.4g}: a cell missed in all {steps} steps from agents.detection_radius "
                 f"to its margin (probability above {MISSED_FOR_GOOD:g}) is planned "
                 "through (SPEC R22)")  # fmt: skip
    if n.own_position_noise > a.rho:
        p.append(f"sensing.own_position_noise = {_fmt(n.own_position_noise)} must be at most "
                 f"agents.rho = {_fmt(a.rho)} m: an own position off by more than the margin "
                 "puts the vehicle past it whatever it plans (SPEC R22)")  # fmt: skip
    safe = s.l_a - s.formation.eps_a if n.position_noise > 0 and s.n_agents >= 2 else math.inf
    if n.position_noise > safe:
        p.append(f"sensing.position_noise = {_fmt(n.position_noise)} must be at most l_a - "
                 f"eps_a = {safe:.4g} m: another agent sensed off by more than the distance "
                 "kept leaves the avoidance nothing to keep (SPEC R22)")  # fmt: skip
    return p


def origin_problems(g: tuple[float, ...], key: str) -> list[str]:
    """The problems of a geodetic origin g given as key: [lat, lon, alt] with lat in
    [-90, 90] and lon in [-180, 180] degrees (alt: m above the ellipsoid)."""
    if len(g) != 3:
        return [f"{key} = {_fmt(g)} must be [lat, lon, alt] (3 numbers: degrees, degrees, "
                "m above the ellipsoid)"]  # fmt: skip
    p = []
    if not -90.0 <= g[0] <= 90.0:
        p.append(f"{key}[0] = {_fmt(g[0])} (the latitude) must lie in [-90, 90]")
    if not -180.0 <= g[1] <= 180.0:
        p.append(f"{key}[1] = {_fmt(g[1])} (the longitude) must lie in [-180, 180]")
    return p


def check_geo_origin(s: Scenario, p: list[str]) -> None:
    """R23: world.geo_origin, if given, is a geodetic origin (origin_problems)."""
    if s.world.geo_origin is not None:
        p += origin_problems(s.world.geo_origin, "world.geo_origin")
