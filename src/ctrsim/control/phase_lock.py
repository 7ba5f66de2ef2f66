"""The phase-lock formation law (SPEC R20): followers catch their slots by flying a
slightly smaller or larger circle at the same speed, so the phase error decays
exponentially (at about vbar k_phi / L_g^2) instead of like 1 / t.

Leader: the paper's (10)-(14). Follower of rank k: its phase error
e_k = wrap(theta_k - theta*_k) about p_g (positive: ahead, counter-clockwise), its
circle r_k = L_g + clip(k_phi e_k, -u_max, u_max), the leader's circling direction v_c
of (10)-(14) about C(p_g, r_k), and the paper's avoidance blend
v_p = sigma_k v_a + (1 - sigma_k) v_c (R12). In 3D avoidance has priority:
h = normalise(sigma v_a + (1 - sigma) (sigma_z v_t + (1 - sigma_z) v_c)) (SPEC R5-3D).

With formation.spacing = "time" (SPEC R28) the slots and the phase error are time
phases along the circle flown in the effective wind (ctrsim.control.time_phase):
e_k = 2 pi wrap_half(tau(theta_k) - tau*_k), tau*_k = tau_1 - (k - 1) / n.

A slot of ctrsim.registry.LAWS (formation.law = "phase-lock").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..angles import wrap_kernel
from ..values import fmt_value, param
from .altitude import altitude_kernel, climb_kernel
from .formation import GUARD, avoidance_kernel, leader_kernel
from .ranks import lower_ranked
from .time_phase import time_phase_kernel, wrap_half_kernel

if TYPE_CHECKING:
    from ..scenario import Scenario

NAME = "phase-lock"
CAPABILITIES: frozenset[str] = frozenset()
# k_phi (m/rad), u_max (m), slots by time phase (SPEC R28)
KERNEL_FIELDS = {"phase_gain": 0.0, "max_offset": 0.0, "time_spacing": False}
SPACINGS = ("angle", "time")  # formation.spacing: SPEC R11's angles, or R28's time phases


@dataclass(frozen=True)
class Params:
    """The follower's phase gain k_phi and the bound u_max of its radius offset (SPEC
    R20), by default 0.1 L_g^2 and 0.45 L_g (10 m/rad and 4.5 m at L_g = 10, where the
    project's sweep chose them: the gains scale with L_g^2)."""

    phase_gain: float | None = field(default=None, metadata=param(
        "float", "m/rad", "k_phi: radius offset per radian of phase error; default "
        "0.1 L_g^2 (SPEC R20)"))  # fmt: skip
    max_radius_offset: float | None = field(default=None, metadata=param(
        "float", "m", "u_max: the follower's circle stays within L_g +- u_max; default "
        "0.45 L_g, at most L_g / 2 (SPEC R20)"))  # fmt: skip
    spacing: str = field(default="angle", metadata=param(
        "choice", "", "slots spaced by angle (SPEC R11) or by time along the circle flown "
        "in the effective wind (R28)", choices=SPACINGS, omit_default=True))  # fmt: skip


def gains(s: Scenario) -> tuple[float, float]:
    """(k_phi in m/rad, u_max in m) of scenario s: its keys, or their defaults."""
    f, own = s.formation, s.formation.params
    gain = own.phase_gain if own.phase_gain is not None else 0.1 * f.radius * f.radius
    offset = own.max_radius_offset if own.max_radius_offset is not None else 0.45 * f.radius
    return gain, offset


def kernel_values(s: Scenario) -> dict[str, float]:
    """The kernel's scalars: phase_gain = k_phi, max_offset = u_max, time_spacing."""
    gain, offset = gains(s)
    return {"phase_gain": float(gain), "max_offset": float(offset),
            "time_spacing": s.formation.params.spacing == "time"}  # fmt: skip


def smallest_circle(s: Scenario) -> float:
    """The tightest circle a follower flies (m): L_g - u_max."""
    return s.formation.radius - gains(s)[1]


def check(s: Scenario) -> list[str]:
    """k_phi > 0, 0 < u_max < L_g / 2, and the smallest circle wider than the vehicle's
    tightest turn (SPEC R20)."""
    p: list[str] = []
    f, (gain, offset) = s.formation, gains(s)
    if not f.radius > 0:
        return p  # reported by section 6's checks; the bounds below divide by it
    if not gain > 0:
        p.append(f"formation.phase_gain = {fmt_value(gain)} must be > 0 (k_phi, m/rad)")
    if not 0 < offset < f.radius / 2:
        p.append(
            f"formation.max_radius_offset = {fmt_value(offset)} must lie in (0, "
            f"formation.radius / 2 = {f.radius / 2:g}) (u_max, SPEC R20: the follower's "
            "circle stays between L_g / 2 and 3 L_g / 2)"
        )
    elif f.radius > s.min_turn_radius and not f.radius - offset > s.min_turn_radius:
        p.append(
            f"formation.max_radius_offset = {fmt_value(offset)} leaves a smallest circle of "
            f"{f.radius - offset:g} m, not above R_min = {s.min_turn_radius:g} m (SPEC R20)"
        )
    return p


@njit(cache=True, no_cfunc_wrapper=True)
def circle_radius_kernel(
    px: float, py: float, lx: float, ly: float, gx: float, gy: float, radius: float, n: int,
    k: int, gain: float, offset: float, time_spacing: bool, table: np.ndarray,
) -> float:  # fmt: skip
    """r_k = L_g + clip(k_phi e_k, -u_max, u_max) for the follower of rank k of n at
    (px, py), the leader at (lx, ly); e_k its angle about p_g less its R11 slot's, or
    with time spacing 2 pi times its time phase less its slot's (R28, table: the time
    phases of ctrsim.control.time_phase)."""
    mine, lead = math.atan2(py - gy, px - gx), math.atan2(ly - gy, lx - gx)
    if time_spacing:
        slot = time_phase_kernel(lead, table) - (k - 1) / n
        error = 2.0 * math.pi * wrap_half_kernel(time_phase_kernel(mine, table) - slot)
    else:
        error = wrap_kernel(mine - (lead - 2.0 * math.pi * (k - 1) / n))
    return radius + min(offset, max(-offset, gain * error))


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def command(i, p, rank, by_rank, heading, target, params, table):
    """Phase-2 agent i's velocity (m/s) by the phase-lock law, with the arguments and
    results of control.paper.command: (vx, vy, vz) and the planar unit direction."""
    speed = params.speed
    gx, gy = target[0], target[1]
    px, py = p[i, 0], p[i, 1]
    hx, hy = heading[i, 0], heading[i, 1]
    k = rank[i]
    three = p.shape[1] == 3
    if k == 1:  # the leader: (10)-(14), in 3D the paper's altitude law on top
        vx, vy = leader_kernel(px, py, gx, gy, params.radius, params.eps_g, speed, hx, hy)
        if not three:
            return vx, vy, 0.0, vx / speed, vy / speed
        wx, wy, wz = altitude_kernel(vx, vy, px, py, p[i, 2], gx, gy, params.altitude,
                                     params.eps_z, speed, params.climb)  # fmt: skip
        return wx, wy, wz, vx / speed, vy / speed
    leader = by_rank[0]
    r = circle_radius_kernel(px, py, p[leader, 0], p[leader, 1], gx, gy, params.radius,
                             p.shape[0], k, params.phase_gain, params.max_offset,
                             params.time_spacing, table)  # fmt: skip
    cx, cy = leader_kernel(px, py, gx, gy, r, params.eps_g, 1.0, hx, hy)  # unit v_c
    sigma, ax, ay = avoidance_kernel(px, py, p, lower_ranked(i, by_rank), params.l_a, params.eps_a)
    if sigma < 0.0:  # SPEC R14: on top of another agent, no direction away
        return speed * hx, speed * hy, 0.0, hx, hy
    vz, horizontal = 0.0, speed
    if three:
        sigma_z, vz, horizontal = climb_kernel(p[i, 2], params.altitude, params.eps_z, speed,
                                               params.climb)  # fmt: skip
        d = math.hypot(gx - px, gy - py)
        if sigma_z > 0.0 and d > GUARD:  # the tangential v_t of (44)-(45) while climbing
            cx = sigma_z * (gy - py) / d + (1.0 - sigma_z) * cx
            cy = sigma_z * -(gx - px) / d + (1.0 - sigma_z) * cy
    ux = sigma * ax + (1.0 - sigma) * cx
    uy = sigma * ay + (1.0 - sigma) * cy
    norm = math.hypot(ux, uy)
    if norm <= GUARD:  # SPEC R14: the terms cancel
        return horizontal * hx, horizontal * hy, vz, hx, hy
    ux, uy = ux / norm, uy / norm
    return horizontal * ux, horizontal * uy, vz, ux, uy
