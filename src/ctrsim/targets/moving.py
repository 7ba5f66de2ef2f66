"""A moving target (SPEC R26): `[target] velocity` (m/s, constant) or `[target] path`
([t, x, y] points, piecewise linear in time from target.position at t = 0, held after
the last point).

The motion is a track of rows (t_r, x_r, y_r, vx_r, vy_r): from t_r on (until the next
row's time) the target is at (x_r, y_r) + (t - t_r) (vx_r, vy_r). The step moves
team.target and its velocity to step k by it; the metrics, plots and the bridge read
the target at any step through the same kernel (states), so all see the same floats.

A slot of ctrsim.registry.TARGETS (chosen when target.velocity or target.path is given).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from ..values import fmt_value, no_kernel_values
from . import strongest_effective_wind

if TYPE_CHECKING:
    from ..scenario import Scenario

NAME = "moving"
CAPABILITIES = frozenset({"moves"})
KERNEL_FIELDS: dict[str, float] = {}


@dataclass(frozen=True)
class Params:
    """A moving target's keys are target.velocity and target.path, of the [target] table."""


kernel_values = no_kernel_values  # its track is an array of the run's state (Team.track)


def track(s: Scenario) -> np.ndarray:
    """The target's track (m, 5): rows (t, x, y, vx, vy) in s, m and m/s (see the module
    docstring); the last row's velocity holds for ever (0 after a path's last point)."""
    t = s.target
    x0, y0 = t.position
    if t.velocity is not None:
        return np.array([[0.0, x0, y0, *t.velocity]])
    points = [(0.0, x0, y0), *t.path]
    rows = []
    for (ta, xa, ya), (tb, xb, yb) in itertools.pairwise(points):
        rows.append((ta, xa, ya, (xb - xa) / (tb - ta), (yb - ya) / (tb - ta)))
    rows.append((*points[-1], 0.0, 0.0))
    return np.array(rows, np.float64)


@njit(cache=True, no_cfunc_wrapper=True)
def state_kernel(t, track):
    """The target at time t (s) on track (m, 5): (x, y, vx, vy) in m and m/s."""
    r = 0
    while r + 1 < track.shape[0] and track[r + 1, 0] <= t:
        r += 1
    h = t - track[r, 0]
    return track[r, 1] + h * track[r, 3], track[r, 2] + h * track[r, 4], track[r, 3], track[r, 4]


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def move_target(k, params, target, velocity, track):
    """p_g at step k (t = k dt) into target (2,), m, and its velocity into velocity (2,),
    m/s, from the run's track (m, 5)."""
    x, y, vx, vy = state_kernel(k * params.dt, track)
    target[0] = x
    target[1] = y
    velocity[0] = vx
    velocity[1] = vy


@njit(cache=True, no_cfunc_wrapper=True)
def _states(steps, dt, track, out):
    for r in range(steps.shape[0]):
        out[r, 0], out[r, 1], out[r, 2], out[r, 3] = state_kernel(steps[r] * dt, track)


def states(s: Scenario, steps: np.ndarray) -> np.ndarray:
    """The target at steps (m,) of a run of s: (m, 4) rows (x, y, vx, vy), m and m/s, as
    the step computes them."""
    steps = np.ascontiguousarray(steps, np.int64)
    out = np.empty((len(steps), 4))
    _states(steps, float(s.sim.dt), track(s), out)
    return out


def check(s: Scenario) -> list[str]:
    """Exactly one of velocity and path; the path's times increase from > 0; the target
    stays in the area up to t_max; the effective wind |w - v_T| < vbar on every stretch
    (SPEC R26: an agent circling it could not make headway against the air otherwise)."""
    t = s.target
    if t.velocity is not None and t.path is not None:
        return ["target: give one of velocity (m/s) and path ([t, x, y] points), not both "
                "(SPEC R26)"]  # fmt: skip
    if t.path is not None:
        times = [row[0] for row in t.path]
        if not times[0] > 0 or any(not b > a for a, b in itertools.pairwise(times)):
            return [f"target.path times {fmt_value(tuple(times))} must increase from a first "
                    "time > 0 s (the path starts at target.position at t = 0)"]  # fmt: skip
    p: list[str] = []
    rows = track(s)
    (x0, y0), (size_x, size_y) = s.world.origin, s.world.size
    ends = [rows[r, 1:3] for r in range(len(rows))]
    last = states(s, np.array([s.steps]))[0, :2] if s.sim.dt > 0 else ends[-1]
    for where, (x, y) in (*((f"target.path[{r - 1}]", e) for r, e in enumerate(ends) if r),
                          ("the target at sim.t_max", last)):  # fmt: skip
        if not (x0 <= x < x0 + size_x and y0 <= y < y0 + size_y):
            p.append(f"{where} = [{x:g}, {y:g}] lies outside the area [{x0:g}, {x0 + size_x:g})"
                     f" x [{y0:g}, {y0 + size_y:g}] (SPEC R26)")  # fmt: skip
    speed, worst = s.agents.speed, strongest_effective_wind(rows, s.wind.velocity)
    if speed > 0 and not worst < speed:
        p.append(f"target: the effective wind |wind.velocity - target velocity| reaches "
                 f"{worst:g} m/s; it must stay < agents.speed = {fmt_value(speed)} (SPEC R26: "
                 "an agent could not keep up with the target in its frame)")  # fmt: skip
    return p
