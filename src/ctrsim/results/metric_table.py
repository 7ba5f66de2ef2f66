"""The one table of a run's metrics (metrics.json, SPEC section 6): each figure's name,
unit, meaning, whether it is streamed (counted over every step, so kept in metrics.json
for a run recorded every k > 1 steps), and whether a sweep stores it as a column. The
units of tables and reports, the run folder's streamed figures, the sweep database's
columns and the docs' metrics reference all come from it."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Metric:
    """One figure of metrics(): name, unit ("" for counts and flags), meaning, streamed,
    stored (a column of results.sqlite), and whether only a 3D run has it."""

    name: str
    unit: str
    doc: str
    streamed: bool = False
    stored: bool = True
    only_3d: bool = False


METRICS = (
    Metric("formation_reached", "", "there is a time ``t_f`` from which, for ``hold_time``, "
           "every agent is within ``formation_tol * L_g`` of the circle about the target "
           "where it is then (SPEC R26), every follower within ``formation_tol`` of a slot "
           "of its own (the slot order at every step of the hold, R21b) and every side "
           "between angular neighbours within ``formation_tol * l`` of ``l`` (with time "
           "spacing the slot test takes the sides' place, R28), the slot order is right "
           "at the end and no two agents end with one rank (SPEC R29); in a flight (SPEC "
           "R24), no vehicle was lost before the hold ended (a lost one's agent stands "
           "where it was last seen)"),
    Metric("time_to_formation", "s", "that ``t_f`` in seconds, or null", streamed=True),
    Metric("formation_time_1pct", "s", "the first time from which every side error stays "
           "below 1 % of ``l`` (time spacing: every slot error below 1 % of a slot, SPEC "
           "R28) to the end, or null", streamed=True),
    Metric("formation_held_fraction", "", "share of the steps from ``time_to_formation`` "
           "to the end in which the formation test holds (1: it never broke; a moving "
           "target's turns or gusts break it for a while), or null", streamed=True),
    Metric("slot_order_ok", "", "the followers end in their slots' order (SPEC R21), "
           "checked at the last step; ``formation_reached`` requires it"),
    Metric("final_radius_error_max", "m", "the largest absolute radius error at the last "
           "step"),
    Metric("final_side_error_max", "m", "the largest absolute side error at the last step"),
    Metric("final_slot_error_max", "slots", "the largest follower's distance from its slot "
           "at the last step, in slots (``2 pi / n``; by angle, or by time phase with time "
           "spacing, SPEC R21, R28); null unless every agent has a rank"),
    Metric("min_interagent_distance", "m", "over the whole run (in space in 3D)",
           streamed=True),
    Metric("min_obstacle_clearance", "m", "smallest distance from any agent to any true "
           "obstacle cell over the run (null without obstacles)", streamed=True),
    Metric("steps_inside_obstacle", "steps", "steps in which some agent was in a true "
           "obstacle cell: 0 in every valid point-model scenario that validation does not "
           "warn about (see :doc:`/model/limits`)", streamed=True),
    Metric("replans", "", "successful plans, the initial ones included"),
    Metric("no_path_events", "", "planning attempts that found no path (SPEC R7)"),
    Metric("deadlocks", "", "``deadlock`` events: phase-1 agents caught in cyclic behaviour "
           "(SPEC R8)"),
    Metric("plan_curvature_max", "1/m", "the largest curvature of a hybrid plan's arcs "
           "(SPEC R25: at most ``1 / R_plan``); null for grid plans"),
    Metric("cross_track_max", "m", "the largest distance of a phase-1 agent from the "
           "hybrid plan it flies, at the recorded steps (SPEC R25's tracking error); null "
           "for grid plans"),
    Metric("path_length", "m", "distance flown, per agent", streamed=True),
    Metric("max_turn_rate", "rad/s", "the greatest turn rate, from the headings (SPEC "
           "R18b)", streamed=True),
    Metric("turn_saturation_fraction", "", "share of agent-steps with a turn rate within "
           "1e-6 of ``omega_max`` (0 for a vehicle that turns at once; null for one whose "
           "turn rates are not known)", streamed=True),
    Metric("ground_speed_min", "m/s", "least ground speed: the vehicle's velocity, its air "
           "velocity along the heading flown plus the mean wind (and its climb; SPEC R18, "
           "R21b)", streamed=True),
    Metric("ground_speed_max", "m/s", "greatest ground speed, likewise (SPEC R18)",
           streamed=True),
    Metric("airspeed_min", "m/s", "least horizontal airspeed flown: ``vbar`` (less the "
           "climb in 3D) unless ``vehicle.airspeed_range`` lets it vary (SPEC R27)",
           streamed=True),
    Metric("airspeed_max", "m/s", "greatest horizontal airspeed flown, likewise",
           streamed=True),
    Metric("airspeed_saturation_fraction", "", "share of agent-steps flown at an end of "
           "the airspeed band (within 1e-6; 0 without a band, SPEC R27)", streamed=True),
    Metric("delivery_ratio", "", "messages delivered by the end of the run over those sent "
           "to agents within ``comms.range`` (SPEC R29; those still in flight count as not "
           "delivered); null without a ``[comms]`` table or when none was sent"),
    Metric("message_age_mean", "s", "mean age of the leader belief a follower's law used "
           "while the leader was beyond ``r_d`` (within it the leader is sensed, SPEC R29); "
           "null without a ``[comms]`` table or when none was used"),
    Metric("message_age_max", "s", "the largest such age, likewise"),
    Metric("rank_conflicts", "", "``rank_conflict`` events: an agent heard one that "
           "entered ``B(p_g, D)`` first holding its rank (SPEC R29); null without a "
           "``[comms]`` table"),
    Metric("ranks", "", "per agent, 0 = never entered ``B(p_g, D)``"),
    Metric("sim_time", "s", "simulated seconds"),
    Metric("steps", "", "Euler steps", streamed=True),
    Metric("wall_time", "s", "seconds of computing (compiling the kernels on a first run "
           "excluded)"),
    Metric("final_altitude_error_max", "m", "3D only: the largest distance from the plane "
           "``z = z_d`` at the last step", only_3d=True),
)  # fmt: skip
BY_NAME = {m.name: m for m in METRICS}
UNITS = {m.name: m.unit for m in METRICS if m.unit}  # as tables show them
STREAMED = tuple(m.name for m in METRICS if m.streamed)
STORED = tuple(m.name for m in METRICS if m.stored)  # the sweep database's metric columns


def names(dim: int) -> tuple[str, ...]:
    """The names of metrics() of a run in dim dimensions (2 or 3), in their order."""
    return tuple(m.name for m in METRICS if dim == 3 or not m.only_3d)
