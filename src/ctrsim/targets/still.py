"""The still target of the paper (SPEC section 1; R26's default): p_g never moves.

A slot of ctrsim.registry.TARGETS. A moving target (R26) is ctrsim.targets.moving: its
kernel moves team.target and its velocity to step k, and the laws, which read
team.target, follow it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..values import no_kernel_values, no_problems

if TYPE_CHECKING:
    from ..scenario import Scenario

NAME = "still"
CAPABILITIES: frozenset[str] = frozenset()
KERNEL_FIELDS: dict[str, float] = {}


@dataclass(frozen=True)
class Params:
    """A still target has no keys beyond target.position."""


check = no_problems  # no bounds of its own
kernel_values = no_kernel_values  # no scalars of its own


def track(s: Scenario) -> np.ndarray:
    """The track (1, 5) of ctrsim.targets.moving's form: at target.position, still."""
    return np.array([[0.0, *s.target.position, 0.0, 0.0]])


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def move_target(k, params, target, velocity, track):
    """p_g at step k into target (2,), m, and its velocity (2,), m/s: where they were."""
    return
