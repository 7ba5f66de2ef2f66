"""What a Simulation hands out and takes in: the SimState snapshot of a run in progress,
and a caller's direction commands checked into unit vectors."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..values import is_finite_number, shown

UNIT_TOLERANCE = 1e-6  # how far from 1 a commanded direction's length may be


@dataclass(frozen=True)
class SimState:
    """A snapshot of a Simulation (copies: it does not change as the run goes on).

    step k and t = k dt (s); positions, shape (n, dim): agent, axis (x, y, z), m;
    headings, shape (n,): rad CCW from +x, nan before the first step of an agent without
    a given heading; phases, shape (n,): 1 or 2; ranks, shape (n,): 0 until the agent
    enters B(p_g, D); plans: per agent the waypoints still ahead of it, shape (w, 2), m,
    w = 0 in phase 2 or before its first plan; views, shape (n, n, dim), m: under
    imperfect sensing (R22) or with a [comms] table (R29), once the next step is paused
    after its laws, views[i, j] is where agent i believes agent j is (nan: it has heard
    nothing of it), else None; target and target_velocity, shape (2,): p_g at t (m) and
    its velocity (m/s), SPEC R26; rank_views, shape (n, n): with a [comms] table, once
    paused, the rank agent i believes agent j holds (0: none; its own as its law flies
    it: 1 for a follower that believes in no leader), else None.
    """

    step: int
    t: float
    positions: np.ndarray
    headings: np.ndarray
    phases: np.ndarray
    ranks: np.ndarray
    plans: tuple[np.ndarray, ...]
    views: np.ndarray | None = None
    target: np.ndarray | None = None
    target_velocity: np.ndarray | None = None
    rank_views: np.ndarray | None = None


def is_number(value: Any) -> bool:
    """A real number (not a bool)."""
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool)


def direction(agent: int, value: Any) -> tuple[float, float]:
    """A command as a unit planar direction: an angle (rad, CCW from +x) or a unit 2D
    vector; anything else is a ValueError naming the agent and the value."""
    if is_number(value):
        if not is_finite_number(value):
            raise ValueError(f"commands[{agent}] = {shown(value)}: an angle must be finite")
        angle = float(value)
        return math.cos(angle), math.sin(angle)
    try:
        if isinstance(value, bool | str | bytes):
            raise TypeError(value)
        u = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"commands[{agent}] = {value!r}: a direction is an angle (rad) or "
                         "a unit 2D vector of finite numbers") from None  # fmt: skip
    if u.shape != (2,):
        raise ValueError(f"commands[{agent}] = {value!r}: a direction vector has 2 "
                         f"components, not shape {u.shape}")  # fmt: skip
    norm = math.hypot(u[0], u[1])
    if not np.isfinite(u).all() or abs(norm - 1.0) > UNIT_TOLERANCE:
        raise ValueError(f"commands[{agent}] = {value!r}: a direction vector must be "
                         f"finite and of length 1 (within {UNIT_TOLERANCE:g}), not "
                         f"{norm:.6g}")  # fmt: skip
    return float(u[0]), float(u[1])
