"""The paper's formation law (Section III-B, SPEC section 4; in 3D, section 5) for one
agent: a slot of ctrsim.registry.LAWS (the default formation.law)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from numba import njit

from ..values import no_kernel_values, no_problems
from .altitude import altitude_kernel
from .formation import follower_kernel, leader_kernel, slot_kernel
from .ranks import lower_ranked

if TYPE_CHECKING:
    from ..scenario import Scenario

NAME = "paper"
CAPABILITIES: frozenset[str] = frozenset()
KERNEL_FIELDS: dict[str, float] = {}  # the law reads the core scalars only


@dataclass(frozen=True)
class Params:
    """The paper's law has no keys of its own: L_g, eps_g and eps_a are every law's."""


check = no_problems  # no bounds of its own (section 6 checks every law's keys)
kernel_values = no_kernel_values  # no scalars of its own


def smallest_circle(s: Scenario) -> float:
    """The tightest circle a follower flies (m): C(p_g, L_g) itself."""
    return s.formation.radius


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def command(i, p, rank, by_rank, heading, target, params, table):
    """Phase-2 agent i's velocity (m/s) from the positions p (n, dim) of the step, the
    ranks (n,), the agents by rank (n,), the previous unit headings (n, 2, SPEC R14),
    p_g (2,), the run's scalars and the time-phase table of the target's frame (SPEC
    R28; unused by this law): rank 1 the leader's law (10)-(14), the others the
    follower's (15)-(22) towards their R11 slot, avoiding every agent of lower rank
    (R12). Returns (vx, vy, vz) and the planar law's unit direction (hx, hy) (vz = 0 in
    2D; in 3D the altitude law (34)-(46) on top of the planar one, SPEC R5-3Db)."""
    speed = params.speed
    gx, gy = target[0], target[1]
    px, py = p[i, 0], p[i, 1]
    hx, hy = heading[i, 0], heading[i, 1]
    k = rank[i]
    if k == 1:
        vx, vy = leader_kernel(px, py, gx, gy, params.radius, params.eps_g, speed, hx, hy)
    else:
        leader = by_rank[0]
        sx, sy = slot_kernel(p[leader, 0], p[leader, 1], gx, gy, params.radius, p.shape[0], k)
        vx, vy = follower_kernel(px, py, sx, sy, p, lower_ranked(i, by_rank), params.l_a,
                                 params.eps_a, speed, hx, hy)  # fmt: skip
    ux, uy = vx / speed, vy / speed
    if p.shape[1] == 2:
        return vx, vy, 0.0, ux, uy
    wx, wy, wz = altitude_kernel(vx, vy, px, py, p[i, 2], gx, gy, params.altitude,
                                 params.eps_z, speed, params.climb)  # fmt: skip
    return wx, wy, wz, ux, uy
