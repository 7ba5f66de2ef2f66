"""The paper's point model (1), SPEC R16 "point": the heading changes instantly; in still
air the velocity is the command, in wind the heading corrects for it (R17).

A slot of ctrsim.registry.VEHICLES (the default vehicle.model).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from numba import njit

from ..values import no_kernel_values, no_problems
from .kernels import displace, point_kernel

if TYPE_CHECKING:
    from ..scenario import Scenario

NAME = "point"
CAPABILITIES: frozenset[str] = frozenset()
KERNEL_FIELDS: dict[str, float] = {}


@dataclass(frozen=True)
class Params:
    """The point model has no keys: it flies at agents.speed and turns at once."""


check = no_problems  # no bounds of its own
kernel_values = no_kernel_values  # no scalars of its own


def min_turn_radius(s: Scenario) -> float:
    """0 m: the heading changes instantly."""
    return 0.0


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def move(p, command, params, psi, omega, blow, nxt, heading_row, turn_row, forced, frame,
         feed):  # fmt: skip
    """Explicit Euler (SPEC R15 (4)): nxt = p + dt v, v the command (n, dim, m/s) in still
    air (params.calm), else the air velocity along R17's heading for the wind of the
    agent's frame (frame (n, 2), m/s: R26) plus the wind blowing (its mean plus this
    step's gust blow (n, 2)). The heading flown (rad) goes to heading_row and psi (n,);
    the point model turns instantly, so omega, turn_row and forced are left alone."""
    dt = params.dt
    for i in range(p.shape[0]):
        if params.calm:
            for c in range(p.shape[1]):
                nxt[i, c] = p[i, c] + dt * command[i, c]
            h = math.atan2(command[i, 1], command[i, 0])
        else:
            dx, dy, h = point_kernel(command[i, 0], command[i, 1], frame[i, 0],
                                     frame[i, 1], params.wind_x + blow[i, 0],
                                     params.wind_y + blow[i, 1], dt)  # fmt: skip
            displace(p, nxt, i, dx, dy, command, dt)
        heading_row[i] = h
        psi[i] = h
