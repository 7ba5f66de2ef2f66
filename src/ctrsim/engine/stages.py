"""The step's stages around the slots: first (SPEC R15 (0)) the target moves (SPEC R26),
after the phase switches each agent hears the others (R29), by the run's target motion
and link (modules of
ctrsim.registry.TARGETS and LINKS), through dispatches generated from the registry;
before the plant (R15 (4)), the frame each agent flies in (R26) and its airspeed (R27)."""

from __future__ import annotations

import math

from numba import njit

from ..control.phases import PHASE_FORMATION
from ..control.time_phase import fill_table, table_wind_kernel
from ..registry import LINKS, TARGETS, dispatch

# move_target(params.target_motion, k, params, target, velocity, track): p_g at step k
# into target (2,), m, its velocity into velocity (2,), m/s, from the run's track
move_target = dispatch(
    [m.move_target for m in TARGETS],
    ("k", "params", "target", "velocity", "track"),
    "target motion",
)

# hear(params.link, k, p, params, team, link, trajectory): what each agent knows of the
# others at step k, from the true positions p (n, dim, m), into team.views (n, n, dim, m),
# its ranks, the state.Link record link and the trajectory's link columns, where the link
# is not perfect
hear = dispatch([m.hear for m in LINKS], ("k", "p", "params", "team", "link", "trajectory"),
                "link")  # fmt: skip


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def frame_winds(params, phase, target_velocity, frame_wind):
    """The wind each agent's heading corrects for (SPEC R17) into frame_wind (n, 2), m/s:
    the mean wind w in phase 1, which flies in the ground's frame, and the effective wind
    w_eff = w - v_T in phase 2, which flies in the target's (R26)."""
    for i in range(phase.shape[0]):
        moving = phase[i] == PHASE_FORMATION
        frame_wind[i, 0] = params.wind_x - (target_velocity[0] if moving else 0.0)
        frame_wind[i, 1] = params.wind_y - (target_velocity[1] if moving else 0.0)


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def airspeeds(params, command, frame_wind, airspeed_row):
    """SPEC R27, the airspeed band [v_min, v_max]: each agent holds the speed of its
    planar command (n, dim), m/s, relative to its frame, so it flies the air velocity
    a = command - frame_wind, its airspeed |a| clipped into the band; the planar command
    is scaled to that airspeed along its own direction (R17 then keeps the track
    direction, and a clipped airspeed falls short along it). The airspeeds go to
    airspeed_row (n,)."""
    for i in range(command.shape[0]):
        cx, cy = command[i, 0], command[i, 1]
        h = math.hypot(cx, cy)
        air = math.hypot(cx - frame_wind[i, 0], cy - frame_wind[i, 1])
        air = min(params.v_max, max(params.v_min, air))
        if h > 0.0:
            command[i, 0] = cx / h * air
            command[i, 1] = cy / h * air
        airspeed_row[i] = air


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def refresh_table(params, target_velocity, table_wind, table):
    """With time spacing (SPEC R28), the time-phase table (ctrsim.control.time_phase) of
    the circle as flown (the effective wind w_eff = w - v_T, its mean, or none with an
    airspeed band) into table, made anew when that wind is not table_wind's (3,: m/s,
    then the period T of a revolution, s): the first step, each new stretch of a path."""
    wx, wy = table_wind_kernel(params.band, params.wind_x, params.wind_y, target_velocity[0],
                               target_velocity[1])  # fmt: skip
    if wx != table_wind[0] or wy != table_wind[1]:
        table_wind[2] = fill_table(wx, wy, params.speed, params.radius, table)
        table_wind[0] = wx
        table_wind[1] = wy
