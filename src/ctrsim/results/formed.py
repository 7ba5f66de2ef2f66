"""The formation test of SPEC section 6 (R21, R21b, R28) at each step: radius and side
errors about the target where it is at that step (R26), each follower's slot error, and
whether the polygon stands. The metrics, the env's termination and the bridge's end of a
flight all call these."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .trajectory import PHASE_FORMATION

if TYPE_CHECKING:
    from ..scenario import Scenario


def _offset(positions: np.ndarray, target: np.ndarray) -> np.ndarray:
    """positions (..., n, dim) less the target (2,) or per step (..., 2): (..., n, 2)."""
    return positions[..., :2] - np.asarray(target, np.float64)[..., None, :2]


def radius_errors(positions: np.ndarray, target: np.ndarray, radius: float) -> np.ndarray:
    """| ||p_i - p_g|| - L_g | for every step and agent, shape (T, n): positions (T, n,
    dim), m; target (2,) or (T, 2), m."""
    offset = _offset(positions, target)
    return np.abs(np.hypot(offset[..., 0], offset[..., 1]) - radius)


def neighbour_pairs(positions: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Indices (T, m, 2) of angular neighbours around the target: the polygon's sides."""
    offset = _offset(positions, target)
    order = np.argsort(np.arctan2(offset[..., 1], offset[..., 0]), axis=-1, kind="stable")
    n = positions.shape[-2]
    m = 1 if n == 2 else n
    nxt = np.roll(order, -1, axis=-1)
    return np.stack([order[..., :m], nxt[..., :m]], axis=-1)


def side_errors(positions: np.ndarray, target: np.ndarray, side: float) -> np.ndarray:
    """| ||p_i - p_j|| - l | for each pair of angular neighbours, shape (T, m)."""
    pairs = neighbour_pairs(positions, target)
    x, y = positions[..., 0], positions[..., 1]  # gathered a coordinate at a time: faster
    i, j = pairs[..., 0], pairs[..., 1]
    dx = np.take_along_axis(x, i, axis=-1) - np.take_along_axis(x, j, axis=-1)
    dy = np.take_along_axis(y, i, axis=-1) - np.take_along_axis(y, j, axis=-1)
    return np.abs(np.hypot(dx, dy) - side)


def wrapped(angles: np.ndarray) -> np.ndarray:
    """Angles (rad, any shape) wrapped into [-pi, pi) (numpy; ctrsim.angles.wrap_kernel
    is the compiled form, into (-pi, pi], for the step)."""
    return (angles + np.pi) % (2.0 * np.pi) - np.pi


def phases(s: Scenario, positions: np.ndarray, target: np.ndarray,
           velocity: np.ndarray) -> np.ndarray:  # fmt: skip
    """Each agent's phase on the circle in turns, (T, n): its angle about p_g over 2 pi
    (angle spacing, SPEC R11), or its time phase tau on the circle as flown at that step
    (time spacing, R28: in w_eff = w - v_T, or none with an airspeed band, R27;
    ctrsim.control.time_phase, as the law has it).
    positions (T, n, dim), target and velocity (T, 2): the target at those steps."""
    offset = _offset(positions, target)
    theta = np.arctan2(offset[..., 1], offset[..., 0])
    if s.spacing != "time":
        return theta / (2.0 * np.pi)
    from ..control.time_phase import table_wind, time_phases  # numba: only for time spacing

    out = np.empty_like(theta)
    unique, which = np.unique(np.asarray(velocity)[..., :2].reshape(-1, 2), axis=0,
                              return_inverse=True)  # fmt: skip
    which = which.reshape(theta.shape[:-1])
    for u, v_t in enumerate(unique):
        rows = which == u
        wind = table_wind(s.has_airspeed_band, s.wind.velocity, v_t)
        out[rows] = time_phases(theta[rows], wind, s.agents.speed, s.formation.radius)
    return out


def slot_errors(s: Scenario, positions: np.ndarray, rank: np.ndarray, target: np.ndarray,
                velocity: np.ndarray) -> np.ndarray:  # fmt: skip
    """Each agent's distance from its slot in slots, (T, n): |e_k| / (2 pi / n) with e_k
    its phase less its slot's, -(k - 1) / n turns from the leader's (SPEC R21, R28); 0
    for the leader, inf for an agent without a rank (rank (T, n), 0: none) or a step
    without a leader. positions (T, n, dim); target and velocity (T, 2)."""
    n = positions.shape[-2]
    phase = phases(s, positions, target, velocity)
    rank = np.asarray(rank)
    is_leader = rank == 1
    lead = np.take_along_axis(phase, is_leader.argmax(axis=-1)[..., None], axis=-1)
    off = phase - (lead - (rank - 1) / n)
    errors = np.abs(off - np.ceil(off - 0.5)) * n  # wrapped into (-1/2, 1/2] turns
    return np.where((rank > 0) & is_leader.any(axis=-1, keepdims=True), errors, np.inf)


def formation_ok(s: Scenario, positions: np.ndarray, rank: np.ndarray, target: np.ndarray,
                 velocity: np.ndarray, sides: np.ndarray | None = None) -> np.ndarray:  # fmt: skip
    """Per step (T,): every agent within tol_r of C(p_g, L_g) (in 3D also of the plane z =
    z_d), every follower within formation_tol of its slot (SPEC R21b: the slot order
    holds at this step), and, with angle spacing, every side within tol_l of l (with
    time spacing the slot error takes the side's place, R28). positions (T, n, dim);
    rank (T, n); target and velocity (T, 2): the target at those steps; sides: their
    side errors, if already computed."""
    tol, radius = s.sim.formation_tol, s.formation.radius
    ok = (radius_errors(positions, target, radius) <= tol * radius).all(axis=-1)
    if s.dim == 3:
        z_err = np.abs(positions[..., 2] - s.formation.altitude)
        ok &= (z_err <= tol * radius).all(axis=-1)
    ok &= (slot_errors(s, positions, rank, target, velocity) <= tol).all(axis=-1)
    if s.spacing != "time":
        if sides is None:
            sides = side_errors(positions, target, s.side)
        ok &= (sides <= tol * s.side).all(axis=-1)
    return ok


def slot_order_ok(s: Scenario, final: np.ndarray, rank: np.ndarray, target: np.ndarray,
                  velocity: np.ndarray) -> bool:  # fmt: skip
    """SPEC R21: at the end every follower of rank k lies within formation_tol of its
    slot (final: positions (n, dim); rank (n,), 0 for an agent that never entered: then
    False; target and velocity (2,): the target at the end)."""
    n = s.n_agents
    if sorted(int(k) for k in rank) != list(range(1, n + 1)):
        return False
    errors = slot_errors(s, final[None], np.asarray(rank)[None], np.asarray(target)[None],
                         np.asarray(velocity)[None])  # fmt: skip
    return bool(np.all(errors <= s.sim.formation_tol))


def target_states(s: Scenario, steps: np.ndarray) -> np.ndarray:
    """The target at steps (m,) of a run of s: (m, 4) rows (x, y, vx, vy), m and m/s, as
    the step computes them (SPEC R26: its motion's kernel, ctrsim.targets)."""
    if not s.moving_target:  # still: no kernel to load
        out = np.zeros((len(steps), 4))
        out[:, :2] = s.target.position
        return out
    return s.target_slot.states(s, steps)


def formed_at(s: Scenario, positions: np.ndarray, phase: np.ndarray, rank: np.ndarray,
              step: int) -> bool:  # fmt: skip
    """formation_ok of one moment: positions (n, dim), m, phases and ranks (n,) at step
    (the target where it is then): a Simulation's state, a flight's placed vehicles."""
    where = target_states(s, np.array([step]))
    ranks = np.where(np.asarray(phase) == PHASE_FORMATION, rank, 0)
    return bool(formation_ok(s, np.asarray(positions)[None], ranks[None], where[:, :2],
                             where[:, 2:])[0])  # fmt: skip


def held_rows(s: Scenario, hold_time: float | None = None) -> float:
    """The steps in a row in formation that count as the formation reached: those of
    hold_time (s; default s.hold_time), both ends included (inf when hold_time is inf).
    The metrics, the env's termination and the bridge's end of a flight all count so."""
    hold = (s.hold_time if hold_time is None else hold_time) / s.sim.dt
    return math.ceil(hold - 1e-9) + 1 if math.isfinite(hold) else math.inf
