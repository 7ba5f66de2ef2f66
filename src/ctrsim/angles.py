"""Angles: wrapping into (-pi, pi], compiled for the laws and the vehicle models."""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, no_cfunc_wrapper=True)
def wrap_kernel(angle: float) -> float:
    """angle (rad) wrapped into (-pi, pi]."""
    turns = math.ceil((angle - math.pi) / (2.0 * math.pi))
    return angle - 2.0 * math.pi * turns
