"""The 3D extension (Section VI, SPEC section 5): meet in the plane z = z_d at speed vbar."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .formation import GUARD


@njit(cache=True, no_cfunc_wrapper=True)
def climb_kernel(
    pz: float, altitude: float, eps_z: float, speed: float, climb_speed: float
) -> tuple[float, float, float]:
    """The climb of the altitude law on floats: (sigma_z, v_z, the horizontal speed)
    with sigma_z = min(1, |z_d - z| / eps_z), v_z = vbar alpha_z sigma_z sign(z_d - z)
    (46) and the horizontal speed sqrt(vbar^2 - v_z^2)."""
    gap = altitude - pz
    sigma_z = min(1.0, abs(gap) / eps_z)
    v_z = speed * (climb_speed / speed) * sigma_z * math.copysign(1.0, gap)
    return sigma_z, v_z, math.sqrt(max(speed * speed - v_z * v_z, 0.0))


@njit(cache=True, no_cfunc_wrapper=True)
def altitude_kernel(
    vx: float,
    vy: float,
    px: float,
    py: float,
    pz: float,
    gx: float,
    gy: float,
    altitude: float,
    eps_z: float,
    speed: float,
    climb_speed: float,
) -> tuple[float, float, float]:
    """The altitude law on floats; returns (vx, vy, vz)."""
    sigma_z, v_z, horizontal = climb_kernel(pz, altitude, eps_z, speed, climb_speed)
    if sigma_z == 0.0:
        return vx, vy, 0.0
    px_, py_ = vx / speed, vy / speed  # v_p
    ox = gx - px
    oy = gy - py
    d = math.hypot(ox, oy)
    hx, hy = px_, py_  # SPEC R14: above the target exactly
    if d > GUARD:
        rx, ry = ox / d, oy / d  # (45)
        tx, ty = ry, -rx  # (44)
        ux = sigma_z * tx + (1.0 - sigma_z) * px_
        uy = sigma_z * ty + (1.0 - sigma_z) * py_
        norm = math.hypot(ux, uy)
        if norm > GUARD:  # SPEC R14 guard
            hx, hy = ux / norm, uy / norm
    return horizontal * hx, horizontal * hy, v_z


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
    v = altitude_kernel(float(planar[0]), float(planar[1]), float(position[0]),
                        float(position[1]), float(position[2]), float(target[0]),
                        float(target[1]), float(altitude), float(eps_z), float(speed),
                        float(climb_speed))  # fmt: skip
    return np.array(v)
