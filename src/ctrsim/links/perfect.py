"""The paper's tacit perfect link (SPEC R29's default, `[comms]` absent): every agent
knows every other's state at once, at any range, so the laws read the positions of the
step (or, under imperfect sensing, each agent's view of them, R22) and nothing is heard.

A slot of ctrsim.registry.LINKS. A lossy, delayed link (R29) is another module of this
form: its kernel writes each agent's belief of the others at step k, which the laws then
read in place of the true positions.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from numba import njit

from ..values import no_kernel_values, no_problems

if TYPE_CHECKING:
    pass

NAME = "perfect"
CAPABILITIES: frozenset[str] = frozenset()
KERNEL_FIELDS: dict[str, float] = {}


@dataclass(frozen=True)
class Params:
    """A perfect link has no keys."""


check = no_problems  # no bounds of its own
kernel_values = no_kernel_values  # no scalars of its own


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def hear(k, p, params, views):
    """What each agent knows of the others at step k, from the positions p (n, dim, m):
    with a perfect link all of it, at once; views (n, n, dim) are left as the step's
    perception wrote them."""
    return
