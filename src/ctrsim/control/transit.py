"""Law (9): constant-speed motion towards the current waypoint."""

from __future__ import annotations

import numpy as np


def transit_velocity(position: np.ndarray, waypoint: np.ndarray, speed: float) -> np.ndarray:
    """v = vbar (W_j - p) / ||W_j - p|| (eq. 9); zero offset keeps no direction, so it raises."""
    offset = np.asarray(waypoint, np.float64) - np.asarray(position, np.float64)
    norm = float(np.hypot(offset[0], offset[1]))
    if norm == 0.0:
        raise ValueError("waypoint equals position: law (9) has no direction")
    return speed * offset / norm
