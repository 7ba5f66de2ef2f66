"""The fixed-wing model, SPEC R16 "fixed-wing": constant airspeed, a turn rate limited to
omega_max = vbar / R_min and following its command through a first-order lag, the arc
integrated exactly, the heading correcting for the wind (R17).

A slot of ctrsim.registry.VEHICLES (vehicle.model = "fixed-wing").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from numba import njit

from ..values import fmt_value, param
from .kernels import displace, fixed_wing_kernel, heading_kernel, turn_command_kernel

if TYPE_CHECKING:
    from ..scenario import Scenario

NAME = "fixed-wing"
CAPABILITIES = frozenset(
    {"turn_rate_state", "records_turn_rate", "turn_rate_action", "passes_waypoints",
     "forward_only"})  # fmt: skip
KERNEL_FIELDS = {"heading_gain": 0.0, "lag": 0.0}  # k_psi (1/s), exp(-dt / tau)
G = 9.80665  # m/s^2, for vehicle.max_bank (SPEC R16)


@dataclass(frozen=True)
class Params:
    """The turn limit (exactly one of R_min and the bank angle), the heading gain k_psi
    and the turn lag tau (SPEC R16-R17)."""

    min_turn_radius: float | None = field(default=None, metadata=param(
        "float", "m", "R_min, the tightest turn: omega_max = vbar / R_min (or "
        "max_bank)"))  # fmt: skip
    max_bank: float | None = field(default=None, metadata=param(
        "float", "degree", "phi_max in (0, 90): R_min = vbar^2 / (g tan phi_max), g = 9.80665 "
        "(or min_turn_radius)"))  # fmt: skip
    heading_gain: float | None = field(default=None, metadata=param(
        "float", "1/s", "k_psi of the heading controller; default 4 omega_max / pi (SPEC "
        "R17)"))  # fmt: skip
    turn_time_constant: float | None = field(default=None, metadata=param(
        "float", "s", "tau of the turn rate's first-order lag; default 0, none (SPEC "
        "R16)"))  # fmt: skip


def min_turn_radius(s: Scenario) -> float:
    """R_min (m): vehicle.min_turn_radius, or vbar^2 / (g tan phi_max) from
    vehicle.max_bank; nan while the keys are not valid (check says why)."""
    own = s.vehicle.params
    if own.min_turn_radius is not None:
        return own.min_turn_radius
    if own.max_bank is None or not 0 < own.max_bank < 90:
        return math.nan
    tangent = math.tan(math.radians(own.max_bank))
    return s.agents.speed**2 / (G * tangent) if tangent > 0 else math.nan


def heading_gain(s: Scenario) -> float:
    """k_psi (1/s, SPEC R17): vehicle.heading_gain, by default 4 omega_max / pi."""
    gain = s.vehicle.params.heading_gain
    return gain if gain is not None else 4.0 * s.max_turn_rate / math.pi


def turn_lag(s: Scenario) -> float:
    """exp(-dt / tau) of the turn lag (SPEC R16); 0 without one (tau 0 or not given: the
    turn rate follows its command at once)."""
    tau = s.vehicle.params.turn_time_constant
    return math.exp(-s.sim.dt / tau) if tau else 0.0


def kernel_values(s: Scenario) -> dict[str, float]:
    """The kernel's scalars: heading_gain = k_psi, lag = exp(-dt / tau)."""
    return {"heading_gain": float(heading_gain(s)), "lag": float(turn_lag(s))}


def turn_command(s: Scenario, psi: float, cx: float, cy: float, feed: float = 0.0) -> float:
    """The turn rate (rad/s) the heading controller commands at heading psi (rad; nan:
    none yet) for the planar command (cx, cy) (m/s) in the mean wind (SPEC R17), with the
    law's feed-forward turn rate feed (rad/s, SPEC R25), before the turn lag: what
    fixed_wing_kernel commands from the same inputs."""
    airspeed = math.hypot(cx, cy)
    (wx, wy) = s.wind.velocity
    psi_d = heading_kernel(cx / airspeed, cy / airspeed, airspeed, wx, wy)
    psi = psi if psi == psi else psi_d  # no heading yet: its first desired one (R16)
    return turn_command_kernel(psi, psi_d, heading_gain(s), s.max_turn_rate, feed)


def check(s: Scenario) -> list[str]:
    """Exactly one of R_min and the bank, each in its range; a step turns at most a
    quarter turn; k_psi > 0, tau >= 0; a circle of radius L_g wider than R_min (R18b)."""
    v, p = s.vehicle.params, []
    if (v.min_turn_radius is None) == (v.max_bank is None):
        return ["vehicle: exactly one of min_turn_radius (m) and max_bank (degrees) is "
                "needed for a fixed-wing (SPEC R16)"]  # fmt: skip
    if v.min_turn_radius is not None and not v.min_turn_radius > 0:
        return [f"vehicle.min_turn_radius = {fmt_value(v.min_turn_radius)} must be > 0"]
    if v.max_bank is not None and not 0 < v.max_bank < 90:
        return [f"vehicle.max_bank = {fmt_value(v.max_bank)} must lie in (0, 90) degrees"]
    if not math.isfinite(s.min_turn_radius):
        return [f"vehicle.max_bank = {fmt_value(v.max_bank)} degrees is too small to turn: "
                "R_min = vbar^2 / (g tan max_bank) is not a finite number of metres"]  # fmt: skip
    turn = s.max_turn_rate * s.sim.dt
    if not turn <= math.pi / 2:
        return [
            f"vehicle: omega_max * sim.dt = {turn:.3g} rad (R_min = {s.min_turn_radius:.3g} m) "
            "must be at most pi/2: a step would turn the heading by more than a quarter turn "
            "(shrink sim.dt or widen the turn)"
        ]
    if v.heading_gain is not None and not v.heading_gain > 0:
        p.append(f"vehicle.heading_gain = {fmt_value(v.heading_gain)} must be > 0 (k_psi, 1/s)")
    if v.turn_time_constant is not None and not v.turn_time_constant >= 0:
        p.append(f"vehicle.turn_time_constant = {fmt_value(v.turn_time_constant)} must be >= 0 "
                 "(tau, s)")  # fmt: skip
    r_min, radius = s.min_turn_radius, s.formation.radius
    if radius > 0 and not radius > r_min:
        p.append(
            f"formation.radius = {fmt_value(radius)} must exceed the minimum turn radius R_min "
            f"= {r_min:g} m: a circle tighter than the tightest turn cannot be flown "
            "(SPEC R18b)"
        )
    return p


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def move(p, command, params, psi, omega, blow, nxt, heading_row, turn_row, forced, frame,
         feed):  # fmt: skip
    """One step for every agent: the positions after dt into nxt (n, dim) from p and the
    commands (n, dim, m/s; in 3D the climb is the command's); the heading (rad) at the
    step's start into heading_row, the turn rate flown (rad/s) into turn_row, and the
    state psi, omega (n,) moved on; forced (n, rad/s): turn-rate commands, nan for none;
    frame (n, 2, m/s): the wind each heading corrects for (R17, R26); feed (n, rad/s):
    the laws' feed-forward turn rates (R25)."""
    dt = params.dt
    for i in range(p.shape[0]):
        dx, dy, flown, rate, after = fixed_wing_kernel(
            command[i, 0], command[i, 1], psi[i], omega[i], frame[i, 0], frame[i, 1],
            params.wind_x + blow[i, 0], params.wind_y + blow[i, 1], params.heading_gain,
            params.omega_max, params.lag, dt, forced[i], feed[i])  # fmt: skip
        displace(p, nxt, i, dx, dy, command, dt)
        heading_row[i] = flown
        turn_row[i] = rate
        psi[i] = after
        omega[i] = rate
