"""Time spacing (SPEC R28): the time phase of an angle on the circle C(p_g, L_g) flown at
constant airspeed in the effective wind w_eff (R26), from a table made once per wind.

At angle theta the relative ground speed is v_g(theta) = t.w + sqrt(vbar^2 - cross(t,
w)^2), t = (-sin theta, cos theta) the counter-clockwise tangent; the time phase
tau(theta) = (1/T) int_{-pi}^{theta} L_g dtheta' / v_g(theta'), in [0, 1), T the period.
The table holds tau at TABLE_STEPS + 1 angles from -pi to pi (trapezoids); tau between
them is linear. The law (ctrsim.control.phase_lock) and the metrics use these kernels, so
they agree to the last bit. With w_eff = 0, tau(theta) = (theta + pi) / (2 pi) to
rounding: time spacing is angle spacing.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

TABLE_STEPS = 3600  # intervals of the table over the circle (SPEC R28: at least 3,600)


@njit(cache=True, no_cfunc_wrapper=True)
def fill_table(wx, wy, speed, radius, table):
    """tau at the angles -pi + 2 pi j / (len(table) - 1), j = 0 .. len(table) - 1, into
    table, for the wind (wx, wy) (m/s, |w| < speed) and airspeed speed (m/s) on a circle
    of radius (m); returns the period T (s) of a revolution."""
    m = table.shape[0] - 1
    h = 2.0 * math.pi / m
    before = 0.0
    table[0] = 0.0
    for j in range(m + 1):
        theta = -math.pi + j * h
        tx, ty = -math.sin(theta), math.cos(theta)
        cross = tx * wy - ty * wx
        ground = tx * wx + ty * wy + math.sqrt(max(speed * speed - cross * cross, 0.0))
        inverse = radius / ground
        if j > 0:
            table[j] = table[j - 1] + 0.5 * h * (before + inverse)
        before = inverse
    period = table[m]
    for j in range(m + 1):
        table[j] /= period
    return period


@njit(cache=True, no_cfunc_wrapper=True)
def time_phase_kernel(theta, table):
    """tau(theta) in [0, 1] for theta (rad, any value: wrapped into [-pi, pi)) from the
    table of fill_table."""
    m = table.shape[0] - 1
    x = (theta + math.pi) / (2.0 * math.pi)
    x = (x - math.floor(x)) * m
    j = min(int(x), m - 1)
    return table[j] + (x - j) * (table[j + 1] - table[j])


@njit(cache=True, no_cfunc_wrapper=True)
def phase_angle_kernel(tau, table):
    """The angle theta (rad, in [-pi, pi)) of time phase tau (any value: wrapped into
    [0, 1)) on the table of fill_table: time_phase_kernel's inverse, between the
    table's angles linear."""
    m = table.shape[0] - 1
    tau -= math.floor(tau)
    lo, hi = 0, m
    while hi - lo > 1:  # table[lo] <= tau < table[hi]
        mid = (lo + hi) // 2
        if table[mid] <= tau:
            lo = mid
        else:
            hi = mid
    width = table[hi] - table[lo]
    x = lo + ((tau - table[lo]) / width if width > 0.0 else 0.0)
    return -math.pi + 2.0 * math.pi * x / m


@njit(cache=True, no_cfunc_wrapper=True)
def table_wind_kernel(band, wx, wy, vx, vy):
    """The wind (m/s) of the circle as it is flown, for the time-phase table: the
    effective wind w_eff = w - v_T at constant airspeed (R28); none with an airspeed band,
    which holds the speed vbar relative to the target (R27), so that time phases are
    angles there (band: whether the run has one; w, v_T in m/s)."""
    if band:
        return 0.0, 0.0
    return wx - vx, wy - vy


@njit(cache=True, no_cfunc_wrapper=True)
def wrap_half_kernel(x):
    """x wrapped into (-1/2, 1/2] (a phase difference in turns)."""
    return x - math.ceil(x - 0.5)


@njit(cache=True, no_cfunc_wrapper=True)
def _phases(theta, table, out):
    for r in range(theta.shape[0]):
        out[r] = time_phase_kernel(theta[r], table)


def new_table() -> np.ndarray:
    """An empty table (TABLE_STEPS + 1,)."""
    return np.zeros(TABLE_STEPS + 1)


def table_wind(band: bool, wind: tuple[float, float], velocity: np.ndarray) -> tuple[float, float]:
    """table_wind_kernel for a run with or without an airspeed band, the mean wind and
    the target's velocity (2,), m/s."""
    return table_wind_kernel(bool(band), float(wind[0]), float(wind[1]), float(velocity[0]),
                             float(velocity[1]))  # fmt: skip


def time_phases(theta: np.ndarray, wind: tuple[float, float], speed: float,
                radius: float) -> np.ndarray:  # fmt: skip
    """tau (same shape as theta) of angles theta (rad) on the circle of radius (m) flown
    at airspeed speed (m/s) in the wind (m/s) of the table (table_wind), as the law
    computes them."""
    table = new_table()
    fill_table(float(wind[0]), float(wind[1]), float(speed), float(radius), table)
    flat = np.ascontiguousarray(theta, np.float64).reshape(-1)
    out = np.empty_like(flat)
    _phases(flat, table, out)
    return out.reshape(np.shape(theta))
