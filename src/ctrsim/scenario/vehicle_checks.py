"""Validation of the optional tables: the vehicle model and the wind (SPEC R16-R18b),
with the warning for a circle the fixed-wing cannot fly in the wind, and imperfect
sensing (R22), and the area's place on the Earth (R23)."""

from __future__ import annotations

import math
import warnings
from typing import TYPE_CHECKING

from ..errors import ScenarioWarning
from .reader import fmt_value as _fmt

if TYPE_CHECKING:
    from .model import Scenario

FIXED_WING_KEYS = ("min_turn_radius", "max_bank", "heading_gain", "turn_time_constant")


def check_vehicle(s: Scenario, p: list[str]) -> None:
    """Every bound of the [vehicle] and [wind] tables and of agents.headings."""
    v, w = s.vehicle, s.wind
    given = [k for k in FIXED_WING_KEYS if getattr(v, k) is not None]
    if not s.fixed_wing:
        p.extend(f'vehicle.{k} = {_fmt(getattr(v, k))} is only meaningful with vehicle.model = '
                 '"fixed-wing"' for k in given)  # fmt: skip
    else:
        _check_fixed_wing(s, p)
    speed = math.hypot(*w.velocity)
    if s.agents.speed > 0 and not speed < s.agents.speed:
        p.append(
            f"wind.velocity = [{_fmt(w.velocity[0])}, {_fmt(w.velocity[1])}] has a speed of "
            f"{speed:g} m/s; it must be < agents.speed = {_fmt(s.agents.speed)} (SPEC R18: "
            "an agent flying against it could not make headway)"
        )
    if w.gust < 0:
        p.append(f"wind.gust = {_fmt(w.gust)} must be >= 0 (the sigma of the gusts, m/s)")
    headings = s.agents.headings
    if headings is not None and not s.fixed_wing:
        p.append('agents.headings is only meaningful with vehicle.model = "fixed-wing" (the '
                 "point model turns at once)")  # fmt: skip
    elif headings is not None and len(headings) != s.n_agents:
        p.append(f"agents.headings has {len(headings)} values; one per agent "
                 f"({s.n_agents} starts) is needed")  # fmt: skip


def _check_fixed_wing(s: Scenario, p: list[str]) -> None:
    v = s.vehicle
    if (v.min_turn_radius is None) == (v.max_bank is None):
        p.append("vehicle: exactly one of min_turn_radius (m) and max_bank (degrees) is "
                 "needed for a fixed-wing (SPEC R16)")  # fmt: skip
        return
    if v.min_turn_radius is not None and not v.min_turn_radius > 0:
        p.append(f"vehicle.min_turn_radius = {_fmt(v.min_turn_radius)} must be > 0")
        return
    if v.max_bank is not None and not 0 < v.max_bank < 90:
        p.append(f"vehicle.max_bank = {_fmt(v.max_bank)} must lie in (0, 90) degrees")
        return
    turn = s.max_turn_rate * s.sim.dt
    if not turn <= math.pi / 2:
        p.append(
            f"vehicle: omega_max * sim.dt = {turn:.3g} rad (R_min = {s.min_turn_radius:.3g} m) "
            "must be at most pi/2: a step would turn the heading by more than a quarter turn "
            "(shrink sim.dt or widen the turn)"
        )
        return
    if v.heading_gain is not None and not v.heading_gain > 0:
        p.append(f"vehicle.heading_gain = {_fmt(v.heading_gain)} must be > 0 (k_psi, 1/s)")
    if v.turn_time_constant is not None and not v.turn_time_constant >= 0:
        p.append(f"vehicle.turn_time_constant = {_fmt(v.turn_time_constant)} must be >= 0 "
                 "(tau, s)")  # fmt: skip
    r_min, f = s.min_turn_radius, s.formation
    if f.radius > 0 and not f.radius > r_min:
        p.append(
            f"formation.radius = {_fmt(f.radius)} must exceed the minimum turn radius R_min "
            f"= {r_min:g} m: a circle tighter than the tightest turn cannot be flown "
            "(SPEC R18b)"
        )
    elif f.law == "phase-lock" and not f.radius - s.max_radius_offset > r_min:
        p.append(
            f"formation.max_radius_offset = {_fmt(s.max_radius_offset)} leaves a smallest "
            f"circle of {f.radius - s.max_radius_offset:g} m, not above R_min = {r_min:g} m "
            "(SPEC R20)"
        )


def circle_turn_rate(s: Scenario) -> float:
    """The largest turn rate (rad/s) a steady circle of radius r needs in the wind:
    (vbar + |w|)^2 / (vbar r), where the ground track runs downwind (SPEC R18b; the
    derivation is in docs/model/vehicles.md, "Fixed-wing aircraft and wind"), for the smallest
    circle a follower flies."""
    speed, wind = s.agents.speed, math.hypot(*s.wind.velocity)
    return (speed + wind) ** 2 / (speed * smallest_circle(s))


def smallest_circle(s: Scenario) -> float:
    """The tightest circle a follower flies (m): L_g, or L_g - u_max with phase-lock."""
    f = s.formation
    return f.radius - s.max_radius_offset if f.law == "phase-lock" else f.radius


def warn_wind_circle(s: Scenario) -> None:
    """Warn when a fixed-wing cannot hold C(p_g, L_g) in the wind: it needs more than
    omega_max downwind."""
    if s.fixed_wing and circle_turn_rate(s) > s.max_turn_rate:
        warnings.warn(
            f"{s.name}: a steady circle of radius {smallest_circle(s):g} m in a wind of "
            f"{math.hypot(*s.wind.velocity):g} m/s needs up to {circle_turn_rate(s):.4g} rad/s "
            f"downwind, more than omega_max = {s.max_turn_rate:.4g} rad/s (SPEC R18b): the "
            "formation will not hold there",
            ScenarioWarning,
            stacklevel=3,
        )


def check_sensing(s: Scenario, p: list[str]) -> None:
    """R22: sigmas >= 0 (m), probabilities in [0, 1) (a sensor that always misses senses
    nothing: the scheme's premise is gone)."""
    n = s.sensing
    for key in ("position_noise", "own_position_noise"):
        value = getattr(n, key)
        if value < 0:
            p.append(f"sensing.{key} = {_fmt(value)} must be >= 0 (a sigma, m)")
    for key in ("miss_probability", "agent_miss_probability"):
        value = getattr(n, key)
        if not 0 <= value < 1:
            p.append(f"sensing.{key} = {_fmt(value)} must lie in [0, 1) (a probability "
                     "per step)")  # fmt: skip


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
