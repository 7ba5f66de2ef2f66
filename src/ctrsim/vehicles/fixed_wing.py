"""The fixed-wing model, SPEC R16 "fixed-wing": constant airspeed, a turn rate limited to
omega_max = vbar / R_min and following its command through a first-order lag, the arc
integrated exactly, the heading correcting for the wind (R17)."""

from __future__ import annotations

from numba import njit

from .kernels import displace, fixed_wing_kernel


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def move(p, command, params, psi, omega, blow, nxt, heading_row, turn_row, forced):
    """One step for every agent: the positions after dt into nxt (n, dim) from p and the
    commands (n, dim, m/s; in 3D the climb is the command's); the heading (rad) at the
    step's start into heading_row, the turn rate flown (rad/s) into turn_row, and the
    state psi, omega (n,) moved on; forced (n, rad/s): turn-rate commands, nan for none."""
    dt = params.dt
    for i in range(p.shape[0]):
        dx, dy, flown, rate, after = fixed_wing_kernel(
            command[i, 0], command[i, 1], psi[i], omega[i], params.wind_x, params.wind_y,
            params.wind_x + blow[i, 0], params.wind_y + blow[i, 1], params.heading_gain,
            params.omega_max, params.lag, dt, forced[i])  # fmt: skip
        displace(p, nxt, i, dx, dy, command, dt)
        heading_row[i] = flown
        turn_row[i] = rate
        psi[i] = after
        omega[i] = rate
