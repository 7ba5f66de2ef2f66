"""The compiled step (SPEC R15): the one implementation of the step rules, in numba.

run_steps runs steps k .. k_end - 1 of a run on its state.RunState, as named stages:
(1) each agent's cell and distance, phase switches and ranks (R9), the R8 deadlock
check; (2) the controller: each phase-1 agent senses (R1-R3) and, when R6 says a plan is
due, takes a plan the memo holds (an equal map, the same cell); (3) the laws (R19: the
run's law) write each agent's desired velocity; (4) the plant, the run's vehicle model,
moves the agents. A due plan the memo does not hold returns EXIT_REPLAN with the agent
in the log's cursor: the caller plans in Python (ctrsim.sim) and resumes the same step
from the next agent. Events go to the integer log (ctrsim.events) that the caller turns
into Event objects at every return; EXIT_ROOM asks it to empty the log.
"""

from __future__ import annotations

import math

from numba import njit

from .control.laws import team_commands
from .control.phases import PHASE_FORMATION, PHASE_TRANSIT
from .deadlock import MAX_GROWTH, detect
from .events import DEADLOCK, NO_PATH, PHASE_SWITCH, REPLAN, RESOLUTION, log_event
from .gridmap import mark_planned, sense_agent
from .planning import memo_reuse, plan_clear
from .state import AGENT, FINGERPRINT, N_DIFF, N_LOG, ROWS_PER_AGENT, STEP
from .vehicles import move

EXIT_DONE, EXIT_REPLAN, EXIT_ROOM = 0, 1, 2


@njit(cache=True, no_cfunc_wrapper=True)
def locate(p, maps, team):
    """Each agent's grid cell (clipped to the grid) into team.cells, its horizontal
    distance to p_g (in 3D: to the cylinder's axis) into team.distance."""
    cells, last_cell, target = team.cells, team.last_cell, team.target
    for i in range(p.shape[0]):
        cells[i, 0] = min(max(math.floor((p[i, 0] - maps.x0) / maps.res), 0), last_cell[0])
        cells[i, 1] = min(max(math.floor((p[i, 1] - maps.y0) / maps.res), 0), last_cell[1])
        team.distance[i] = math.hypot(p[i, 0] - target[0], p[i, 1] - target[1])


@njit(cache=True, no_cfunc_wrapper=True)
def detected_cells(p, i, r_d2, growth, team):
    """Write into team.detected the cells of the agents within r_d of agent i (R1: in
    space in 3D), each as the (2 g + 1)^2 block of its R8 growth g clipped to the grid;
    return the count."""
    cells, last_cell, out = team.cells, team.last_cell, team.detected
    m = 0
    for j in range(p.shape[0]):
        if j == i:
            continue
        d2 = 0.0
        for c in range(p.shape[1]):
            d2 += (p[i, c] - p[j, c]) * (p[i, c] - p[j, c])
        if d2 > r_d2:
            continue
        g = growth[j]
        for di in range(-g, g + 1):
            a = cells[j, 0] + di
            if a < 0 or a > last_cell[0]:
                continue
            for dj in range(-g, g + 1):
                b = cells[j, 1] + dj
                if 0 <= b <= last_cell[1]:
                    out[m, 0] = a
                    out[m, 1] = b
                    m += 1
    return m


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def _order_by_rank(rank, by_rank):
    """by_rank: the agents by rank, then those without one by index (a stable argsort of
    rank with no rank last)."""
    n = rank.shape[0]
    at = 0
    for r in range(1, n + 1):
        for i in range(n):
            if rank[i] == r:
                by_rank[at] = i
                at += 1
    for i in range(n):
        if rank[i] == 0:
            by_rank[at] = i
            at += 1


@njit(cache=True, no_cfunc_wrapper=True)
def switch_phases(k, params, team, log):
    """SPEC R9: phase-1 agents within D of p_g switch to phase 2 and take the next rank;
    ties in one step go to the lower index."""
    phase, rank = team.phase, team.rank
    ranked = 0
    for i in range(rank.shape[0]):  # not rank.max(): numba's takes a second to compile
        ranked = max(ranked, rank[i])
    switched = False
    for i in range(rank.shape[0]):
        if phase[i] == PHASE_TRANSIT and team.distance[i] <= params.switch_radius:
            phase[i] = PHASE_FORMATION
            team.in_transit[i] = False
            ranked += 1
            rank[i] = ranked
            switched = True
            log_event(log, k, i, PHASE_SWITCH, ranked, 0, 0.0)
    if switched:
        _order_by_rank(rank, team.by_rank)


@njit(cache=True, no_cfunc_wrapper=True)
def check_deadlocks(k, params, team, agents, detector, log):
    """SPEC R8: log the phase-1 agents in deadlock; when resolving, grow each one's
    avoidance block (Remark 3) and make it keep the static obstacles it has seen."""
    found = detect(k, team.distance, team.in_transit, detector, params.window, params.threshold)
    for h in range(found):
        i = detector.hits[h]
        log_event(log, k, i, DEADLOCK, 0, 0, detector.best[i])
        if params.deadlock == 2:
            agents.growth[i] = min(agents.growth[i] + 1, MAX_GROWTH)
            agents.remember[i] = True
            log_event(log, k, i, RESOLUTION, agents.growth[i], 0, 0.0)


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def _needs_plan(i, ci, cj, on_conflict, agents, maps, plans):
    """SPEC R6: is a fresh plan due? A failed attempt (R7) is retried once the map or the
    agent's cell has changed, since on the same map from the same cell it would fail again."""
    if not agents.attempted[i]:
        return True
    changed = maps.status[i, N_DIFF] > 0
    if agents.failed[i]:
        return changed or ci != agents.failed_cell[i, 0] or cj != agents.failed_cell[i, 1]
    if not on_conflict:
        return changed
    free = plans.escape[i, : plans.n_escape[i]]
    return not plan_clear(maps.colour[i], plans.wcell[i, : plans.n_wps[i]], plans.leg[i], ci,
                          cj, free)  # fmt: skip


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def _install_kept(i, s, k, ci, cj, on_conflict, agents, plans, memo, log):
    """Give agent i the plan of memo slot s (SPEC R6: it equals a fresh one) and log it;
    a kept 'no path' is handled as R7."""
    reason = 0 if not agents.attempted[i] else (2 if on_conflict and plans.n_wps[i] > 0 else 1)
    agents.attempted[i] = True
    m = memo.kept_n_wp[s]
    if m == 0:
        agents.failed[i] = True
        agents.failed_cell[i, 0] = ci
        agents.failed_cell[i, 1] = cj
        log_event(log, k, i, NO_PATH, 1 if plans.n_wps[i] > 0 else 0, 0, 0.0)
        return
    agents.failed[i] = False
    for r in range(m):
        for c in range(2):
            plans.wcell[i, r, c] = memo.kept_wp[s, r, c]
            plans.wps[i, r, c] = memo.kept_xy[s, r, c]
    e = memo.kept_n_escape[s]
    for r in range(e):
        for c in range(2):
            plans.escape[i, r, c] = memo.kept_escape[s, r, c]
    plans.n_escape[i] = e
    plans.n_wps[i] = m
    plans.leg[i] = 1 if m > 1 else 0
    log_event(log, k, i, REPLAN, reason, s, 0.0)


@njit(cache=True, no_cfunc_wrapper=True)
def sense_and_plan(k, first, p, state):
    """The controller's sensing and planning (SPEC R1, R2, R6, R7, R13) for the phase-1
    agents from `first` on: each senses, and a due plan that the memo holds is installed.
    Returns the first agent whose due plan must be made afresh, or -1."""
    params, maps, agents, plans, team, memo = (state.params, state.maps, state.agents,
                                               state.plans, state.team, state.memo)  # fmt: skip
    for i in range(first, p.shape[0]):
        if not team.in_transit[i]:
            continue
        g = detected_cells(p, i, params.r_d2, agents.growth, team)
        sense_agent(i, p[i, 0], p[i, 1], team.detected[:g], agents.remember[i], maps)
        ci, cj = team.cells[i, 0], team.cells[i, 1]
        if not _needs_plan(i, ci, cj, params.on_conflict, agents, maps, plans):
            continue
        s = memo_reuse(memo, maps.status[i, FINGERPRINT], ci, cj, maps.colour[i])
        if s < 0:
            return i
        mark_planned(maps, i)
        _install_kept(i, s, k, ci, cj, params.on_conflict, agents, plans, memo, state.log)
    return -1


@njit(cache=True, no_cfunc_wrapper=True)
def run_steps(state, k, first, k_end):
    """Run steps k .. k_end - 1 (step `steps` only switches phases), starting step k at
    phase-1 agent `first` (0: from the top); return EXIT_DONE, EXIT_REPLAN or EXIT_ROOM
    with the loop's place in state.log.cursor."""
    params, team, log = state.params, state.team, state.log
    positions, phase_log = state.trajectory
    n = positions.shape[1]
    while k < k_end:
        log.cursor[STEP] = k
        p = positions[k]
        if first == 0:
            if log.cursor[N_LOG] + ROWS_PER_AGENT * n > log.rows.shape[0]:
                return EXIT_ROOM
            locate(p, state.maps, team)
            switch_phases(k, params, team, log)
            for i in range(n):  # not phase_log[k] = phase: seconds of compiling
                phase_log[k, i] = team.phase[i]
            if k == params.steps:
                k += 1
                break
            if params.deadlock > 0:
                check_deadlocks(k, params, team, state.agents, state.detector, log)
        waiting = sense_and_plan(k, first, p, state)
        if waiting >= 0:
            log.cursor[AGENT] = waiting
            return EXIT_REPLAN
        first = 0
        team_commands(p, params, team, state.plans)
        move(p, team.command, params, positions[k + 1])
        k += 1
    log.cursor[STEP] = k
    return EXIT_DONE
