"""When a phase-1 agent plans afresh (SPEC R6), inside the compiled step: a first plan,
a moved goal cell, a failed attempt retried, a changed map or a blocked plan, and for a
hybrid plan its committed horizon reached (R25's safety, ctrsim.planning.horizon)."""

from __future__ import annotations

from numba import njit

from ..control.transit import arc_projection
from ..planning import plan_clear
from ..planning.horizon import NONE, commit_row, horizon_due
from ..planning.hybrid import arcs_clear


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def needs_plan(i, ci, cj, on_conflict, attempted, failed, failed_cell, changed, colour, wcell,
                n_wps, leg, escape, n_escape, plan_goal, goal, wps, arcs, world, hybrid,
                commit, loiter, horizon):  # fmt: skip
    """SPEC R6: is a fresh plan due (changed: the map differs from the last attempt's)?
    A failed attempt (R7) is retried once the map or the agent's cell has changed, since
    on the same map from the same cell it would fail again. Any attempt is stale once
    the goal cell has moved since it was made (R26: a moving target). A hybrid plan's
    arcs (hybrid) are checked sampled (R25) from where the agent is, world the map's
    (x0, y0, res) and the agent's position (x, y); near its committed horizon (commit,
    loiter: state.Plans'; horizon: Params' known, ahead, plan_curvature) it commits
    further along the same plan or, when it cannot, plans afresh (R25's safety,
    ctrsim.planning.horizon)."""
    if not attempted[i]:
        return True
    if plan_goal[i, 0] != goal[0] or plan_goal[i, 1] != goal[1]:
        return True
    if hybrid and commit[i, 0] >= 0 and horizon_reached(i, colour, world, wps, arcs, n_wps, leg,
                                                     commit, loiter, horizon):  # fmt: skip
        return True
    if failed[i]:
        return changed or ci != failed_cell[i, 0] or cj != failed_cell[i, 1]
    if not on_conflict:
        return changed
    if hybrid:  # SPEC R25: the arcs still to fly, from where the agent is, sampled
        if not changed:
            return False  # the same map: the arcs are as free as when last checked
        r = leg[i]
        flown = 0.0
        if r < n_wps[i] - 1:
            flown = arc_projection(world[3], world[4], wps[i, r, 0], wps[i, r, 1],
                                   arcs[i, r, 0], arcs[i, r, 1], arcs[i, r, 2])[0]  # fmt: skip
        return not arcs_clear(colour, world[0], world[1], world[2], ci, cj, wps[i], arcs[i],
                              r, n_wps[i], flown)  # fmt: skip
    free = escape[i, : n_escape[i]]
    return not plan_clear(colour, wcell[i, : n_wps[i]], leg[i], ci, cj, free)


@njit(cache=True, no_cfunc_wrapper=True)
def horizon_reached(i, colour, world, wps, arcs, n_wps, leg, commit, loiter, horizon):
    """Is agent i at its committed horizon with no further row of its plan to commit
    to on its map colour? (R25's safety; arguments as needs_plan's.) Commits further
    when it can."""
    known, ahead, kmax = horizon
    m, r = n_wps[i], leg[i]
    due, flown = horizon_due(world[3], world[4], wps[i], arcs[i], m, r, commit[i, 0], ahead)
    if not due:
        return False
    row, turn = commit_row(colour, world[0], world[1], world[2], world[3], world[4], known,
                           wps[i], arcs[i], m, r, flown, ahead, kmax, not loiter[i])  # fmt: skip
    if row == NONE and turn == 0:
        return True
    commit[i, 0], commit[i, 1] = row, turn
    return False
