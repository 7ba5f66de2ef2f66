"""Phase 1's laws: law (9), constant-speed motion towards the current waypoint, and the
following of a hybrid plan's arcs (SPEC R25)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..angles import wrap_kernel
from .formation import GUARD


@njit(cache=True, no_cfunc_wrapper=True)
def transit_kernel(px: float, py: float, wx: float, wy: float, speed: float) -> tuple[float, float]:
    """Law (9) on floats for a nonzero offset; returns (vx, vy)."""
    ox = wx - px
    oy = wy - py
    norm = math.hypot(ox, oy)
    return speed * (ox / norm), speed * (oy / norm)


@njit(cache=True, no_cfunc_wrapper=True)
def passed_kernel(px: float, py: float, wx: float, wy: float, qx: float, qy: float) -> bool:
    """Has (px, py) crossed the line through the waypoint W = (wx, wy) perpendicular to
    W - Q, Q = (qx, qy) the waypoint before (SPEC R18b)?"""
    return (px - wx) * (wx - qx) + (py - wy) * (wy - qy) >= 0.0


@njit(cache=True, no_cfunc_wrapper=True)
def next_leg_kernel(px: float, py: float, wps: np.ndarray, m: int, k: int, reach: float,
                    cross: bool) -> int:  # fmt: skip
    """The waypoint an agent at (px, py) flies to, from waypoint k of a plan whose first
    m rows of wps (m, 2) are its waypoints (m): on past each one within reach, or, with
    cross, crossed (the line through it perpendicular to its leg, SPEC R18b)."""
    while k < m and (
        math.hypot(wps[k, 0] - px, wps[k, 1] - py) <= reach
        or (cross and k > 0 and passed_kernel(px, py, wps[k, 0], wps[k, 1], wps[k - 1, 0],
                                               wps[k - 1, 1]))
    ):  # fmt: skip
        k += 1
    return k


@njit(cache=True, no_cfunc_wrapper=True)
def first_leg(m: int) -> int:
    """The waypoint a new plan of m waypoints is flown to first: W_2 (W_1 is the
    agent's own cell, SPEC R5), or W_1 when it is the only one."""
    return 1 if m > 1 else 0


@njit(cache=True, no_cfunc_wrapper=True)
def replayed_leg_kernel(path: np.ndarray, wps: np.ndarray, reach: float, cross: bool) -> int:
    """The waypoint an agent flies to after the positions path (m, 2) of a plan's
    waypoints wps (w, 2), from the plan's first leg on (W_2), by law (9)'s rule at
    every position (next_leg_kernel): what the step computed along them."""
    k = first_leg(wps.shape[0])
    for r in range(path.shape[0]):
        k = next_leg_kernel(path[r, 0], path[r, 1], wps, wps.shape[0], k, reach, cross)
    return k


@njit(cache=True, no_cfunc_wrapper=True)
def replayed_arc_kernel(path: np.ndarray, xy: np.ndarray, arcs: np.ndarray) -> int:
    """The arc an agent flies after the positions path (m, 2) of a hybrid plan (xy (r,
    2) its points, arcs (r, 3) psi, curvature, length; SPEC R25), from its first arc, by
    follow_kernel's rule at every position: what the step computed along them."""
    leg = 0
    for k in range(path.shape[0]):
        leg = follow_kernel(path[k, 0], path[k, 1], xy, arcs, xy.shape[0], leg, 1.0, 0.0,
                            0.0, 0.0)[0]  # fmt: skip
    return leg


def transit_velocity(position: np.ndarray, waypoint: np.ndarray, speed: float) -> np.ndarray:
    """v = vbar (W_j - p) / ||W_j - p|| (eq. 9); zero offset keeps no direction, so it raises."""
    px, py = float(position[0]), float(position[1])
    wx, wy = float(waypoint[0]), float(waypoint[1])
    if wx == px and wy == py:
        raise ValueError("waypoint equals position: law (9) has no direction")
    return np.array(transit_kernel(px, py, wx, wy, float(speed)))


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def transit_command(i, p, wps, n_wps, leg, target, heading, params, arcs, feed):
    """Agent i's phase-1 velocity (m/s) for positions p (n, dim), law (9): towards
    waypoint leg[i] of its plan (wps[i, :n_wps[i]], m), moving on to the next one within
    eps_w (a fixed-wing: within max(eps_w, R_min), or past it, SPEC R18b); with no plan
    (SPEC R7) straight at the target; with no direction (on the
    point it flies to) its previous heading (SPEC R14). A hybrid plan (params.hybrid:
    arcs[i] (m, 3) its rows' psi, curvature, length) is followed by follow_kernel, its
    feed-forward turn rate into feed[i] (rad/s). Returns (vx, vy)."""
    px = p[i, 0]
    py = p[i, 1]
    ax, ay = target[0], target[1]
    m = n_wps[i]
    feed[i] = 0.0
    if m > 0 and params.hybrid:
        leg[i], course, feed[i] = follow_kernel(px, py, wps[i], arcs[i], m, leg[i], params.speed,
                                                params.wind_x, params.wind_y,
                                                params.cross_track_gain)  # fmt: skip
        if course == course:
            return params.speed * math.cos(course), params.speed * math.sin(course)
    elif m > 0:
        k = next_leg_kernel(px, py, wps[i], m, leg[i], params.wp_reach, params.cross)
        leg[i] = k
        if k < m:
            ax, ay = wps[i, k, 0], wps[i, k, 1]
    if math.hypot(ax - px, ay - py) <= GUARD:
        return params.speed * heading[i, 0], params.speed * heading[i, 1]
    return transit_kernel(px, py, ax, ay, params.speed)


@njit(cache=True, no_cfunc_wrapper=True)
def arc_projection(px, py, x, y, psi, k, s):
    """Where (px, py) projects on the arc of curvature k (1/m) flown from (x, y, psi):
    (sigma, e, course): the arc length from its start (m; negative behind it), the
    signed cross-track error (m, positive to the left of the path) and the path's course
    there (rad)."""
    if abs(k * s) < 1e-9:
        dx, dy = px - x, py - y
        c, n = math.cos(psi), math.sin(psi)
        return dx * c + dy * n, c * dy - n * dx, psi
    cx, cy = x - math.sin(psi) / k, y + math.cos(psi) / k  # the turn's centre
    d = math.hypot(px - cx, py - cy)
    if d == 0.0:  # at the centre: every point of the circle is as near
        return 0.0, 1.0 / k, psi
    start = math.atan2(y - cy, x - cx)
    sigma = wrap_kernel(math.atan2(py - cy, px - cx) - start) / k
    return sigma, 1.0 / k - math.copysign(d, k), psi + k * sigma


@njit(cache=True, no_cfunc_wrapper=True)
def ground_speed_along(cx, cy, speed, wx, wy):
    """The ground speed (m/s) of an airspeed speed flying the course (cx, cy) (unit) by
    R17 in the wind (wx, wy): t.w + sqrt(vbar^2 - cross(t, w)^2)."""
    cross = cx * wy - cy * wx
    return cx * wx + cy * wy + math.sqrt(max(0.0, speed * speed - cross * cross))


@njit(cache=True, no_cfunc_wrapper=True)
def follow_kernel(px, py, xy, arcs, m, leg, speed, wx, wy, gain):
    """SPEC R25's following of the hybrid plan of m rows, xy (m, 2) their points and
    arcs (m, 3) their psi, curvature and length (the arc flown from each point), by an
    agent at (px, py) on arc leg, in the wind (wx,
    wy): on to the next arc once past this one's length; the desired course is the
    path's course - atan(k_e e) (e the cross-track error, positive left; gain k_e,
    1/m), and the feed-forward turn rate k v_g. Returns (leg, course (rad), feed-forward
    (rad/s)); leg = m - 1 past the plan's last arc (course nan)."""
    while leg < m - 1:
        sigma, e, course = arc_projection(px, py, xy[leg, 0], xy[leg, 1], arcs[leg, 0],
                                          arcs[leg, 1], arcs[leg, 2])  # fmt: skip
        if sigma < arcs[leg, 2]:
            v_g = ground_speed_along(math.cos(course), math.sin(course), speed, wx, wy)
            return leg, course - math.atan(gain * e), arcs[leg, 1] * v_g
        leg += 1
    return leg, math.nan, 0.0
