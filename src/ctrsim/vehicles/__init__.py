"""Vehicle models: how an agent moves given its law's desired velocity (SPEC section 8).

`params.model` is an index into registry.MODELS, the names the scenario schema accepts
for `vehicle.model`. A new model is one module with a `move(p, command, params, psi,
omega, blow, nxt, heading_row, turn_row)` kernel of the form of vehicles.point's, its
name appended to MODELS, and its branch in `move`. A model's state lives in
state.Craft; its scalar kernels in vehicles.kernels (the reference engine calls them).
"""

from __future__ import annotations

from numba import njit

from ..registry import MODELS
from . import fixed_wing, point

FIXED_WING = MODELS.index("fixed-wing")


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def move(p, command, params, psi, omega, blow, nxt, heading_row, turn_row, forced):
    """The plant stage of the step (SPEC R15 (4)): write the positions after dt into nxt
    (n, dim) from the positions p (n, dim) and the commands (n, dim, m/s), with the
    headings psi and turn rates omega (n,) of state.Craft, this step's gusts blow (n, 2,
    m/s), the trajectory's heading and turn-rate rows (n,) of the step, and the callers'
    turn-rate commands forced (n, rad/s, nan for none; fixed-wing only)."""
    if params.model == FIXED_WING:
        fixed_wing.move(p, command, params, psi, omega, blow, nxt, heading_row, turn_row, forced)
    else:
        point.move(p, command, params, psi, omega, blow, nxt, heading_row, turn_row, forced)
