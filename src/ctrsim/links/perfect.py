"""The paper's tacit perfect link (SPEC R29's default, `[comms]` absent): every agent
knows every other's state at once, at any range, so the laws read the positions of the
step (or, under imperfect sensing, each agent's view of them, R22) and nothing is heard.

A slot of ctrsim.registry.LINKS; ctrsim.links.radio is the lossy, delayed link of R29.
"""

from __future__ import annotations

from dataclasses import dataclass

from numba import njit

from ..values import no_kernel_values, no_problems

NAME = "perfect"
CAPABILITIES: frozenset[str] = frozenset()
KERNEL_FIELDS: dict[str, float] = {}


@dataclass(frozen=True)
class Params:
    """A perfect link has no keys."""


check = no_problems  # no bounds of its own
kernel_values = no_kernel_values  # no scalars of its own


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def hear(k, p, params, team, link, trajectory):
    """What each agent knows of the others at step k, from the positions p (n, dim, m):
    with a perfect link all of it, at once; team.views (n, n, dim) are left as the step's
    perception wrote them, the ranks as R9 gave them, and nothing is recorded."""
    return
