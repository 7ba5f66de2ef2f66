"""Target motions: how p_g moves (SPEC R26), one module each, a slot of
ctrsim.registry.TARGETS; the step's first stage calls its `move_target` kernel."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def strongest_effective_wind(track: np.ndarray, wind: Sequence[float]) -> float:
    """The strongest effective wind |w - v_T| (m/s, SPEC R26) over a target's track (m, 5)
    (rows t, x, y, vx, vy) in the mean wind w (2,), m/s."""
    return float(np.hypot(wind[0] - track[:, 3], wind[1] - track[:, 4]).max())
