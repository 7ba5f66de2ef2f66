"""Law (9): constant-speed motion towards the current waypoint."""

from __future__ import annotations

import math

import numpy as np


def transit_velocity(position: np.ndarray, waypoint: np.ndarray, speed: float) -> np.ndarray:
    """v = vbar (W_j - p) / ||W_j - p|| (eq. 9); zero offset keeps no direction, so it raises."""
    ox = float(waypoint[0]) - float(position[0])
    oy = float(waypoint[1]) - float(position[1])
    norm = math.hypot(ox, oy)
    if norm == 0.0:
        raise ValueError("waypoint equals position: law (9) has no direction")
    return np.array([speed * (ox / norm), speed * (oy / norm)])
