"""The phase-lock formation law (SPEC R20): followers catch their slots by flying a
slightly smaller or larger circle at the same speed, so the phase error decays
exponentially (at about vbar k_phi / L_g^2) instead of like 1 / t.

Leader: the paper's (10)-(14). Follower of rank k: its phase error
e_k = wrap(theta_k - theta*_k) about p_g (positive: ahead, counter-clockwise), its
circle r_k = L_g + clip(k_phi e_k, -u_max, u_max), the leader's circling direction v_c
of (10)-(14) about C(p_g, r_k), and the paper's avoidance blend
v_p = sigma_k v_a + (1 - sigma_k) v_c (R12). In 3D avoidance has priority:
h = normalise(sigma v_a + (1 - sigma) (sigma_z v_t + (1 - sigma_z) v_c)) (SPEC R5-3D).
"""

from __future__ import annotations

import math

from numba import njit

from ..angles import wrap_kernel
from .altitude import altitude_kernel, climb_kernel
from .formation import GUARD, avoidance_kernel, leader_kernel


@njit(cache=True, no_cfunc_wrapper=True)
def circle_radius_kernel(
    px: float, py: float, lx: float, ly: float, gx: float, gy: float, radius: float, n: int,
    k: int, gain: float, offset: float,
) -> float:  # fmt: skip
    """r_k = L_g + clip(k_phi e_k, -u_max, u_max) for the follower of rank k of n at
    (px, py), the leader at (lx, ly); e_k its angle about p_g less its R11 slot's."""
    slot = math.atan2(ly - gy, lx - gx) - 2.0 * math.pi * (k - 1) / n
    error = wrap_kernel(math.atan2(py - gy, px - gx) - slot)
    return radius + min(offset, max(-offset, gain * error))


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def command(i, p, rank, by_rank, heading, target, params):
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
                             p.shape[0], k, params.phase_gain, params.max_offset)  # fmt: skip
    cx, cy = leader_kernel(px, py, gx, gy, r, params.eps_g, 1.0, hx, hy)  # unit v_c
    sigma, ax, ay = avoidance_kernel(px, py, p, by_rank[: k - 1], params.l_a, params.eps_a)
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
