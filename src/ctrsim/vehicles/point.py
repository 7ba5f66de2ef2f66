"""The paper's point model (1), SPEC R16 "point": the velocity is the command."""

from __future__ import annotations

from numba import njit


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def move(p, command, params, nxt):
    """Explicit Euler (SPEC R15 (4)): nxt = p + dt v with v the command (n, dim, m/s)."""
    dt = params.dt
    for i in range(p.shape[0]):
        for c in range(p.shape[1]):
            nxt[i, c] = p[i, c] + dt * command[i, c]
