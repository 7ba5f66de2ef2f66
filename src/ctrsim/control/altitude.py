"""The 3D extension (Section VI, SPEC section 5): meet in the plane z = z_d at speed vbar."""

from __future__ import annotations

import math

import numpy as np

from .formation import GUARD


def altitude_velocity(
    planar: np.ndarray,
    position: np.ndarray,
    target: np.ndarray,
    altitude: float,
    eps_z: float,
    speed: float,
    climb_speed: float,
) -> np.ndarray:
    """3D velocity from the rank's 2D phase-2 velocity `planar` (norm vbar), eqs. (34)-(46).

    sigma_z = min(1, |z_d - z| / eps_z); the horizontal direction blends the tangential
    v_t of (44)-(45) into the 2D law, h = normalise(sigma_z v_t + (1 - sigma_z) v_p); the
    vertical speed is vbar alpha_z sigma_z sign(z_d - z) with alpha_z = vbar_z / vbar (46),
    and the horizontal speed sqrt(vbar^2 - v_z^2), so ||v|| = vbar exactly.
    """
    gap = altitude - float(position[2])
    sigma_z = min(1.0, abs(gap) / eps_z)
    v_p = np.asarray(planar, np.float64) / speed
    if sigma_z == 0.0:
        return np.array([planar[0], planar[1], 0.0])
    offset = np.asarray(target, np.float64)[:2] - np.asarray(position, np.float64)[:2]
    d = math.hypot(offset[0], offset[1])
    if d > GUARD:
        v_r = offset / d  # (45)
        v_t = np.array([v_r[1], -v_r[0]])  # (44)
        h = sigma_z * v_t + (1.0 - sigma_z) * v_p
        norm = math.hypot(h[0], h[1])
        h = v_p if norm <= GUARD else h / norm  # SPEC R14 guard
    else:
        h = v_p  # SPEC R14: above the target exactly
    v_z = speed * (climb_speed / speed) * sigma_z * math.copysign(1.0, gap)
    horizontal = math.sqrt(max(speed * speed - v_z * v_z, 0.0))
    return np.array([horizontal * h[0], horizontal * h[1], v_z])
