"""When an animation's frames fall: the simulated time of each frame, and where an
animation that stops once the formation held ends."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..results.result import Result

DEFAULT_SECONDS = 20.0  # an animation's length at the default speed, s


def formed_end(result: Result) -> float:
    """When an animation that stops once the formation holds ends (s): t_f plus the hold
    time (SPEC R15: by then it has held), or the run's end if it never formed."""
    t_f = result.metrics()["time_to_formation"]
    end = float(result.t[-1])
    return end if t_f is None else min(end, t_f + result.scenario.hold_time)


def frame_times(result: Result, fps: float, speed: float | None,
                end: float | None = None) -> np.ndarray:  # fmt: skip
    """Simulated times of the frames: speed simulated seconds per second of animation,
    up to end (s; default the run's end).

    The default speed plays the whole (or the cut) run in 20 s. There are
    floor(T / speed * fps) + 1 frames, the first at t = 0.
    """
    if not 0 < fps <= 50:
        raise ValueError(f"fps = {fps} must lie in (0, 50] (GIF delays are whole 1/100 s)")
    last = float(result.t[-1]) if end is None else min(float(end), float(result.t[-1]))
    total = last - float(result.t[0])
    if total <= 0:
        raise ValueError("the run has no duration to animate (it stopped at its first step)")
    speed = total / DEFAULT_SECONDS if speed is None else speed
    if not speed > 0:
        raise ValueError(f"speed = {speed} must be > 0 (simulated seconds per second)")
    n = math.floor(total / speed * fps + 1e-9) + 1
    return result.t[0] + np.arange(n) * (speed / fps)
