"""The [planning] table (SPEC R25, R25b): the phase-1 planner, the hybrid A*'s keys and
the separation horizon of turn-limited agents, their bounds and derived values."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from ..errors import ScenarioWarning
from ..values import fmt_value, param
from .vehicle_checks import fastest_ground_speed

if TYPE_CHECKING:
    from .model import Scenario

METHODS = ("grid", "hybrid")  # SPEC R4-R5 (the paper's), R25
SEPARATIONS = ("blend", "predict")  # the laws' avoidance only (R12-R13), or R25b too
CURVATURES = (3, 5)
MAX_HEADINGS = 720
CROSS_TRACK_GAIN = 0.5  # k_e R_plan: the approach is 45 degrees at 2 R_plan off the path
# m: the largest cross_track_max measured (the fixed-wing-safety sweep as shipped, 170
# worlds in 12 configurations, 2026-12-25: R_min 1-5 m, still air and 0.3 vbar, 1 m cells,
# no turn lag; 0.53 m where validation does not warn of a reversal), SPEC R25's tracking
# bound
MEASURED_TRACKING = 1.05


@dataclass(frozen=True)
class Planning:
    """How phase 1 plans (SPEC R25): the paper's grid A* and Algorithm 1, or the hybrid
    A* of turn-limited arcs, and the fixed-wings' separation (R25b)."""

    method: str = field(default="grid", metadata=param(
        "choice", "", "grid: the paper's A* and Algorithm 1 (SPEC R4-R5); hybrid: arcs a "
        "fixed-wing can fly (SPEC R25)", choices=METHODS, omit_default=True))  # fmt: skip
    headings: int = field(default=72, metadata=param(
        "integer", "", "heading bins of the hybrid search, each (cell, bin) closed once",
        omit_default=True))  # fmt: skip
    step: float | None = field(
        default=None,
        metadata=param(
            "float", "m", "arc length of a hybrid primitive; default 1.5 cell diagonals"
        ),
    )
    curvatures: int = field(default=3, metadata=param(
        "integer", "", "3: curvatures -k_max, 0, k_max; 5: also +-k_max / 2",
        omit_default=True))  # fmt: skip
    separation: str | None = field(default=None, metadata=param(
        "choice", "", "blend: the laws' avoidance only (SPEC R12-R13); predict: turn-limited "
        "agents also keep apart by predicted arcs (SPEC R25b); default predict with hybrid "
        "planning, blend otherwise", choices=SEPARATIONS))  # fmt: skip
    separation_horizon: float | None = field(default=None, metadata=param(
        "float", "s", "how far ahead R25b predicts; default pi R_min / vbar, half a "
        "minimum turn"))  # fmt: skip


def is_hybrid(s: Scenario) -> bool:
    """Does phase 1 fly hybrid A* plans (SPEC R25)?"""
    return s.planning.method == "hybrid"


def plan_radius(s: Scenario) -> float:
    """R_plan = R_min (1 + |w| / vbar)^2 (m, SPEC R25): a ground-track circle R18b's bound
    says is flyable in the wind phase 1 flies in (its frame's, R26: w)."""
    return s.min_turn_radius * (1.0 + math.hypot(*s.wind.velocity) / s.agents.speed) ** 2


def separates(s: Scenario) -> bool:
    """Do turn-limited agents keep apart by prediction (SPEC R25b)? planning.separation,
    by default with hybrid planning; never for a vehicle that turns at once."""
    way = s.planning.separation or ("predict" if is_hybrid(s) else "blend")
    return way == "predict" and s.has("turn_rate_state")


def separation_horizon(s: Scenario) -> float:
    """R25b's horizon (s): planning.separation_horizon, by default pi R_min / vbar."""
    given = s.planning.separation_horizon
    return given if given is not None else math.pi * s.min_turn_radius / s.agents.speed


def primitive_step(s: Scenario) -> float:
    """planning.step (m), by default 1.5 cell diagonals, or a quarter turn of the
    tightest arc, pi R_plan / 2, when that is shorter (but at least a cell diagonal)."""
    step = s.planning.step
    if step is not None:
        return step
    diagonal = math.sqrt(2.0) * s.world.resolution
    return max(diagonal, min(1.5 * diagonal, 0.5 * math.pi * plan_radius(s)))


def warn_planning(s: Scenario) -> None:
    """SPEC R25: warn when hybrid plans fly with a margin rho below the tracking error
    measured, or with a turn lag the measurement did not have, and when a reversal does
    not fit in what an agent knows (warn_reversal)."""
    if not is_hybrid(s):
        return
    warn_reversal(s)
    lag = s.vehicle.params.turn_time_constant
    if s.agents.rho < MEASURED_TRACKING or lag:
        why = (f"agents.rho = {fmt_value(s.agents.rho)} m is below the largest tracking error "
               f"measured, {MEASURED_TRACKING} m" if not lag else
               f"vehicle.turn_time_constant = {fmt_value(lag)} s: the tracking error was "
               f"measured without a turn lag (at most {MEASURED_TRACKING} m)")  # fmt: skip
        warnings.warn(f"{s.name}: {why}; a hybrid plan's margin may not keep the agents out of "
                      "the obstacles (SPEC R25)", ScenarioWarning, stacklevel=4)  # fmt: skip


def horizon_known(s: Scenario) -> float:
    """How far (m) from an agent a hybrid plan may commit (SPEC R25's safety): r_d -
    MEASURED_TRACKING - (sqrt 2 + 1/4) delta_r. A vehicle follows a plan's arcs within
    the tracking bound; a sample is within a cell diagonal of every point of its cell
    and the samples are a quarter cell apart. So every obstacle cell within the tracking
    bound of an arc flown through white cells within this distance has its nearest point
    within r_d: it is seen (R1), and the cells within rho of it are gray on the map (R3,
    rho at least the tracking bound, else validation warns). Such an arc keeps out of
    every obstacle, whatever the agent has not seen."""
    reach = MEASURED_TRACKING + (math.sqrt(2.0) + 0.25) * s.world.resolution
    return s.agents.detection_radius - reach


def horizon_ahead(s: Scenario) -> float:
    """How near (m) of plan a committed horizon is due (SPEC R25's safety): two steps at
    the fastest ground speed."""
    return 2.0 * s.sim.dt * fastest_ground_speed(s)


def warn_reversal(s: Scenario) -> None:
    """SPEC R25's safety with R1: warn when 2 R_plan > horizon_known. A hybrid plan is
    committed to only as far as a loiter circle, 2 R_plan across, fits in the cells an
    agent knows free (ctrsim.planning.horizon); where none fits even from where it is,
    no plan can be committed to and it flies them as far as they go: an obstacle met
    round a corner may leave no way on but back, beyond what it has seen free."""
    loiter, known = 2.0 * plan_radius(s), horizon_known(s)
    if loiter > known:
        wind = " in the wind" if any(s.wind.velocity) else ""
        warnings.warn(f"{s.name}: a loiter circle of a hybrid plan, 2 R_plan = {loiter:.4g} m "
                      f"(R_plan = {plan_radius(s):.4g} m{wind}), does not fit in the "
                      f"{known:.4g} m an agent knows free, agents.detection_radius less the "
                      f"tracking bound ({MEASURED_TRACKING} m) and 1.66 cells; an agent may "
                      "sense an obstacle too late to turn clear of it (SPEC R25, R1)",
                      ScenarioWarning, stacklevel=5)  # fmt: skip


def check_planning(s: Scenario, p: list[str]) -> None:
    """The [planning] keys' bounds: hybrid needs a turn-limited vehicle; the heading bins,
    the primitives' number and length."""
    pl = s.planning
    if pl.method == "hybrid" and not s.has("turn_rate_state"):
        p.append(f'planning.method = "hybrid" needs a turn-limited vehicle (vehicle.model = '
                 f'"fixed-wing"); a {s.vehicle.model} vehicle flies the grid plans '
                 '(SPEC R25)')  # fmt: skip
    if not 8 <= pl.headings <= MAX_HEADINGS:
        p.append(f"planning.headings = {pl.headings} must lie in [8, {MAX_HEADINGS}] (heading "
                 "bins of the hybrid search)")  # fmt: skip
    horizon = pl.separation_horizon
    if horizon is not None and not 0 < horizon <= s.sim.t_max:
        p.append(f"planning.separation_horizon = {fmt_value(horizon)} must lie in (0, "
                 f"sim.t_max = {fmt_value(s.sim.t_max)}] s (SPEC R25b)")  # fmt: skip
    if pl.curvatures not in CURVATURES:
        p.append(f"planning.curvatures = {pl.curvatures} must be 3 or 5 (SPEC R25)")
    res = s.world.resolution
    diagonal = math.sqrt(2.0) * res
    if pl.step is not None and not diagonal <= pl.step <= 10.0 * res:
        p.append(f"planning.step = {fmt_value(pl.step)} must lie in [sqrt 2, 10] cells = "
                 f"[{diagonal:.4g}, {10 * res:g}] m: an arc of a hybrid plan leaves its cell "
                 "(SPEC R25)")  # fmt: skip
    elif pl.method == "hybrid" and s.min_turn_radius > 0 and s.agents.speed > 0:
        turn = primitive_step(s) / plan_radius(s)
        if turn > 0.5 * math.pi:
            p.append(f"planning.step = {primitive_step(s):.4g} m turns {turn:.3g} rad on the "
                     f"tightest arc (R_plan = {plan_radius(s):.4g} m); at most pi/2: the "
                     "following measures its way along an arc by the angle turned (a shorter "
                     "step, at least a cell diagonal, or a finer world.resolution)")  # fmt: skip
