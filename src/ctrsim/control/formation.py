"""Phase-2 laws (10)-(22): the leader circles the target, followers take their slots.

All functions are pure. `heading` is the agent's previous unit heading, used by the
numerical guards of SPEC R14 when a direction is undefined.
"""

from __future__ import annotations

import math

import numpy as np

GUARD = 1e-9  # below this a norm counts as zero (SPEC R14)


def _unit(x: float, y: float) -> tuple[float, float] | None:
    """(x, y) / ||(x, y)||, or None when the norm is <= GUARD."""
    norm = math.hypot(x, y)
    return None if norm <= GUARD else (x / norm, y / norm)


def saturation(d: float, l_a: float, eps_a: float) -> float:
    """s(d) = clip((d - l_a - eps_a) / (-2 eps_a), 0, 1): 1 below l_a - eps_a, 0 above l_a + eps_a.

    The paper's (17)-(21), with the alpha typo of R10 fixed.
    """
    return min(1.0, max(0.0, (d - l_a - eps_a) / (-2.0 * eps_a)))


def leader_velocity(
    position: np.ndarray,
    target: np.ndarray,
    radius: float,
    eps_g: float,
    speed: float,
    heading: np.ndarray,
) -> np.ndarray:
    """Leader law (10)-(14): radial blend sigma_1 towards C(p_g, L_g), tangential CCW."""
    ox = float(target[0]) - float(position[0])
    oy = float(target[1]) - float(position[1])
    d_g = math.hypot(ox, oy)
    if d_g <= GUARD:  # SPEC R14: at the target exactly
        return speed * np.asarray(heading, np.float64)
    rx, ry = ox / d_g, oy / d_g  # (13)
    tx, ty = ry, -rx  # (14): [[0, 1], [-1, 0]] v_r, counter-clockwise
    sigma = min(1.0, max(-1.0, (d_g - radius) / eps_g))  # (12)
    rest = 1.0 - abs(sigma)
    unit = _unit(sigma * rx + rest * tx, sigma * ry + rest * ty)  # (11)
    if unit is None:
        return speed * np.asarray(heading, np.float64)
    return np.array([speed * unit[0], speed * unit[1]])  # (10)


def slot_position(leader: np.ndarray, target: np.ndarray, radius: float, n: int, k: int):
    """Slot p_gk of rank k (1-based) of n (SPEC R11): the leader's projection on
    C(p_g, L_g) rotated clockwise by 2 pi (k-1) / n."""
    gx, gy = float(target[0]), float(target[1])
    theta = math.atan2(float(leader[1]) - gy, float(leader[0]) - gx)
    angle = theta - 2.0 * math.pi * (k - 1) / n
    return np.array([gx + radius * math.cos(angle), gy + radius * math.sin(angle)])


def slot_positions(leader: np.ndarray, target: np.ndarray, radius: float, n: int) -> np.ndarray:
    """All n slots, row k-1 for rank k (see slot_position)."""
    return np.array([slot_position(leader, target, radius, n, k) for k in range(1, n + 1)])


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
    px, py = float(position[0]), float(position[1])
    others = np.asarray(lower, np.float64).reshape(-1, 2).tolist()
    ax = ay = 0.0
    d_min = math.inf
    for qx, qy in others:
        d = math.hypot(px - qx, py - qy)
        if d <= GUARD:  # SPEC R14: on top of another agent, no direction away
            return speed * np.asarray(heading, np.float64)
        w = 1.0 if len(others) == 1 else saturation(d, l_a, eps_a)  # (19) vs (20)-(21)
        ax += w * (px - qx) / d
        ay += w * (py - qy) / d
        d_min = min(d_min, d)
    sigma = saturation(d_min, l_a, eps_a)  # (17), (18)
    to_slot = _unit(float(slot[0]) - px, float(slot[1]) - py)  # (22)
    if to_slot is None:  # SPEC R14: on the slot exactly
        to_slot = (float(heading[0]), float(heading[1]))
    unit = _unit(sigma * ax + (1.0 - sigma) * to_slot[0], sigma * ay + (1.0 - sigma) * to_slot[1])
    if unit is None:
        return speed * np.asarray(heading, np.float64)
    return np.array([speed * unit[0], speed * unit[1]])  # (15), (16)
