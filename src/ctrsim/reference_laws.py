"""Parts of the reference engine's laws (ctrsim.reference), in plain Python from the
compiled scalar kernels of their parts: libm's hypot as the compiled engine computes
distances, and the phase-lock follower (SPEC R20, in 3D R5-3D)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .control.altitude import climb_kernel
from .control.formation import GUARD, avoidance_kernel, leader_kernel
from .control.phase_lock import circle_radius_kernel
from .scenario import Scenario


@njit(cache=True, no_cfunc_wrapper=True)
def _hypot(x: float, y: float) -> float:
    """libm's hypot, as the compiled engine computes distances."""
    return math.hypot(x, y)


def phase_lock_follower(
    s: Scenario, p: np.ndarray, i: int, rank: int, order: list[int], heading: tuple
) -> tuple[tuple[float, ...], tuple[float, float]]:
    """Follower i's velocity (m/s; 2 or 3 components) by the phase-lock law and its
    planar unit heading, from the positions p (n, dim), its rank, the agents in rank
    order and its previous heading (SPEC R14)."""
    f, speed, n, dim = s.formation, s.agents.speed, s.n_agents, s.dim
    px, py = p[i, 0], p[i, 1]
    hx, hy = heading
    gx, gy = s.target.position
    lx, ly = p[order[0], 0], p[order[0], 1]
    r = circle_radius_kernel(px, py, lx, ly, gx, gy, f.radius, n, rank, s.phase_gain,
                             s.max_radius_offset)  # fmt: skip
    cx, cy = leader_kernel(px, py, gx, gy, r, f.eps_g, 1.0, hx, hy)
    lower = np.array(order[: rank - 1], np.int64)
    sigma, ax, ay = avoidance_kernel(px, py, p, lower, s.l_a, f.eps_a)
    vz, horizontal, planar = 0.0, speed, (hx, hy)
    if sigma >= 0.0:
        if dim == 3:
            sigma_z, vz, horizontal = climb_kernel(p[i, 2], f.altitude, f.eps_z, speed,
                                                   s.agents.climb_speed)  # fmt: skip
            d = _hypot(gx - px, gy - py)
            if sigma_z > 0.0 and d > GUARD:
                cx = sigma_z * (gy - py) / d + (1.0 - sigma_z) * cx
                cy = sigma_z * -(gx - px) / d + (1.0 - sigma_z) * cy
        ux = sigma * ax + (1.0 - sigma) * cx
        uy = sigma * ay + (1.0 - sigma) * cy
        norm = _hypot(ux, uy)
        if norm > GUARD:
            planar = (ux / norm, uy / norm)
    v = (horizontal * planar[0], horizontal * planar[1])
    return (v if dim == 2 else (*v, vz)), planar
