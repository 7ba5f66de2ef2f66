"""Parts of the reference engine (ctrsim.oracle.engine), in plain Python from the compiled
scalar kernels of their parts: libm's hypot and atan2 as the compiled engine computes
them, law (9) and the vehicle models (R16-R18)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from ..control.formation import GUARD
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


def airspeed(s: Scenario, v: np.ndarray, frame: tuple[float, float]) -> float:
    """SPEC R27: the airspeed (m/s) that holds the planar command v (m/s) relative to the
    agent's frame (its wind frame, m/s): |v - frame| clipped into the band, with libm's
    hypot as the compiled stage computes it."""
    v_min, v_max = s.vehicle.airspeed_range
    return min(v_max, max(v_min, _hypot(v[0] - frame[0], v[1] - frame[1])))


def plant(
    s: Scenario, p: np.ndarray, v: np.ndarray, psi: list[float], omega: list[float],
    gust: np.ndarray, frames: list[tuple[float, float]],
) -> tuple[np.ndarray, list[float], list[float]]:  # fmt: skip
    """The positions after one step (n, dim) from p and the commands v (n, dim, m/s) by
    the scenario's vehicle model, with this step's gusts (n, 2, m/s) and the wind each
    agent's heading corrects for (frames: w, or w - v_T about a moving target in phase
    2, SPEC R26); psi and omega (the vehicles' state) are moved on in place. Also
    returns the heading flown from this step and the turn rates (n each)."""
    dt, (wx, wy) = s.sim.dt, s.wind.velocity
    out, heading, turn = p.copy(), [0.0] * s.n_agents, [0.0] * s.n_agents
    turning, own = s.has("turn_rate_state"), s.vehicle_slot.kernel_values(s)
    for i in range(s.n_agents):
        ex, ey = wx + gust[i, 0], wy + gust[i, 1]
        fx, fy = frames[i]
        if turning:  # SPEC R16's fixed-wing: a heading and a turn rate of its own
            dx, dy, heading[i], turn[i], psi[i] = fixed_wing_kernel(
                v[i, 0], v[i, 1], psi[i], omega[i], fx, fy, ex, ey, own["heading_gain"],
                s.max_turn_rate, own["lag"], dt, math.nan, 0.0)  # fmt: skip
            omega[i] = turn[i]
        elif s.calm:
            out[i] = p[i] + dt * v[i]
            heading[i] = psi[i] = _atan2(v[i, 1], v[i, 0])
            continue
        else:
            dx, dy, heading[i] = point_kernel(v[i, 0], v[i, 1], fx, fy, ex, ey, dt)
            psi[i] = heading[i]
        out[i, 0], out[i, 1] = p[i, 0] + dx, p[i, 1] + dy
        if s.dim == 3:
            out[i, 2] = p[i, 2] + dt * v[i, 2]
    return out, heading, turn


def transit(s: Scenario, agent: Any, p: np.ndarray, i: int, heading: tuple,
            target: np.ndarray) -> tuple[float, float]:  # fmt: skip
    """Law (9) for agent i (its planning state `agent`: plan and leg) towards its
    current waypoint, the next once within eps_w (a fixed-wing: within max(eps_w, R_min)
    or past it, R18b); R7 and R14; target: p_g now (2,), m."""
    speed, (px, py) = s.agents.speed, (p[i, 0], p[i, 1])
    ax, ay = float(target[0]), float(target[1])
    if agent.plan is not None:
        w, reach = agent.plan.targets, s.waypoint_reach
        while agent.leg < len(w) and (
            _hypot(w[agent.leg, 0] - px, w[agent.leg, 1] - py) <= reach
            or (s.has("passes_waypoints") and agent.leg > 0
                and passed_kernel(px, py, *w[agent.leg], *w[agent.leg - 1]))
        ):  # fmt: skip
            agent.leg += 1
        if agent.leg < len(w):
            ax, ay = w[agent.leg]
    if _hypot(ax - px, ay - py) <= GUARD:
        return speed * heading[0], speed * heading[1]
    return transit_kernel(px, py, ax, ay, speed)
