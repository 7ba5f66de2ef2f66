"""The scalars of a run (state.Params): those every law and vehicle model shares, and
every slot module's own (ctrsim.registry.kernel_fields), built from a Scenario."""

from __future__ import annotations

from typing import NamedTuple

from ..registry import index, kernel_fields
from ..scenario import DEADLOCK_MODES, Scenario
from ..scenario.planning import (
    CROSS_TRACK_GAIN,
    horizon_ahead,
    horizon_known,
    is_hybrid,
    plan_radius,
    separates,
    separation_horizon,
)


class CoreParams(NamedTuple):
    """The scalars of a run every law and vehicle model shares (SI units: m, s, m/s);
    Params adds the slot modules' own (ctrsim.registry.kernel_fields)."""

    dt: float  # s
    steps: int  # the run records steps + 1 positions
    speed: float  # vbar
    eps_w: float  # waypoint reached within this (law 9)
    radius: float  # L_g
    eps_g: float
    l_a: float
    eps_a: float
    altitude: float  # z_d (3D)
    eps_z: float
    climb: float  # vbar_z
    switch_radius: float  # D = 2 l + L_g
    r_d2: float  # detection radius squared
    on_conflict: bool  # SPEC R6 policy
    deadlock: int  # 0 off, 1 detect, 2 resolve (SPEC R8)
    window: int  # T_dl / dt steps
    threshold: float  # vbar T_dl / 10
    law: int  # index into registry.LAWS (formation.law)
    model: int  # index into registry.VEHICLES (vehicle.model)
    target_motion: int  # index into registry.TARGETS (SPEC R26)
    link: int  # index into registry.LINKS (SPEC R29)
    hears: bool  # agents know each other by messages (R29): beliefs and claimed ranks
    wp_reach: float  # a waypoint counts reached within this: eps_w, max(eps_w, R_min) (R18b)
    cross: bool  # also when the agent crosses the line through it (R18b)
    calm: bool  # no wind and no gusts: the point model's velocity is its command
    wind_x: float  # m/s, the mean wind (R18)
    wind_y: float
    omega_max: float  # rad/s, vbar / R_min (R16; inf for a model that turns at once)
    band: bool  # an airspeed band (SPEC R27): the airspeed varies within [v_min, v_max]
    v_min: float  # m/s
    v_max: float  # m/s
    noisy: bool  # any imperfect sensing (SPEC R22): the step draws its noise
    seed: int  # sim.seed, the noise's (ctrsim.engine.noise)
    position_noise: float  # m, sigma on the other agents' positions as sensed
    own_noise: float  # m, sigma on an agent's estimate of its own position
    miss: float  # probability of missing an obstacle cell within r_d, per step
    agent_miss: float  # probability of missing a sensed agent, per step
    hybrid: bool  # phase 1 flies hybrid A* plans (SPEC R25)
    cross_track_gain: float  # k_e (1/m) of their following
    plan_curvature: float  # k_max = 1 / R_plan (1/m), of their loiter circles
    known: float  # m, how far the map's white cells are known free (their horizon)
    ahead: float  # m, a committed horizon this near is due
    separation: bool  # turn-limited agents separate by prediction (SPEC R25b)
    separation_horizon: float  # s, its horizon


# The scalars of a run: CoreParams' and every slot module's (its KERNEL_FIELDS, by name).
Params = NamedTuple(
    "Params",
    [*CoreParams.__annotations__.items(), *((k, type(v)) for k, v in kernel_fields().items())],
)


def params_of(s: Scenario) -> Params:
    """The scalars of scenario s."""
    f, a, sim = s.formation, s.agents, s.sim
    window, threshold = 1, 0.0
    if sim.deadlock != "off":  # a window longer than the run never closes: steps + 1
        ratio = sim.deadlock_window / sim.dt
        window = max(1, round(ratio)) if ratio <= s.steps else s.steps + 1
        threshold = a.speed * sim.deadlock_window / 10.0
    three, band = s.dim == 3, s.vehicle.airspeed_range
    return Params(
        dt=float(sim.dt), steps=int(s.steps), speed=float(a.speed), eps_w=float(a.eps_w),
        radius=float(f.radius), eps_g=float(f.eps_g), l_a=float(s.l_a), eps_a=float(f.eps_a),
        altitude=float(f.altitude) if three else 0.0, eps_z=float(f.eps_z) if three else 0.0,
        climb=float(a.climb_speed) if three else 0.0, switch_radius=float(s.switch_radius),
        r_d2=float(a.detection_radius * a.detection_radius),
        on_conflict=sim.replan == "on-conflict",
        deadlock=DEADLOCK_MODES.index(sim.deadlock), window=int(window),
        threshold=float(threshold), law=index("law", f.law),
        model=index("vehicle", s.vehicle.model), target_motion=index("target", s.target_slot.NAME),
        link=index("link", s.link_slot.NAME), hears=s.has("hears"),
        wp_reach=float(s.waypoint_reach), cross=s.has("passes_waypoints"), calm=s.calm,
        wind_x=float(s.wind.velocity[0]), wind_y=float(s.wind.velocity[1]),
        omega_max=float(s.max_turn_rate), band=band is not None,
        v_min=float(band[0]) if band else 0.0, v_max=float(band[1]) if band else 0.0,
        noisy=s.noisy,
        seed=int(sim.seed), position_noise=float(s.sensing.position_noise),
        own_noise=float(s.sensing.own_position_noise), miss=float(s.sensing.miss_probability),
        agent_miss=float(s.sensing.agent_miss_probability), hybrid=is_hybrid(s),
        cross_track_gain=CROSS_TRACK_GAIN / plan_radius(s) if is_hybrid(s) else 0.0,
        plan_curvature=1.0 / plan_radius(s) if is_hybrid(s) else 0.0,
        known=horizon_known(s), ahead=horizon_ahead(s),
        separation=separates(s), separation_horizon=separation_horizon(s),
        **(kernel_fields() | _slot_values(s)),
    )  # fmt: skip


def _slot_values(s: Scenario) -> dict[str, object]:
    """The kernel scalars of scenario s's slot modules (ctrsim.registry)."""
    out: dict[str, object] = {}
    for slot in (s.law_slot, s.vehicle_slot, s.target_slot, s.link_slot):
        out |= slot.kernel_values(s)
    return out
