"""The law stage of the step (SPEC R15 (3)): every agent's desired velocity, by its law.

Phase 1 is law (9) for every formation law (SPEC R19); phase 2 calls the `command`
kernel of the run's law, `params.law` being its index in ctrsim.registry.LAWS, through a
dispatch generated from that tuple: a new law is one module and one registry line.
"""

from __future__ import annotations

from numba import njit

from ..registry import LAWS, dispatch
from .phases import PHASE_TRANSIT
from .transit import transit_command

# Phase-2 agent i's (vx, vy, vz, hx, hy) by law number `which`
_formation_command = dispatch([law.command for law in LAWS],
                              ("i", "p", "rank", "by_rank", "heading", "target", "params",
                               "table"),
                              "formation law")  # fmt: skip


@njit(cache=True, no_cfunc_wrapper=True)
def team_commands(p, params, team, plans, link):
    """Write every agent's desired velocity vbar u_d (m/s) for positions p (n, dim) into
    team.command (n, dim), and its law's unit planar direction into team.heading (n, 2:
    the memory of SPEC R14's guards), from the phases, ranks and target of team (a
    state.Team) and the waypoints of plans (a state.Plans). Under imperfect sensing
    (params.noisy) agent i's law sees its own view of the positions, team.views[i] (n,
    dim; ctrsim.engine.perception); when agents hear each other (params.hears, SPEC
    R29) its view and its beliefs of the ranks, link.rank_views[i] and link.order[i] (a
    state.Link). The vehicle model then turns commands into motion."""
    phase, rank, by_rank, heading = team.phase, team.rank, team.by_rank, team.heading
    target, command, view = team.target, team.command, team.views
    wps, n_wps, leg = plans.wps, plans.n_wps, plans.leg
    for i in range(p.shape[0]):
        q = view[i] if params.noisy or params.hears else p
        if params.hears:
            rank, by_rank = link.rank_views[i], link.order[i]
        if phase[i] == PHASE_TRANSIT:
            vx, vy = transit_command(i, q, wps, n_wps, leg, target, heading, params,
                                     plans.arcs, team.feed)  # fmt: skip
            vz, hx, hy = 0.0, vx / params.speed, vy / params.speed
        else:
            team.feed[i] = 0.0
            vx, vy, vz, hx, hy = _formation_command(params.law, i, q, rank, by_rank, heading,
                                                    target, params, team.phase_table)  # fmt: skip
        command[i, 0] = vx
        command[i, 1] = vy
        if command.shape[1] == 3:
            command[i, 2] = vz
        heading[i, 0] = hx
        heading[i, 1] = hy
