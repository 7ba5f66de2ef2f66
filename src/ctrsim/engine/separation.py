"""SPEC R25b, separation for turn-limited agents: before the plant, each fixed-wing
predicts every agent it senses (R1: within r_d) as a constant-turn-rate arc over the
horizon planning.separation_horizon, and its own for the law's command and for
SAMPLES turn rates across [-omega_max, omega_max]; where the law's command brings a
pair below l_a - eps_a it flies the candidate with the greatest predicted least
distance (ties: the nearest to the law's), and logs an ``avoid`` event as it starts
and ends. A uniform wind moves both agents of a pair alike, so the prediction is made
in the air; the turn lag (tau) is not predicted. Agents without a heading yet are
left out."""

from __future__ import annotations

import math

from numba import njit

from ..planning.hybrid import arc_point
from ..vehicles.kernels import heading_kernel, turn_command_kernel
from .events import AVOID, log_event

SAMPLES = 9  # candidate turn rates across [-omega_max, omega_max] (SPEC R25b: at least 9)
TIMES = 32  # the horizon's steps: the least distance is taken now and at TIMES instants after


@njit(cache=True, no_cfunc_wrapper=True)
def least_gap(i, omega_i, p, psi, omega, speed, r_d2, horizon):
    """The least predicted distance (m) over the horizon (s) between agent i, turning at
    omega_i, and every other agent within sqrt(r_d2) of it with a heading (each at its
    own turn rate omega (n,)); inf when there is none. p (n, dim) positions, psi (n,)
    headings (rad), speed the airspeed (m/s)."""
    least = math.inf
    for j in range(p.shape[0]):
        d2 = 0.0
        for c in range(p.shape[1]):
            d2 += (p[i, c] - p[j, c]) ** 2
        if j == i or d2 > r_d2 or psi[j] != psi[j]:
            continue
        dz2 = (p[i, 2] - p[j, 2]) ** 2 if p.shape[1] == 3 else 0.0
        for m in range(TIMES + 1):
            t = horizon * m / TIMES
            ax, ay, _ = arc_point(0.0, 0.0, psi[i], omega_i / speed, speed * t)
            bx, by, _ = arc_point(0.0, 0.0, psi[j], omega[j] / speed, speed * t)
            gap = math.sqrt((p[i, 0] + ax - p[j, 0] - bx) ** 2
                            + (p[i, 1] + ay - p[j, 1] - by) ** 2 + dz2)  # fmt: skip
            least = min(least, gap)
    return least


@njit(cache=True, no_cfunc_wrapper=True)
def separate(k, p, params, command, frame, feed, psi, omega, forced, out, avoiding, rows, xs,
             cursor):  # fmt: skip
    """SPEC R25b for step k: the turn rate each agent flies into out (n,) rad/s: a
    caller's (forced, not nan), else the separating candidate where the law's command
    (command (n, dim) m/s, frame (n, 2) the wind its heading corrects for, feed (n,) its
    feed-forward) is predicted to bring a pair below l_a - eps_a, else nan (the heading
    controller's). avoiding (n,) bool is each agent's state, its changes logged."""
    safe = params.l_a - params.eps_a
    w_max = params.omega_max
    for i in range(p.shape[0]):
        out[i] = forced[i]
        if forced[i] == forced[i] or psi[i] != psi[i]:
            continue
        cx, cy = command[i, 0], command[i, 1]
        air = math.hypot(cx, cy)
        psi_d = heading_kernel(cx / air, cy / air, air, frame[i, 0], frame[i, 1])
        law = turn_command_kernel(psi[i], psi_d, params.heading_gain, w_max, feed[i])
        gap = least_gap(i, law, p, psi, omega, air, params.r_d2, params.separation_horizon)
        best, best_gap = law, gap
        if gap < safe:
            for q in range(SAMPLES):
                rate = w_max * (2.0 * q / (SAMPLES - 1) - 1.0)
                g = least_gap(i, rate, p, psi, omega, air, params.r_d2,
                              params.separation_horizon)  # fmt: skip
                if g > best_gap or (g == best_gap and abs(rate - law) < abs(best - law)):
                    best, best_gap = rate, g
            out[i] = best
        if (gap < safe) != avoiding[i]:
            avoiding[i] = gap < safe
            log_event(rows, xs, cursor, k, i, AVOID, 1 if avoiding[i] else 0, 0, gap)
