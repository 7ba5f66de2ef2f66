"""Law (9): constant-speed motion towards the current waypoint."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, no_cfunc_wrapper=True)
def transit_kernel(px: float, py: float, wx: float, wy: float, speed: float) -> tuple[float, float]:
    """Law (9) on floats for a nonzero offset; returns (vx, vy)."""
    ox = wx - px
    oy = wy - py
    norm = math.hypot(ox, oy)
    return speed * (ox / norm), speed * (oy / norm)


def transit_velocity(position: np.ndarray, waypoint: np.ndarray, speed: float) -> np.ndarray:
    """v = vbar (W_j - p) / ||W_j - p|| (eq. 9); zero offset keeps no direction, so it raises."""
    px, py = float(position[0]), float(position[1])
    wx, wy = float(waypoint[0]), float(waypoint[1])
    if wx == px and wy == py:
        raise ValueError("waypoint equals position: law (9) has no direction")
    return np.array(transit_kernel(px, py, wx, wy, float(speed)))
