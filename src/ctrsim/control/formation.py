"""Phase-2 laws (10)-(22): the leader circles the target, followers take their slots.

The public functions are pure: positions and parameters in, velocity out. Each wraps a
compiled scalar kernel, which the step calls directly (ctrsim.control.paper), so a
law and the simulator compute the same floats. `heading` is the agent's previous unit
heading, used by the numerical guards of SPEC R14 when a direction is undefined.
"""

from __future__ import annotations

import math
import operator

import numpy as np
from numba import njit

GUARD = 1e-9  # below this a norm counts as zero (SPEC R14)


@njit(cache=True, no_cfunc_wrapper=True)
def saturation_kernel(d: float, l_a: float, eps_a: float) -> float:
    """s(d) of (17)-(21) on floats."""
    return min(1.0, max(0.0, (d - l_a - eps_a) / (-2.0 * eps_a)))


def saturation(d: float, l_a: float, eps_a: float) -> float:
    """s(d) = clip((d - l_a - eps_a) / (-2 eps_a), 0, 1): 1 below l_a - eps_a, 0 above l_a + eps_a.

    The paper's (17)-(21), with the alpha typo of R10 fixed.
    """
    return saturation_kernel(float(d), float(l_a), float(eps_a))


@njit(cache=True, no_cfunc_wrapper=True)
def leader_kernel(
    px: float,
    py: float,
    gx: float,
    gy: float,
    radius: float,
    eps_g: float,
    speed: float,
    hx: float,
    hy: float,
) -> tuple[float, float]:
    """Leader law (10)-(14) on floats; returns (vx, vy)."""
    ox = gx - px
    oy = gy - py
    d_g = math.hypot(ox, oy)
    if d_g <= GUARD:  # SPEC R14: at the target exactly
        return speed * hx, speed * hy
    rx, ry = ox / d_g, oy / d_g  # (13)
    tx, ty = ry, -rx  # (14): [[0, 1], [-1, 0]] v_r, counter-clockwise
    sigma = min(1.0, max(-1.0, (d_g - radius) / eps_g))  # (12)
    rest = 1.0 - abs(sigma)
    ux = sigma * rx + rest * tx  # (11)
    uy = sigma * ry + rest * ty
    norm = math.hypot(ux, uy)
    if norm <= GUARD:
        return speed * hx, speed * hy
    return speed * (ux / norm), speed * (uy / norm)  # (10)


def leader_velocity(
    position: np.ndarray,
    target: np.ndarray,
    radius: float,
    eps_g: float,
    speed: float,
    heading: np.ndarray,
) -> np.ndarray:
    """Leader law (10)-(14): radial blend sigma_1 towards C(p_g, L_g), tangential CCW."""
    v = leader_kernel(float(position[0]), float(position[1]), float(target[0]),
                      float(target[1]), float(radius), float(eps_g), float(speed),
                      float(heading[0]), float(heading[1]))  # fmt: skip
    return np.array(v)


@njit(cache=True, no_cfunc_wrapper=True)
def slot_kernel(
    lx: float, ly: float, gx: float, gy: float, radius: float, n: int, k: int
) -> tuple[float, float]:
    """Slot of rank k of n from the leader at (lx, ly) on floats; returns (x, y)."""
    theta = math.atan2(ly - gy, lx - gx)
    angle = theta - 2.0 * math.pi * (k - 1) / n
    return gx + radius * math.cos(angle), gy + radius * math.sin(angle)


def slot_position(
    leader: np.ndarray, target: np.ndarray, radius: float, n: int, k: int
) -> np.ndarray:
    """Slot p_gk of rank k (1-based) of n (SPEC R11): the leader's projection on
    C(p_g, L_g) rotated clockwise by 2 pi (k-1) / n."""
    return np.array(slot_kernel(float(leader[0]), float(leader[1]), float(target[0]),
                                float(target[1]), float(radius), operator.index(n),
                                operator.index(k)))  # fmt: skip


def slot_positions(leader: np.ndarray, target: np.ndarray, radius: float, n: int) -> np.ndarray:
    """All n slots, row k-1 for rank k (see slot_position)."""
    return np.array([slot_position(leader, target, radius, n, k) for k in range(1, n + 1)])


@njit(cache=True, no_cfunc_wrapper=True)
def avoidance_kernel(
    px: float, py: float, points: np.ndarray, lower: np.ndarray, l_a: float, eps_a: float
) -> tuple[float, float, float]:
    """The avoidance part of the follower laws (17)-(21) and R12 on floats: (sigma,
    v_a) for an agent at (px, py) avoiding the rows `lower` of points (rank 1 first);
    sigma = -1 when it is on top of one of them (SPEC R14: no direction away)."""
    m = lower.shape[0]
    ax = ay = 0.0
    d_min = math.inf
    for r in range(m):
        qx = points[lower[r], 0]
        qy = points[lower[r], 1]
        d = math.hypot(px - qx, py - qy)
        if d <= GUARD:
            return -1.0, 0.0, 0.0
        w = 1.0 if m == 1 else saturation_kernel(d, l_a, eps_a)  # (19) vs (20)-(21)
        ax += w * (px - qx) / d
        ay += w * (py - qy) / d
        d_min = min(d_min, d)
    return saturation_kernel(d_min, l_a, eps_a), ax, ay  # (17), (18)


@njit(cache=True, no_cfunc_wrapper=True)
def follower_kernel(
    px: float,
    py: float,
    sx: float,
    sy: float,
    points: np.ndarray,
    lower: np.ndarray,
    l_a: float,
    eps_a: float,
    speed: float,
    hx: float,
    hy: float,
) -> tuple[float, float]:
    """Follower laws (15)-(22) and R12 on floats; the lower-ranked agents are the rows
    `lower` of points (rank 1 first). Returns (vx, vy)."""
    sigma, ax, ay = avoidance_kernel(px, py, points, lower, l_a, eps_a)
    if sigma < 0.0:  # SPEC R14: on top of another agent, no direction away
        return speed * hx, speed * hy
    ox = sx - px
    oy = sy - py
    norm = math.hypot(ox, oy)
    if norm <= GUARD:  # SPEC R14: on the slot exactly
        tx, ty = hx, hy
    else:
        tx, ty = ox / norm, oy / norm  # (22)
    ux = sigma * ax + (1.0 - sigma) * tx
    uy = sigma * ay + (1.0 - sigma) * ty
    norm = math.hypot(ux, uy)
    if norm <= GUARD:
        return speed * hx, speed * hy
    return speed * (ux / norm), speed * (uy / norm)  # (15), (16)


def follower_velocity(
    position: np.ndarray,
    slot: np.ndarray,
    lower: np.ndarray,
    l_a: float,
    eps_a: float,
    speed: float,
    heading: np.ndarray,
) -> np.ndarray:
    """Follower laws (15)-(22) and R12: head for the slot, move away from lower-ranked agents.

    lower holds the positions of every agent of lower rank (rank 1 first). With one
    (the first follower A_2) the avoidance direction is the unit vector away from the
    leader (19); with more (A_3 and R12) it is the s-weighted sum of (20)-(21).
    """
    points = np.ascontiguousarray(np.asarray(lower, np.float64).reshape(-1, 2))
    v = follower_kernel(float(position[0]), float(position[1]), float(slot[0]), float(slot[1]),
                        points, np.arange(len(points)), float(l_a), float(eps_a), float(speed),
                        float(heading[0]), float(heading[1]))  # fmt: skip
    return np.array(v)


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def within_kernel(p, i, j, r2):
    """Is agent j within sqrt(r2) of agent i (p (n, dim), m; in space in 3D, SPEC R1)?"""
    d2 = 0.0
    for c in range(p.shape[1]):
        d2 += (p[i, c] - p[j, c]) * (p[i, c] - p[j, c])
    return d2 <= r2
