"""Every agent's law in one compiled call per step, for the step loop (SPEC R15 (3)).

The per-agent state the laws need lives in arrays: phase, rank, the agents ordered by
rank, each agent's previous unit heading (R14 guards), its plan's waypoints (rows
wps[i, :n_wps[i]], world coordinates) and the index of the one being flown to.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .altitude import altitude_kernel
from .formation import GUARD, follower_kernel, leader_kernel, slot_kernel
from .transit import transit_kernel

PHASE_TRANSIT = 1  # phase 1: motion towards the target (Section III-A)
PHASE_FORMATION = 2  # phase 2: reconnaissance near the target (Section III-B)

# rows of the params array of team_velocities
SPEED, EPS_W, RADIUS, EPS_G, L_A, EPS_A, ALTITUDE, EPS_Z, CLIMB = range(9)


@njit(cache=True, no_cfunc_wrapper=True)
def team_step(
    p: np.ndarray,
    phase: np.ndarray,
    rank: np.ndarray,
    by_rank: np.ndarray,
    heading: np.ndarray,
    wps: np.ndarray,
    n_wps: np.ndarray,
    leg: np.ndarray,
    target: np.ndarray,
    params: np.ndarray,
    dt: float,
    v: np.ndarray,
    nxt: np.ndarray,
) -> None:
    """Write every agent's velocity into v (n, dim), its unit heading into heading, and
    its next position p + dt v (the Euler step of SPEC R15) into nxt.

    Phase 1: law (9) towards W_leg, moving on to the next waypoint within eps_w; with
    no plan (R7) straight at the target. Phase 2: the leader's law (10)-(14) for rank
    1, the follower's (15)-(22) for the others; in 3D the altitude law on top.
    """
    n = p.shape[0]
    speed = params[SPEED]
    gx = target[0]
    gy = target[1]
    leader = by_rank[0]
    for i in range(n):
        px = p[i, 0]
        py = p[i, 1]
        hx = heading[i, 0]
        hy = heading[i, 1]
        if phase[i] == PHASE_TRANSIT:
            ax, ay = gx, gy
            m = n_wps[i]
            if m > 0:
                k = leg[i]
                while k < m and math.hypot(wps[i, k, 0] - px, wps[i, k, 1] - py) <= params[EPS_W]:
                    k += 1
                leg[i] = k
                if k < m:
                    ax, ay = wps[i, k, 0], wps[i, k, 1]
            if math.hypot(ax - px, ay - py) <= GUARD:
                vx, vy = speed * hx, speed * hy
            else:
                vx, vy = transit_kernel(px, py, ax, ay, speed)
        elif rank[i] == 1:
            vx, vy = leader_kernel(px, py, gx, gy, params[RADIUS], params[EPS_G], speed, hx, hy)
        else:
            sx, sy = slot_kernel(p[leader, 0], p[leader, 1], gx, gy, params[RADIUS], n, rank[i])
            vx, vy = follower_kernel(px, py, sx, sy, p, by_rank[: rank[i] - 1], params[L_A],
                                     params[EPS_A], speed, hx, hy)  # fmt: skip
        v[i, 0] = vx
        v[i, 1] = vy
        heading[i, 0] = vx / speed
        heading[i, 1] = vy / speed
        if v.shape[1] == 3:
            v[i, 2] = 0.0
            if phase[i] == PHASE_FORMATION:
                v[i, 0], v[i, 1], v[i, 2] = altitude_kernel(
                    vx, vy, px, py, p[i, 2], gx, gy, params[ALTITUDE], params[EPS_Z], speed,
                    params[CLIMB])  # fmt: skip
    for i in range(n):
        for c in range(p.shape[1]):
            nxt[i, c] = p[i, c] + dt * v[i, c]
