"""The compiled step (SPEC R15): the one implementation of the step rules, in numba.

run_steps runs steps k .. k_end - 1 of a run on its state.RunState, as named stages: (1)
each agent's cell and distance, phase switches and ranks (R9), the link (R29: what each
agent has heard, the ranks claimed), the R8 deadlock check; (2) the controller: each
phase-1 agent senses (R1-R3) and, when R6 says a plan is due, takes a plan the memo
holds (an equal map, the same cell); (3) the laws (R19: the run's law) write each
agent's desired velocity; (4) the plant, the run's vehicle model, moves the agents. A
due plan the memo does not hold returns EXIT_REPLAN with the agent in the log's cursor:
the caller plans in Python (ctrsim.engine.run) and resumes the same step from the next
agent. Events go to the integer log (ctrsim.engine.events) that the caller turns into
Event objects at every return; EXIT_ROOM asks it to empty the log.

run_steps reads the records' fields by name once per call and hands the stages the
arrays they work on. (numba copies a record whole wherever it is passed: a record in a
stage called per agent or inlined per step costs a reference count per array it holds,
each time, and seconds of compiling.) The stages called only when a plan is due take
records.
"""

from __future__ import annotations

import math

from numba import njit

from ..control.formation import within_kernel
from ..control.laws import team_commands
from ..control.transit import first_leg
from ..geometry import clipped_cell_kernel
from ..planning import memo_reuse
from .deadlock import MAX_GROWTH, detect
from .due import needs_plan
from .events import DEADLOCK, NO_PATH, REPLAN, RESOLUTION, log_event
from .gridmap import sense_agent, sync_plan
from .perception import perceive, sensed_cells
from .plant import move
from .ranks import log_news, switch_phases
from .separation import separate
from .stages import airspeeds, frame_winds, hear, move_target, refresh_table
from .state import (
    AGENT,
    FINGERPRINT,
    N_DIFF,
    N_LOG,
    PAUSE,
    PAUSE_ASKED,
    PAUSED,
    ROWS_PER_AGENT,
    STEP,
    Agents,
    Craft,
    Detector,
    Link,
    Log,
    Maps,
    Memo,
    Params,
    Plans,
    Team,
    Trajectory,
)

EXIT_DONE, EXIT_REPLAN, EXIT_ROOM, EXIT_PAUSED, EXIT_NONFINITE = 0, 1, 2, 3, 4


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def _locate(p, x0, y0, res, last_cell, target, cells, distance):
    """Each agent's grid cell (clipped to the grid) into cells, its horizontal distance to
    p_g (in 3D: to the cylinder's axis) into distance."""
    for i in range(p.shape[0]):
        cells[i, 0], cells[i, 1] = clipped_cell_kernel(p[i, 0], p[i, 1], x0, y0, res,
                                                       last_cell[0], last_cell[1])  # fmt: skip
        distance[i] = math.hypot(p[i, 0] - target[0], p[i, 1] - target[1])


@njit(cache=True, no_cfunc_wrapper=True)
def detected_cells(p, i, r_d2, growth, cells, last_cell, out, missed):
    """Write into out the cells of the agents within r_d of agent i (R1: in space in 3D)
    and not missed (missed (n,) bool, SPEC R22), each as the (2 g + 1)^2 block of its R8
    growth g clipped to the grid (cells: each agent's cell as i places it); return the
    count."""
    m = 0
    for j in range(p.shape[0]):
        if j == i or missed[j] or not within_kernel(p, i, j, r_d2):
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
def _check_deadlocks(k, distance, in_transit, best, ring, since, hits, params, growth,
                     remember, rows, xs, cursor):  # fmt: skip
    """SPEC R8: log the phase-1 agents in deadlock; when resolving, grow each one's
    avoidance block (Remark 3) and make it keep the static obstacles it has seen."""
    found = detect(k, distance, in_transit, best, ring, since, hits, params.window,
                   params.threshold)  # fmt: skip
    for h in range(found):
        i = hits[h]
        log_event(rows, xs, cursor, k, i, DEADLOCK, 0, 0, best[i])
        if params.deadlock == 2:
            growth[i] = min(growth[i] + 1, MAX_GROWTH)
            remember[i] = True
            log_event(rows, xs, cursor, k, i, RESOLUTION, growth[i], 0, 0.0)


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def install_kept(i, s, k, ci, cj, on_conflict, attempted, failed, failed_cell, wps, wcell,
                 n_wps, leg, escape, n_escape, arcs, kept_n_wp, kept_wp, kept_xy, kept_n_escape,
                 kept_escape, rows, xs, cursor, plan_goal, goal):  # fmt: skip
    """Give agent i the plan of memo slot s (SPEC R6: it equals a fresh one) to the goal
    cell goal (2,) and log it; a kept 'no path' is handled as R7. The arrays are the
    fields of that name of a state.Agents, a state.Plans, a state.Memo and a state.Log
    (rows, xs: its x)."""
    reason = replan_reason(attempted[i], on_conflict, n_wps[i] > 0)
    attempted[i] = True
    plan_goal[i, 0] = goal[0]
    plan_goal[i, 1] = goal[1]
    m = kept_n_wp[s]
    if m == 0:
        failed[i] = True
        failed_cell[i, 0] = ci
        failed_cell[i, 1] = cj
        log_event(rows, xs, cursor, k, i, NO_PATH, 1 if n_wps[i] > 0 else 0, 0, 0.0)
        return
    failed[i] = False
    install_plan(i, kept_xy[s, :m], kept_wp[s, :m], kept_escape[s, : kept_n_escape[s]],
                 kept_xy[s, :0], wps, wcell, n_wps, leg, escape, n_escape, arcs)  # fmt: skip
    log_event(rows, xs, cursor, k, i, REPLAN, reason, s, 0.0)


@njit(cache=True, no_cfunc_wrapper=True)
def replan_reason(attempted, on_conflict, had_plan):
    """Why an agent plans (an index of events.REASONS): its first plan, a plan made
    because its plan's segment is blocked (on-conflict, with a plan), or its map changed
    (SPEC R6)."""
    if not attempted:
        return 0
    return 2 if on_conflict and had_plan else 1


@njit(cache=True, no_cfunc_wrapper=True)
def install_plan(i, targets, cells, escape_cells, arc_rows, wps, wcell, n_wps, leg, escape,
                 n_escape, arcs):  # fmt: skip
    """Agent i flies a plan from its first leg (law (9) heads for W_2, SPEC R5): its
    waypoints targets (m, 2), in m, in cells (m, 2) and its R4b escape prefix escape_cells
    (e, 2), into the rows i of a state.Plans' arrays (room for them is the caller's). A
    hybrid plan (SPEC R25) gives its arcs, arc_rows (m, 3: psi, curvature, length; (0,
    3) for a grid plan), and is flown from its first arc, the agent's own pose."""
    m, e = targets.shape[0], escape_cells.shape[0]
    for r in range(m):
        for c in range(2):
            wps[i, r, c] = targets[r, c]
            wcell[i, r, c] = cells[r, c]
        for c in range(arc_rows.shape[1] if arc_rows.shape[0] == m else 0):
            arcs[i, r, c] = arc_rows[r, c]
    for r in range(e):
        for c in range(2):
            escape[i, r, c] = escape_cells[r, c]
    n_escape[i] = e
    n_wps[i] = m
    leg[i] = 0 if arc_rows.shape[0] == m else first_leg(m)


@njit(cache=True, no_cfunc_wrapper=True)
def _steer(speed, steer, steered, heading, command, feed):
    """A caller's directions (ctrsim.Simulation.step) in place of the steered agents'
    laws: the planar command along u at the law's own horizontal speed (vbar in 2D; in
    3D what the climb law leaves of it, its vz kept; vbar if the law's is 0), no R25
    feed-forward turn rate; the law's memory of its last direction (R14) becomes u."""
    for i in range(steered.shape[0]):
        if steered[i]:
            feed[i] = 0.0
            h = math.hypot(command[i, 0], command[i, 1])
            h = h if h > 0.0 else speed
            command[i, 0] = h * steer[i, 0]
            command[i, 1] = h * steer[i, 1]
            heading[i, 0] = steer[i, 0]
            heading[i, 1] = steer[i, 1]


@njit(cache=True, no_cfunc_wrapper=True)
def _fly(k, params, team, craft, trajectory, log):
    """Stage (4) of step k: a caller's directions in place of the steered agents' laws,
    each agent's frame (R26) and airspeed (R27), then the vehicle model moves every
    agent from its row k to row k + 1 (state.Team, state.Craft and state.Trajectory
    records; a separating turn of SPEC R25b is logged in the state.Log log)."""
    positions, turns, air = trajectory.positions, trajectory.turn_rate, trajectory.airspeed
    held = positions.shape[0]
    _steer(params.speed, team.steer, team.steered, team.heading, team.command, team.feed)
    frame_winds(params, team.phase, team.target_velocity, team.frame_wind)
    if params.band:
        airspeeds(params, team.command, team.frame_wind, air[k % air.shape[0]])
    if params.separation:  # SPEC R25b: turn-limited agents keep apart by prediction
        separate(k, positions[k % held], params, team.command, team.frame_wind, team.feed,
                 craft.psi, craft.omega, craft.forced, team.avoid, team.avoiding, log.rows,
                 log.x, log.cursor)  # fmt: skip
    rates = team.avoid if params.separation else craft.forced
    move(params.model, positions[k % held], team.command, params, craft.psi, craft.omega,
         craft.gusts[k % craft.gusts.shape[0]], positions[(k + 1) % held],
         trajectory.heading[k % held], turns[k % turns.shape[0]], rates, team.frame_wind,
         team.feed)  # fmt: skip


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def _all_finite(row):
    """Is every coordinate of row (n, dim) finite?"""
    for i in range(row.shape[0]):
        for d in range(row.shape[1]):
            if not math.isfinite(row[i, d]):
                return False
    return True


@njit(cache=True, no_cfunc_wrapper=True)
def run_steps(flat_state, k, first, k_end, hearing):
    """Run steps k .. k_end - 1 (step `steps` only switches phases) of the run whose
    state.flat(state) is flat_state, starting step k at phase-1 agent `first` (0: from the
    top); return EXIT_DONE, EXIT_REPLAN, EXIT_ROOM, EXIT_PAUSED (a step paused after
    its laws, Simulation.law_commands) or EXIT_NONFINITE (a position the plant wrote is
    not finite: the run stops before any stage takes a cell of it) with the loop's place
    in state.log.cursor.

    hearing is the link slot's index (registry.LINKS) when agents hear each other
    (SPEC R29), else None: numba then prunes the link stage before typing it, so a run
    with the paper's perfect link compiles none of the radio's kernels (a third of the
    step's compile).

    Each step runs the named stages of SPEC R15: (0) the target moves (R26); (1) cells
    and distances, perception (R22), phases and ranks (R9), what each agent has heard
    and the ranks it claims (R29, by the run's link), deadlocks (R8); (2) each phase-1
    agent senses and plans when due (R1-R7); (3) the laws, each agent's command; (4)
    the vehicle model moves the agents (R16-R18)."""
    f = flat_state  # the records again, in RunState's order (see state.flat)
    params, maps, agents, plans = Params(*f[0]), Maps(*f[1]), Agents(*f[2]), Plans(*f[3])
    team, detector, memo, log = Team(*f[4]), Detector(*f[5]), Memo(*f[6]), Log(*f[7])
    trajectory, craft, link = Trajectory(*f[8]), Craft(*f[9]), Link(*f[10])
    positions, phase_log = trajectory.positions, trajectory.phase
    heading_log, turn_log, estimate = trajectory.heading, trajectory.turn_rate, trajectory.estimate
    psi = craft.psi
    phase, in_transit, rank, by_rank = team.phase, team.in_transit, team.rank, team.by_rank
    cells, distance, detected, last_cell = team.cells, team.distance, team.detected, team.last_cell
    attempted, failed, failed_cell = agents.attempted, agents.failed, agents.failed_cell
    remember, growth = agents.remember, agents.growth
    wcell, n_wps, leg, escape, n_escape = (plans.wcell, plans.n_wps, plans.leg, plans.escape,
                                           plans.n_escape)  # fmt: skip
    truth, seen, black, near, colour = maps.truth, maps.seen, maps.black, maps.near, maps.colour
    status, sources, n_sources, last, has_last = (maps.status, maps.sources, maps.n_sources,
                                                  maps.last, maps.has_last)  # fmt: skip
    keys, tags, slots, copies, counts = memo.keys, memo.tags, memo.slots, memo.copies, memo.counts
    kept_n_wp, kept_wp, kept_xy = memo.kept_n_wp, memo.kept_wp, memo.kept_xy
    kept_n_escape, kept_escape = memo.kept_n_escape, memo.kept_escape
    plan, dirty, dirty_list, wps = maps.plan, maps.dirty, maps.dirty_list, plans.wps
    target = team.target
    rows, xs, cursor = log.rows, log.x, log.cursor
    best, ring, since, hits = detector.best, detector.ring, detector.since, detector.hits
    n, held = positions.shape[1], positions.shape[0]  # step k's row: k % held (recording)
    if cursor[PAUSE] == PAUSED:  # a step paused after its laws resumes with its flight
        cursor[PAUSE] = 0
        _fly(k, params, team, craft, trajectory, log)
        k += 1
        if not _all_finite(positions[k % held]):
            cursor[STEP] = k
            return EXIT_NONFINITE
    while k < k_end:
        cursor[STEP] = k
        p = positions[k % held]
        if first == 0:  # (1) cells and distances, phases and ranks, deadlocks
            if cursor[N_LOG] + ROWS_PER_AGENT * n > rows.shape[0]:
                return EXIT_ROOM
            move_target(
                params.target_motion, k, params, target, team.target_velocity, team.track
            )  # (0) p_g at step k, and its cell: the plans' goal
            team.goal[0], team.goal[1] = clipped_cell_kernel(target[0], target[1], maps.x0,
                                                             maps.y0, maps.res, last_cell[0],
                                                             last_cell[1])  # fmt: skip
            if params.time_spacing:  # the time phases of the target's frame (R28)
                refresh_table(params, team.target_velocity, team.table_wind, team.phase_table)
            _locate(p, maps.x0, maps.y0, maps.res, last_cell, target, cells, distance)
            if params.noisy:  # each agent's view of the team (SPEC R22)
                perceive(k, p, params, team.views, estimate[k % estimate.shape[0]], cells,
                         maps.x0, maps.y0, maps.res, last_cell)  # fmt: skip
            switch_phases(k, distance, params.switch_radius, phase, in_transit, rank, by_rank,
                          params.hears, link.entered, rows, xs, cursor)  # fmt: skip
            if hearing is not None:  # what each heard (R29), by the link slot hearing
                hear(hearing, k, p, params, team, link, trajectory)
                log_news(k, link.news, rows, xs, cursor)
            for i in range(n):  # not phase_log[k] = phase: seconds of compiling
                phase_log[k % held, i] = phase[i]
            if k == params.steps:  # the last step: the heading it ends with
                for i in range(n):
                    heading_log[k % held, i] = psi[i]
                    turn_log[k % turn_log.shape[0], i] = math.nan
                k += 1
                break
            if params.deadlock > 0:
                _check_deadlocks(k, distance, in_transit, best, ring, since, hits, params,
                                 growth, remember, rows, xs, cursor)  # fmt: skip
        for i in range(first, n):  # (2) each phase-1 agent senses, then plans when due
            if not in_transit[i]:
                continue
            placed = cells
            if params.noisy:
                sensed_cells(k, i, team.views, params, maps.x0, maps.y0, maps.res, last_cell,
                             team.seen_cells, team.missed)  # fmt: skip
                placed = team.seen_cells
            g = detected_cells(p, i, params.r_d2, growth, placed, last_cell, detected,
                               team.missed)  # fmt: skip
            sense_agent(i, p[i, 0], p[i, 1], detected[:g], remember[i], truth, maps.r_d,
                        maps.x0, maps.y0, maps.res, maps.margin, seen, black, near, colour,
                        plan, dirty, dirty_list, status, sources, n_sources, last,
                        has_last, params.miss, params.seed, k)  # fmt: skip
            ci, cj = cells[i, 0], cells[i, 1]
            changed = status[i, N_DIFF] > 0
            if not needs_plan(i, ci, cj, params.on_conflict, attempted, failed, failed_cell,
                               changed, colour[i], wcell, n_wps, leg, escape, n_escape,
                               agents.plan_goal, team.goal, wps, plans.arcs,
                               (maps.x0, maps.y0, maps.res, p[i, 0], p[i, 1]),
                               params.hybrid, plans.commit, plans.loiter,
                               (params.known, params.ahead, params.plan_curvature)):  # fmt: skip
                continue
            s = -1  # a hybrid plan starts from the agent's pose: planned in Python (R25)
            if not params.hybrid:
                s = memo_reuse(keys, tags, slots, copies, counts, status[i, FINGERPRINT], ci,
                               cj, team.goal[0], team.goal[1], colour[i])  # fmt: skip
            if s < 0:
                cursor[AGENT] = i
                return EXIT_REPLAN
            sync_plan(colour[i], plan[i], dirty[i], dirty_list[i], status[i])
            install_kept(i, s, k, ci, cj, params.on_conflict, attempted, failed, failed_cell,
                         wps, wcell, n_wps, leg, escape, n_escape, plans.arcs, kept_n_wp,
                         kept_wp, kept_xy, kept_n_escape, kept_escape, rows, xs, cursor,
                         agents.plan_goal, team.goal)  # fmt: skip
        first = 0
        team_commands(p, params, team, plans, link)  # (3) the laws: each agent's command
        if cursor[PAUSE] == PAUSE_ASKED:  # the laws' commands, before they are flown
            cursor[PAUSE] = PAUSED
            return EXIT_PAUSED
        _fly(k, params, team, craft, trajectory, log)  # (4) the vehicle model moves them
        k += 1
        if not _all_finite(positions[k % held]):
            cursor[STEP] = k
            return EXIT_NONFINITE
    cursor[STEP] = k
    return EXIT_DONE
