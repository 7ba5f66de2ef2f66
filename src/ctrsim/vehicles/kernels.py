"""The vehicle models' scalar kernels (SPEC R16-R18), one agent and one step each: the
compiled step calls them for every agent (ctrsim.vehicles), the reference engine calls
the same ones, so both compute the same floats.

Every model flies the heading that makes its ground track follow u_d in the wind (R17).
"""

from __future__ import annotations

import math

from numba import njit

from ..angles import wrap_kernel

STRAIGHT = 1e-9  # |omega dt| below this: the arc is a straight line (SPEC R16)


@njit(cache=True, no_cfunc_wrapper=True)
def heading_kernel(ux: float, uy: float, airspeed: float, wx: float, wy: float) -> float:
    """psi_d (rad) = atan2(u_d) + asin(clip(cross(w, u_d) / airspeed, -1, 1)) (SPEC R17):
    the air heading whose ground track, with the wind w (m/s), runs along u_d."""
    cross = (wx * uy - wy * ux) / airspeed
    return math.atan2(uy, ux) + math.asin(min(1.0, max(-1.0, cross)))


@njit(cache=True, no_cfunc_wrapper=True)
def point_kernel(
    cx: float, cy: float, wx: float, wy: float, ex: float, ey: float, dt: float
) -> tuple[float, float, float]:
    """The point model in wind (SPEC R16-R17) for the planar command (cx, cy) = a u_d
    (m/s, a the airspeed), the mean wind w the heading corrects for and the wind actually
    blowing (ex, ey) this step: (dx, dy, psi), the displacement over dt (m) and the
    heading flown (rad)."""
    airspeed = math.hypot(cx, cy)
    psi = heading_kernel(cx / airspeed, cy / airspeed, airspeed, wx, wy)
    return dt * (airspeed * math.cos(psi) + ex), dt * (airspeed * math.sin(psi) + ey), psi


@njit(cache=True, no_cfunc_wrapper=True)
def turn_command_kernel(psi: float, psi_d: float, gain: float, omega_max: float,
                        feed: float) -> float:  # fmt: skip
    """The heading controller's turn-rate command omega_c = clip(k_psi wrap(psi_d - psi)
    + feed, -omega_max, omega_max) (rad/s, SPEC R17; feed: the law's feed-forward turn
    rate, SPEC R25, 0 for none)."""
    return min(omega_max, max(-omega_max, gain * wrap_kernel(psi_d - psi) + feed))


@njit(cache=True, no_cfunc_wrapper=True)
def turn_kernel(
    psi: float, omega: float, psi_d: float, gain: float, omega_max: float, lag: float,
    forced: float, feed: float,
) -> float:  # fmt: skip
    """The fixed-wing's turn rate for the step (rad/s, SPEC R16-R17): the command
    omega_c = clip(k_psi wrap(psi_d - psi) + feed, -omega_max, omega_max) (feed: the
    law's feed-forward, SPEC R25), or clip(forced, ...)
    when a caller commands the turn rate (forced not nan), followed through the
    first-order lag (lag = exp(-dt / tau), 0 for tau = 0), then clipped."""
    if forced != forced:
        command = turn_command_kernel(psi, psi_d, gain, omega_max, feed)
    else:
        command = min(omega_max, max(-omega_max, forced))
    rate = command + (omega - command) * lag
    return min(omega_max, max(-omega_max, rate))


@njit(cache=True, no_cfunc_wrapper=True)
def arc_kernel(psi: float, omega: float, airspeed: float, dt: float) -> tuple[float, float, float]:
    """The exact arc flown in dt at constant airspeed and turn rate (SPEC R16), in still
    air: (dx, dy, the heading after, wrapped). SPEC's (v/omega)(sin(psi + omega dt) -
    sin psi, cos psi - cos(psi + omega dt)) written as the chord 2 (v/omega) sin(omega
    dt / 2) along psi + omega dt / 2, the same arc without the cancellation that costs
    the first form about (v/omega) 1e-16 m when omega is small."""
    turn = omega * dt
    if abs(turn) < STRAIGHT:
        chord, mid = airspeed * dt, psi
    else:
        chord, mid = 2.0 * airspeed / omega * math.sin(0.5 * turn), psi + 0.5 * turn
    return chord * math.cos(mid), chord * math.sin(mid), wrap_kernel(psi + turn)


@njit(cache=True, no_cfunc_wrapper=True)
def fixed_wing_kernel(
    cx: float, cy: float, psi: float, omega: float, wx: float, wy: float, ex: float,
    ey: float, gain: float, omega_max: float, lag: float, dt: float, forced: float,
    feed: float,
) -> tuple[float, float, float, float, float]:  # fmt: skip
    """One fixed-wing step (SPEC R16-R17) for the planar command (cx, cy) = a u_d (m/s, a
    the horizontal airspeed), heading psi and turn rate omega (nan psi: none yet, the
    first desired heading is taken), the mean wind w and the wind blowing (ex, ey), and
    a caller's turn-rate command forced (rad/s; nan: the heading controller's, with the
    law's feed-forward turn rate feed added, SPEC R25):
    (dx, dy, the heading flown, the turn rate, the heading after)."""
    airspeed = math.hypot(cx, cy)
    psi_d = heading_kernel(cx / airspeed, cy / airspeed, airspeed, wx, wy)
    if psi != psi:  # no heading given: the agent's first desired direction (SPEC R16)
        psi = psi_d
    rate = turn_kernel(psi, omega, psi_d, gain, omega_max, lag, forced, feed)
    dx, dy, after = arc_kernel(psi, rate, airspeed, dt)
    return dx + dt * ex, dy + dt * ey, psi, rate, after


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def displace(p, nxt, i, dx, dy, command, dt):
    """Agent i's position after the step into nxt: p moved by (dx, dy) in the plane and,
    in 3D, by the command's climb (m/s) times dt."""
    nxt[i, 0] = p[i, 0] + dx
    nxt[i, 1] = p[i, 1] + dy
    if p.shape[1] == 3:
        nxt[i, 2] = p[i, 2] + dt * command[i, 2]
