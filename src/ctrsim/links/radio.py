"""A radio link (SPEC R29): range, losses in bursts, latency, jitter and a broadcast rate.

Each step, in the link stage (after the phase switches, before planning and the laws):

1. Every agent whose broadcast is due (every `period` steps, agent i at offset i) sends
   (stamp, its position as it estimates it, its ground velocity, phase, rank, the step it
   entered B(p_g, D)) to each agent within `comms.range`; each copy is lost by the pair's
   Gilbert chain (ctrsim.links.comms.loss_chain) or arrives after its delay,
   ceil((latency + u jitter) / dt) steps, u uniform in [0, 1).
2. Messages due are delivered; a receiver keeps the newest of each sender by stamp.
3. An agent that entered B(p_g, D) this step claims rank 1 + the number of agents it
   believes entered before it (in the order of R9: the step, then the index). When it
   believes another holds its rank and entered before it, it takes the lowest rank held
   by no agent it believes in: a conflict and a rank change.
4. Each agent's view of the others (Team.views) is what it senses where they are within
   r_d (sensing stays direct), elsewhere its belief propagated to now: a sender in phase 2
   within eps_g of C(p_g, L_g) rotated about p_g at vbar / L_g (under time spacing along
   its time phase at 1 / T), any other moved by its velocity times the message's age; nan
   where it has heard nothing. Its view of the ranks holds what it heard, its own rank,
   or 1 when it is a follower that believes in no leader (it flies the leader's law).

Every draw is ctrsim.engine.noise's counter hash of (sim.seed, step, receiver, source,
sender), the sources LOSS and DELAY of this module: a run is reproducible however it is
stepped. A slot of ctrsim.registry.LINKS, chosen when a [comms] key is given.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from numba import njit

from ..control.formation import within_kernel
from ..control.phases import PHASE_FORMATION
from ..control.ranks import order_by_rank
from ..control.time_phase import phase_angle_kernel, time_phase_kernel
from ..engine.noise import uniform
from .comms import Comms, check_comms, delay_steps, loss_chain, period, slots

_delay_steps = njit(cache=True, no_cfunc_wrapper=True)(delay_steps)  # the one rule, compiled

if TYPE_CHECKING:
    from ..scenario import Scenario

NAME = "radio"
CAPABILITIES = frozenset({"hears"})
KERNEL_FIELDS: dict[str, float] = {"comm_range": math.inf, "loss_fresh": 0.0,
                                   "loss_stay": 0.0, "loss_first": 0.0, "latency": 0.0,
                                   "jitter": 0.0, "period": 1, "inbox_slots": 1}  # fmt: skip
LOSS, DELAY = 5, 6  # the link's noise sources (R22's are 1-4)
# the fields of a message (Link.inbox, Link.belief): when it arrives (-1: none), when it
# was sent (-1: none), position, ground velocity, phase, rank (0: none), the step its
# sender entered B(p_g, D) (-1: not yet), and p_g when it was sent
ARRIVAL, STAMP, X, Y, Z, VX, VY, VZ, PHASE, RANK, ENTERED, GX, GY = range(13)


Params = Comms  # the [comms] table
check = check_comms


def kernel_values(s: Scenario) -> dict[str, object]:
    """The radio's scalars for the step, from scenario s's [comms] table."""
    c = s.comms
    fresh, stay = loss_chain(s)
    return {"comm_range": math.inf if c.range is None else float(c.range),
            "loss_fresh": fresh, "loss_stay": stay, "loss_first": float(c.loss or 0.0),
            "latency": float(c.latency or 0.0), "jitter": float(c.jitter or 0.0),
            "period": period(s), "inbox_slots": slots(s)}  # fmt: skip


@njit(cache=True, no_cfunc_wrapper=True)
def _send(k, slot, p, params, views, phase, rank, target, inbox, chain, counts, last_p,
          entered):  # fmt: skip
    """Step 1 of the module docstring: the broadcasts due at step k, into inbox's slot
    (the arrays of state.Team and state.Link of those names; target: p_g)."""
    n, dim = p.shape
    for j in range(n):
        if k % params.period != j % params.period:
            continue
        own = views[j, j] if params.noisy else p[j]
        for i in range(n):
            if i == j or not within_kernel(p, i, j, params.comm_range * params.comm_range):
                continue
            counts[0] += 1.0
            state = chain[i, j]
            chance = params.loss_first if state < 0 else (
                params.loss_stay if state == 1 else params.loss_fresh)  # fmt: skip
            lost = uniform(params.seed, k, i, LOSS, j) < chance
            chain[i, j] = 1 if lost else 0
            if lost:
                continue
            wait = params.latency + params.jitter * uniform(params.seed, k, i, DELAY, j)
            m = inbox[i, j, slot]
            m[ARRIVAL] = k + _delay_steps(wait, params.dt)
            m[STAMP] = k
            for c in range(3):
                m[X + c] = own[c] if c < dim else 0.0
                m[VX + c] = (p[j, c] - last_p[j, c]) / params.dt if c < dim else 0.0
            m[PHASE] = phase[j]
            m[RANK] = rank[j]  # as held before this step's claims (see _sent_ranks)
            m[ENTERED] = entered[j]
            m[GX] = target[0]
            m[GY] = target[1]


@njit(cache=True, no_cfunc_wrapper=True)
def _deliver(k, inbox, belief, heard, counts):
    """Step 2: the messages of inbox due by step k into belief, the newest of each
    sender; heard (n, n) is 1 where i received one from j; counts[1] counts them."""
    n = inbox.shape[0]
    for i in range(n):
        for j in range(n):
            heard[i, j] = 0
            for s in range(inbox.shape[2]):
                m = inbox[i, j, s]
                if 0 <= m[ARRIVAL] <= k:
                    heard[i, j] = 1
                    counts[1] += 1.0
                    if m[STAMP] > belief[i, j, STAMP]:
                        belief[i, j, :] = m
                    m[ARRIVAL] = -1.0


@njit(cache=True, no_cfunc_wrapper=True)
def _before(a_step, a, b_step, b):
    """Did agent a enter B(p_g, D) before agent b (SPEC R9's order: the step, then the
    index)?"""
    return a_step < b_step or (a_step == b_step and a < b)


@njit(cache=True, no_cfunc_wrapper=True)
def _claim(phase, rank, belief, news, entered):
    """Step 3: ranks claimed by the agents that entered B(p_g, D) and hold none, and
    conflicts resolved; what happened into news (n, 4): rank claimed, the agent heard
    holding its rank (-1: none), the rank it held, the rank it took."""
    n = rank.shape[0]
    news[:, 0] = 0
    news[:, 1] = -1
    for i in range(n):
        if phase[i] != PHASE_FORMATION or rank[i] != 0:
            continue
        ahead = 0
        for j in range(n):
            b = belief[i, j]
            if j != i and b[STAMP] >= 0 and b[ENTERED] >= 0:
                ahead += _before(b[ENTERED], j, entered[i], i)
        rank[i] = ahead + 1
        news[i, 0] = rank[i]
    for i in range(n):
        if rank[i] == 0:
            continue
        for j in range(n):
            b = belief[i, j]
            if j == i or b[STAMP] < 0 or b[RANK] != rank[i]:
                continue
            if _before(b[ENTERED], j, entered[i], i):
                news[i, 1], news[i, 2] = j, rank[i]
                rank[i] = _lowest_free(i, belief)
                news[i, 3] = rank[i]
                break


@njit(cache=True, no_cfunc_wrapper=True)
def _sent_ranks(k, slot, rank, inbox, belief):
    """The messages of step k (in inbox's slot) carry their senders' ranks as the link
    stage leaves them: at zero latency the step's entries are heard before the claims,
    and the claims go out in the same step (so a perfect link ranks as R9 does)."""
    n = rank.shape[0]
    for i in range(n):
        for j in range(n):
            if inbox[i, j, slot, STAMP] == k:
                inbox[i, j, slot, RANK] = rank[j]
            if belief[i, j, STAMP] == k:
                belief[i, j, RANK] = rank[j]


@njit(cache=True, no_cfunc_wrapper=True)
def _lowest_free(i, belief):
    """The lowest rank that agent i believes no other agent holds."""
    n = belief.shape[0]
    r = 1
    while True:
        held = False
        for j in range(n):
            if j != i and belief[i, j, STAMP] >= 0 and belief[i, j, RANK] == r:
                held = True
        if not held or r >= n:
            return r
        r += 1


@njit(cache=True, no_cfunc_wrapper=True)
def _propagated(k, m, params, target, table, table_wind, out):
    """The position (dim,) of message m's sender at step k, by step 4's rule, into out
    (target: p_g now; table, table_wind: state.Team's phase_table and table_wind)."""
    dim = out.shape[0]
    age = (k - m[STAMP]) * params.dt
    if age == 0.0:
        for c in range(dim):
            out[c] = m[X + c]
        return
    qx, qy = m[X] - m[GX], m[Y] - m[GY]
    r = math.hypot(qx, qy)
    if m[PHASE] == PHASE_FORMATION and abs(r - params.radius) <= params.eps_g:
        theta = math.atan2(qy, qx)
        if params.time_spacing:  # along its time phase, a period T in table_wind[2]
            theta = phase_angle_kernel(time_phase_kernel(theta, table) + age / table_wind[2],
                                       table)  # fmt: skip
        else:
            theta += params.speed / params.radius * age
        out[0] = target[0] + r * math.cos(theta)
        out[1] = target[1] + r * math.sin(theta)
        if dim == 3:
            out[2] = m[Z]
        return
    for c in range(dim):
        out[c] = m[X + c] + m[VX + c] * age


@njit(cache=True, no_cfunc_wrapper=True)
def _views(k, p, params, rank, target, table, table_wind, views, belief, ranks, order, age,
           counts, believed):  # fmt: skip
    """Step 4: each agent's view of the others' positions (views), of their ranks (ranks)
    and its order (order); the age of the leader belief each follower's law uses into
    age (s; nan: none) and counts; where each agent believes the leader is into believed
    (n, 2; nan: itself or none). The arrays are those of state.Team and state.Link."""
    n = p.shape[0]
    for i in range(n):
        if not params.noisy:
            views[i, i, :] = p[i]
        leader = False
        for j in range(n):
            if j == i:
                continue
            b = belief[i, j]
            ranks[i, j] = int(b[RANK]) if b[STAMP] >= 0 else 0
            leader = leader or ranks[i, j] == 1
            if within_kernel(p, i, j, params.r_d2):
                if not params.noisy:  # sensed (under R22 noise: perceive's view)
                    views[i, j, :] = p[j]
            elif b[STAMP] >= 0:
                _propagated(k, b, params, target, table, table_wind, views[i, j])
            else:
                views[i, j, :] = math.nan
        ranks[i, i] = 1 if rank[i] > 1 and not leader else rank[i]
        order_by_rank(ranks[i], order[i])
        lead = order[i, 0]
        held = lead != i and ranks[i, lead] == 1
        believed[i, 0] = views[i, lead, 0] if held else math.nan
        believed[i, 1] = views[i, lead, 1] if held else math.nan
        age[i] = math.nan
        if ranks[i, i] > 1 and not within_kernel(p, i, lead, params.r_d2):
            age[i] = (k - belief[i, lead, STAMP]) * params.dt
            counts[2] += age[i]
            counts[3] += 1.0
            counts[4] = max(counts[4], age[i])


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def hear(k, p, params, team, link, trajectory):
    """What each agent has heard at step k (SPEC R29; the module docstring's steps 1-4),
    from the true positions p (n, dim, m), into team (views, ranks, by_rank) and link;
    the trajectory's row k of belief, message_age and heard (ctrsim.results.trajectory).
    The stages take arrays, not records (see ctrsim.engine.stepper)."""
    inbox, belief, rank, entered = link.inbox, link.belief, team.rank, link.entered
    slot = (k // params.period) % params.inbox_slots  # where step k's messages go
    _send(k, slot, p, params, team.views, team.phase, rank, team.target, inbox, link.chain,
          link.counts, link.last_p, entered)  # fmt: skip
    _deliver(k, inbox, belief, trajectory.heard[k % trajectory.heard.shape[0]], link.counts)
    _claim(team.phase, rank, belief, link.news, entered)
    _sent_ranks(k, slot, rank, inbox, belief)
    _views(k, p, params, rank, team.target, team.phase_table, team.table_wind, team.views,
           belief, link.rank_views, link.order, link.age, link.counts,
           trajectory.belief[k % trajectory.belief.shape[0]])  # fmt: skip
    trajectory.message_age[k % trajectory.message_age.shape[0]] = link.age
    order_by_rank(rank, team.by_rank)
    link.last_p[:, :] = p
