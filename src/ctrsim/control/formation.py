"""Phase-2 laws (10)-(22): the leader circles the target, followers take their slots.

All functions are pure. `heading` is the agent's previous unit heading, used by the
numerical guards of SPEC R14 when a direction is undefined.
"""

from __future__ import annotations

import math

import numpy as np

GUARD = 1e-9  # below this a norm counts as zero (SPEC R14)


def _unit(v: np.ndarray) -> np.ndarray | None:
    """v / ||v||, or None when ||v|| <= GUARD."""
    norm = math.hypot(v[0], v[1])
    return None if norm <= GUARD else v / norm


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
    offset = np.asarray(target, np.float64) - np.asarray(position, np.float64)
    d_g = math.hypot(offset[0], offset[1])
    if d_g <= GUARD:  # SPEC R14: at the target exactly
        return speed * heading
    v_r = offset / d_g  # (13)
    v_t = np.array([v_r[1], -v_r[0]])  # (14): [[0, 1], [-1, 0]] v_r, counter-clockwise
    sigma = min(1.0, max(-1.0, (d_g - radius) / eps_g))  # (12)
    v_p = sigma * v_r + (1.0 - abs(sigma)) * v_t  # (11)
    unit = _unit(v_p)
    return speed * (heading if unit is None else unit)  # (10)


def slot_positions(leader: np.ndarray, target: np.ndarray, radius: float, n: int) -> np.ndarray:
    """Slots p_gk, k = 1..n (SPEC R11): the leader projected on C(p_g, L_g), rotated clockwise.

    Row k-1 is the slot of rank k, at angle -2 pi (k-1) / n from the leader's projection.
    """
    target = np.asarray(target, np.float64)
    offset = np.asarray(leader, np.float64) - target
    theta = math.atan2(offset[1], offset[0])
    angles = theta - 2.0 * math.pi * np.arange(n) / n
    return target + radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)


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
    p = np.asarray(position, np.float64)
    lower = np.asarray(lower, np.float64).reshape(-1, 2)
    away = p - lower
    dists = np.hypot(away[:, 0], away[:, 1])
    if (dists <= GUARD).any():  # SPEC R14: on top of another agent, no direction away
        return speed * heading
    units = away / dists[:, None]
    weights = np.array([saturation(float(d), l_a, eps_a) for d in dists])
    sigma = saturation(float(dists.min()), l_a, eps_a)  # (17), (18)
    v_a = units[0] if len(lower) == 1 else (weights[:, None] * units).sum(axis=0)  # (19)-(21)
    v_g = _unit(np.asarray(slot, np.float64) - p)  # (22)
    if v_g is None:  # SPEC R14: on the slot exactly
        v_g = heading
    unit = _unit(sigma * v_a + (1.0 - sigma) * v_g)  # (16)
    return speed * (heading if unit is None else unit)  # (15)
