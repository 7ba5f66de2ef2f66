"""The still target of the paper (SPEC section 1; R26's default): p_g never moves.

A slot of ctrsim.registry.TARGETS. A moving target (R26: `[target] velocity` or `path`)
is another module of this form: its kernel moves team.target (and its velocity) to
step k, and the laws, which read team.target, follow it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from numba import njit

from ..values import no_kernel_values, no_problems

if TYPE_CHECKING:
    pass

NAME = "still"
CAPABILITIES: frozenset[str] = frozenset()
KERNEL_FIELDS: dict[str, float] = {}


@dataclass(frozen=True)
class Params:
    """A still target has no keys beyond target.position."""


check = no_problems  # no bounds of its own
kernel_values = no_kernel_values  # no scalars of its own


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def move_target(k, params, target):
    """p_g at step k into target (2,), m: where it was."""
    return
