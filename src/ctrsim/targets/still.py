"""The still target of the paper (SPEC section 1; R26's default): p_g never moves.

A slot of ctrsim.registry.TARGETS. A moving target (R26: `[target] velocity` or `path`)
is another module of this form: its kernel moves team.target (and its velocity) to
step k, and the laws, which read team.target, follow it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from numba import njit

if TYPE_CHECKING:
    from ..scenario import Scenario

NAME = "still"
CAPABILITIES: frozenset[str] = frozenset()
KERNEL_FIELDS: dict[str, float] = {}


@dataclass(frozen=True)
class Params:
    """A still target has no keys beyond target.position."""


def check(s: Scenario) -> list[str]:
    """No bounds of its own."""
    return []


def kernel_values(s: Scenario) -> dict[str, float]:
    """No scalars of its own."""
    return {}


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def move_target(k, params, target):
    """p_g at step k into target (2,), m: where it was."""
    return
