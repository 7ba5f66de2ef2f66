"""Law (9): constant-speed motion towards the current waypoint."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .formation import GUARD


@njit(cache=True, no_cfunc_wrapper=True)
def transit_kernel(px: float, py: float, wx: float, wy: float, speed: float) -> tuple[float, float]:
    """Law (9) on floats for a nonzero offset; returns (vx, vy)."""
    ox = wx - px
    oy = wy - py
    norm = math.hypot(ox, oy)
    return speed * (ox / norm), speed * (oy / norm)


@njit(cache=True, no_cfunc_wrapper=True)
def passed_kernel(px: float, py: float, wx: float, wy: float, qx: float, qy: float) -> bool:
    """Has (px, py) crossed the line through the waypoint W = (wx, wy) perpendicular to
    W - Q, Q = (qx, qy) the waypoint before (SPEC R18b)?"""
    return (px - wx) * (wx - qx) + (py - wy) * (wy - qy) >= 0.0


@njit(cache=True, no_cfunc_wrapper=True)
def next_leg_kernel(px: float, py: float, wps: np.ndarray, m: int, k: int, reach: float,
                    cross: bool) -> int:  # fmt: skip
    """The waypoint an agent at (px, py) flies to, from waypoint k of a plan whose first
    m rows of wps (m, 2) are its waypoints (m): on past each one within reach, or, with
    cross, crossed (the line through it perpendicular to its leg, SPEC R18b)."""
    while k < m and (
        math.hypot(wps[k, 0] - px, wps[k, 1] - py) <= reach
        or (cross and k > 0 and passed_kernel(px, py, wps[k, 0], wps[k, 1], wps[k - 1, 0],
                                               wps[k - 1, 1]))
    ):  # fmt: skip
        k += 1
    return k


@njit(cache=True, no_cfunc_wrapper=True)
def first_leg(m: int) -> int:
    """The waypoint a new plan of m waypoints is flown to first: W_2 (W_1 is the
    agent's own cell, SPEC R5), or W_1 when it is the only one."""
    return 1 if m > 1 else 0


@njit(cache=True, no_cfunc_wrapper=True)
def replayed_leg_kernel(path: np.ndarray, wps: np.ndarray, reach: float, cross: bool) -> int:
    """The waypoint an agent flies to after the positions path (m, 2) of a plan's
    waypoints wps (w, 2), from the plan's first leg on (W_2), by law (9)'s rule at
    every position (next_leg_kernel): what the step computed along them."""
    k = first_leg(wps.shape[0])
    for r in range(path.shape[0]):
        k = next_leg_kernel(path[r, 0], path[r, 1], wps, wps.shape[0], k, reach, cross)
    return k


def transit_velocity(position: np.ndarray, waypoint: np.ndarray, speed: float) -> np.ndarray:
    """v = vbar (W_j - p) / ||W_j - p|| (eq. 9); zero offset keeps no direction, so it raises."""
    px, py = float(position[0]), float(position[1])
    wx, wy = float(waypoint[0]), float(waypoint[1])
    if wx == px and wy == py:
        raise ValueError("waypoint equals position: law (9) has no direction")
    return np.array(transit_kernel(px, py, wx, wy, float(speed)))


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def transit_command(i, p, wps, n_wps, leg, target, heading, params):
    """Agent i's phase-1 velocity (m/s) for positions p (n, dim), law (9): towards
    waypoint leg[i] of its plan (wps[i, :n_wps[i]], m), moving on to the next one within
    eps_w (a fixed-wing: within max(eps_w, R_min), or past it, SPEC R18b); with no plan
    (SPEC R7) straight at the target; with no direction (on the
    point it flies to) its previous heading (SPEC R14). Returns (vx, vy)."""
    px = p[i, 0]
    py = p[i, 1]
    ax, ay = target[0], target[1]
    m = n_wps[i]
    if m > 0:
        k = next_leg_kernel(px, py, wps[i], m, leg[i], params.wp_reach, params.cross)
        leg[i] = k
        if k < m:
            ax, ay = wps[i, k, 0], wps[i, k, 1]
    if math.hypot(ax - px, ay - py) <= GUARD:
        return params.speed * heading[i, 0], params.speed * heading[i, 1]
    return transit_kernel(px, py, ax, ay, params.speed)
