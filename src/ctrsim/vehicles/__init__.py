"""Vehicle models: how an agent moves given its law's desired velocity (SPEC section 8).

`params.model` is an index into registry.MODELS, the names the scenario schema accepts
for `vehicle.model`. A new model is one module with a `move(p, command, params, nxt)` kernel
of the same form as vehicles.point's, its name appended to MODELS, and its branch in
`move`.
"""

from __future__ import annotations

from numba import njit

from . import point


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def move(p, command, params, nxt):
    """The plant stage of the step (SPEC R15 (4)): write the positions after dt into nxt
    (n, dim) from the positions p (n, dim) and the commands (n, dim, m/s)."""
    point.move(p, command, params, nxt)
