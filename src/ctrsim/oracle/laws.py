"""Parts of the reference engine (ctrsim.oracle.engine), in plain Python from the compiled
scalar kernels of their parts: libm's hypot and atan2 as the compiled engine computes
them, the phase-lock follower (SPEC R20, in 3D R5-3D) and the vehicle models (R16-R18)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from ..control.altitude import climb_kernel
from ..control.formation import GUARD, avoidance_kernel, leader_kernel
from ..control.phase_lock import circle_radius_kernel
from ..control.transit import passed_kernel, transit_kernel
from ..scenario import Scenario
from ..vehicles.kernels import fixed_wing_kernel, point_kernel


@njit(cache=True, no_cfunc_wrapper=True)
def _hypot(x: float, y: float) -> float:
    """libm's hypot, as the compiled engine computes distances."""
    return math.hypot(x, y)


@njit(cache=True, no_cfunc_wrapper=True)
def _atan2(y: float, x: float) -> float:
    """libm's atan2, as the compiled point model computes its heading."""
    return math.atan2(y, x)


def plant(
    s: Scenario, p: np.ndarray, v: np.ndarray, psi: list[float], omega: list[float],
    gust: np.ndarray,
) -> tuple[np.ndarray, list[float], list[float]]:  # fmt: skip
    """The positions after one step (n, dim) from p and the commands v (n, dim, m/s) by
    the scenario's vehicle model, with this step's gusts (n, 2, m/s); psi and omega (the
    vehicles' state) are moved on in place. Also returns the heading flown from this
    step and the turn rates (n each)."""
    dt, (wx, wy) = s.sim.dt, s.wind.velocity
    out, heading, turn = p.copy(), [0.0] * s.n_agents, [0.0] * s.n_agents
    for i in range(s.n_agents):
        ex, ey = wx + gust[i, 0], wy + gust[i, 1]
        if s.fixed_wing:
            dx, dy, heading[i], turn[i], psi[i] = fixed_wing_kernel(
                v[i, 0], v[i, 1], psi[i], omega[i], wx, wy, ex, ey, s.heading_gain,
                s.max_turn_rate, s.turn_lag, dt, math.nan)  # fmt: skip
            omega[i] = turn[i]
        elif s.calm:
            out[i] = p[i] + dt * v[i]
            heading[i] = psi[i] = _atan2(v[i, 1], v[i, 0])
            continue
        else:
            dx, dy, heading[i] = point_kernel(v[i, 0], v[i, 1], wx, wy, ex, ey, dt)
            psi[i] = heading[i]
        out[i, 0], out[i, 1] = p[i, 0] + dx, p[i, 1] + dy
        if s.dim == 3:
            out[i, 2] = p[i, 2] + dt * v[i, 2]
    return out, heading, turn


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


def transit(s: Scenario, agent: Any, p: np.ndarray, i: int, heading: tuple) -> tuple[float, float]:
    """Law (9) for agent i (its planning state `agent`: plan and leg) towards its
    current waypoint, the next once within eps_w (a fixed-wing: within max(eps_w, R_min)
    or past it, R18b); R7 and R14."""
    speed, (px, py) = s.agents.speed, (p[i, 0], p[i, 1])
    ax, ay = s.target.position
    if agent.plan is not None:
        w, reach = agent.plan.targets, s.waypoint_reach
        while agent.leg < len(w) and (
            _hypot(w[agent.leg, 0] - px, w[agent.leg, 1] - py) <= reach
            or (s.fixed_wing and agent.leg > 0
                and passed_kernel(px, py, *w[agent.leg], *w[agent.leg - 1]))
        ):  # fmt: skip
            agent.leg += 1
        if agent.leg < len(w):
            ax, ay = w[agent.leg]
    if _hypot(ax - px, ay - py) <= GUARD:
        return speed * heading[0], speed * heading[1]
    return transit_kernel(px, py, ax, ay, speed)
