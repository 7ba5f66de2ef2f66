"""The compiled step loop (SPEC R15): whole steps in one numba call, fresh plans aside.

run_steps runs steps k .. k_end - 1 of the compiled engine on the arrays of a sim._Run:
(1) cells, distances, phase switches and ranks (R9), the R8 deadlock check, (2) each
phase-1 agent's sensing (R1-R3) and the R6 test of whether a fresh plan is due, (3) and
(4) the laws and the Euler step. A due plan that the PlanMemo holds (an equal map, the
same cell) is installed here; any other returns EXIT_REPLAN with the agent in cursor,
and the caller plans in Python and resumes the same step from the next agent. Events go
to an integer log (rows step, agent, kind, a, b, with one float each in log_x) that the
caller turns into Event objects at every return; EXIT_ROOM asks it to empty the log.
"""

from __future__ import annotations

import math

from numba import njit

from .control.team import PHASE_FORMATION, PHASE_TRANSIT, team_step
from .deadlock import MAX_GROWTH, _update
from .gridmap import FINGERPRINT, N_DIFF, _sync_plan, sense_agent
from .planning import _plan_clear, memo_reuse

EXIT_DONE, EXIT_REPLAN, EXIT_ROOM = 0, 1, 2
STEP, AGENT, N_LOG = 0, 1, 2  # the cursor array: where the loop stands, rows of log used
# kinds of logged events; a and b of each row
PHASE_SWITCH = 0  # a: the rank
DEADLOCK = 1  # log_x: the best distance
RESOLUTION = 2  # a: the growth in cells
REPLAN = 3  # a: the reason (REASONS), b: the memo slot of the plan
NO_PATH = 4  # a: 1 when a previous plan is kept, 0 when the agent flies at the target
REASONS = ("initial", "map-change", "conflict")
ROWS_PER_AGENT = 4  # at most one switch, two deadlock rows and one plan per agent and step


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def _log(log, log_x, cursor, k, agent, kind, a, b, x):
    """Append one event row."""
    r = cursor[N_LOG]
    log[r, 0] = k
    log[r, 1] = agent
    log[r, 2] = kind
    log[r, 3] = a
    log[r, 4] = b
    log_x[r] = x
    cursor[N_LOG] = r + 1


@njit(cache=True, no_cfunc_wrapper=True)
def _locate(p, x0, y0, res, last_cell, gx, gy, cells, d):
    """Each agent's grid cell (clipped to the grid) into cells, its horizontal distance
    to p_g (in 3D: to the cylinder's axis) into d."""
    for i in range(p.shape[0]):
        cells[i, 0] = min(max(math.floor((p[i, 0] - x0) / res), 0), last_cell[0])
        cells[i, 1] = min(max(math.floor((p[i, 1] - y0) / res), 0), last_cell[1])
        d[i] = math.hypot(p[i, 0] - gx, p[i, 1] - gy)


@njit(cache=True, no_cfunc_wrapper=True)
def _detected_cells(p, cells, i, r_d2, growth, last_cell, out):
    """Write into out the cells of the agents within r_d of agent i (R1: in space in 3D),
    each as the (2 g + 1)^2 block of its R8 growth g clipped to the grid; return the count."""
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


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def _switch_phases(k, d, radius, phase, in_transit, rank, by_rank, log, log_x, cursor):
    """SPEC R9: phase-1 agents within D of p_g switch to phase 2 and take the next rank;
    ties in one step go to the lower index."""
    ranked = 0
    for i in range(rank.shape[0]):  # not rank.max(): numba's takes a second to compile
        ranked = max(ranked, rank[i])
    switched = False
    for i in range(d.shape[0]):
        if phase[i] == PHASE_TRANSIT and d[i] <= radius:
            phase[i] = PHASE_FORMATION
            in_transit[i] = False
            ranked += 1
            rank[i] = ranked
            switched = True
            _log(log, log_x, cursor, k, i, PHASE_SWITCH, ranked, 0, 0.0)
    if switched:
        _order_by_rank(rank, by_rank)


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def _check_deadlocks(k, d, in_transit, detector, window, threshold, hits, resolve, growth,
                     remember, log, log_x, cursor):  # fmt: skip
    """SPEC R8: log the phase-1 agents in deadlock; when resolving, grow each one's
    avoidance block (Remark 3) and make it keep the static obstacles it has seen."""
    best, ring, since = detector
    for h in range(_update(k, d, in_transit, best, ring, since, window, threshold, hits)):
        i = hits[h]
        _log(log, log_x, cursor, k, i, DEADLOCK, 0, 0, best[i])
        if resolve:
            growth[i] = min(growth[i] + 1, MAX_GROWTH)
            remember[i] = True
            _log(log, log_x, cursor, k, i, RESOLUTION, growth[i], 0, 0.0)


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def _needs_plan(i, ci, cj, on_conflict, attempted, failed, failed_cell, colour, state, plans):
    """SPEC R6: is a fresh plan due? A failed attempt (R7) is retried once the map or the
    agent's cell has changed, since on the same map from the same cell it would fail again."""
    if not attempted[i]:
        return True
    changed = state[i, N_DIFF] > 0
    if failed[i]:
        return changed or ci != failed_cell[i, 0] or cj != failed_cell[i, 1]
    if not on_conflict:
        return changed
    wcell, n_wps, leg, escape, n_escape = plans[1:]
    free = escape[i, : n_escape[i]]
    return not _plan_clear(colour[i], wcell[i, : n_wps[i]], leg[i], ci, cj, free)


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def _install_kept(i, s, k, ci, cj, on_conflict, attempted, failed, failed_cell, plans, kept,
                  log, log_x, cursor):  # fmt: skip
    """Give agent i the plan of memo slot s (SPEC R6: it equals a fresh one) and log it;
    a kept 'no path' is handled as R7."""
    wps, wcell, n_wps, leg, escape, n_escape = plans
    kept_n_wp, kept_wp, kept_xy, kept_n_escape, kept_escape = kept
    reason = 0 if not attempted[i] else (2 if on_conflict and n_wps[i] > 0 else 1)
    attempted[i] = True
    m = kept_n_wp[s]
    if m == 0:
        failed[i] = True
        failed_cell[i, 0] = ci
        failed_cell[i, 1] = cj
        _log(log, log_x, cursor, k, i, NO_PATH, 1 if n_wps[i] > 0 else 0, 0, 0.0)
        return
    failed[i] = False
    for r in range(m):
        for c in range(2):
            wcell[i, r, c] = kept_wp[s, r, c]
            wps[i, r, c] = kept_xy[s, r, c]
    e = kept_n_escape[s]
    for r in range(e):
        for c in range(2):
            escape[i, r, c] = kept_escape[s, r, c]
    n_escape[i] = e
    n_wps[i] = m
    leg[i] = 1 if m > 1 else 0
    _log(log, log_x, cursor, k, i, REPLAN, reason, s, 0.0)


@njit(cache=True, no_cfunc_wrapper=True)
def run_steps(k, first, k_end, steps, dt, on_conflict, deadlock, scalars, positions, phase_log,
              map_constants, maps, agents, plans, team, detector, memo, log, log_x,
              cursor):  # fmt: skip
    """Run steps k .. k_end - 1 (step `steps` only switches phases), starting step k at
    phase-1 agent `first` (0: from the top); return EXIT_DONE, EXIT_REPLAN or EXIT_ROOM
    with the loop's place in cursor. The argument tuples are sim._Run's arrays."""
    switch_radius, r_d2, window, threshold = scalars
    truth, r_d, x0, y0, res, m_cells = map_constants
    seen, black, near, colour, plan, dirty, dirty_list, state = maps[:8]
    sources, n_sources, last, has_last = maps[8:]
    attempted, failed, failed_cell, remember, growth = agents
    wps, n_wps, leg = plans[0], plans[2], plans[3]
    phase, in_transit, rank, by_rank, heading, target, params, v = team[:8]
    cells, distance, detected, last_cell = team[8:]
    keys, tags, slots, copies, counts = memo[:5]
    n = positions.shape[1]
    while k < k_end:
        cursor[STEP] = k
        p = positions[k]
        if first == 0:
            if cursor[N_LOG] + ROWS_PER_AGENT * n > log.shape[0]:
                return EXIT_ROOM
            _locate(p, x0, y0, res, last_cell, target[0], target[1], cells, distance)
            _switch_phases(k, distance, switch_radius, phase, in_transit, rank, by_rank, log,
                           log_x, cursor)  # fmt: skip
            for i in range(n):  # not phase_log[k] = phase: seconds of compiling
                phase_log[k, i] = phase[i]
            if k == steps:
                k += 1
                break
            if deadlock > 0:
                _check_deadlocks(k, distance, in_transit, detector[:3], window, threshold,
                                 detector[3], deadlock == 2, growth, remember, log, log_x,
                                 cursor)  # fmt: skip
        for i in range(first, n):
            if not in_transit[i]:
                continue
            g = _detected_cells(p, cells, i, r_d2, growth, last_cell, detected)
            sense_agent(i, p[i, 0], p[i, 1], detected[:g], remember[i], truth, r_d, x0, y0,
                        res, m_cells, seen, black, near, colour, plan, dirty, dirty_list,
                        state, sources, n_sources, last, has_last)  # fmt: skip
            ci, cj = cells[i, 0], cells[i, 1]
            if not _needs_plan(i, ci, cj, on_conflict, attempted, failed, failed_cell, colour,
                               state, plans):  # fmt: skip
                continue
            s = memo_reuse(keys, tags, slots, copies, counts, state[i, FINGERPRINT], ci, cj,
                           colour[i])  # fmt: skip
            if s < 0:
                cursor[AGENT] = i
                return EXIT_REPLAN
            _sync_plan(colour[i], plan[i], dirty[i], dirty_list[i], state[i])
            _install_kept(i, s, k, ci, cj, on_conflict, attempted, failed, failed_cell, plans,
                          memo[5:], log, log_x, cursor)  # fmt: skip
        first = 0
        team_step(p, phase, rank, by_rank, heading, wps, n_wps, leg, target, params, dt, v,
                  positions[k + 1])  # fmt: skip
        k += 1
    cursor[STEP] = k
    return EXIT_DONE
