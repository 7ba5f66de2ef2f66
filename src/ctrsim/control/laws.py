"""The law stage of the step (SPEC R15 (3)): every agent's desired velocity, by its law.

Phase 1 is law (9) for every formation law (SPEC R19); phase 2 dispatches on
`params.law`, an index into LAWS, the names the scenario schema accepts for
`formation.law`. A new law is one module with a `command(i, p, params, team)` kernel of
the same form as control.paper's, its name appended to LAWS, and its branch in
`_formation_command`.
"""

from __future__ import annotations

from numba import njit

from . import paper
from .phases import PHASE_TRANSIT
from .transit import transit_command

LAWS = ("paper",)  # formation.law names; a law's index is its id in Params.law


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def _formation_command(i, p, params, team):
    """Phase-2 agent i's (vx, vy, vz, hx, hy) by the run's law."""
    return paper.command(i, p, params, team)


@njit(cache=True, no_cfunc_wrapper=True)
def team_commands(p, params, team, plans):
    """Write every agent's desired velocity vbar u_d (m/s) for positions p (n, dim) into
    team.command (n, dim), and its law's unit planar direction into team.heading (the
    memory of SPEC R14's guards). The vehicle model then turns commands into motion."""
    command = team.command
    for i in range(p.shape[0]):
        if team.phase[i] == PHASE_TRANSIT:
            vx, vy = transit_command(i, p, params, team, plans)
            vz, hx, hy = 0.0, vx / params.speed, vy / params.speed
        else:
            vx, vy, vz, hx, hy = _formation_command(i, p, params, team)
        command[i, 0] = vx
        command[i, 1] = vy
        if command.shape[1] == 3:
            command[i, 2] = vz
        team.heading[i, 0] = hx
        team.heading[i, 1] = hy
