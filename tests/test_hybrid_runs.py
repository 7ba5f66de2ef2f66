"""Hybrid planning and turn-limited separation in runs (SPEC R25, R25b): the keys,
what a run records, and R25b's choice against an oracle written here."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

import ctrsim
from ctrsim.angles import wrap_kernel
from ctrsim.engine.params import params_of
from ctrsim.engine.separation import SAMPLES, TIMES, separate
from ctrsim.errors import ScenarioError
from ctrsim.scenario import with_overrides
from ctrsim.scenario.planning import plan_radius, primitive_step
from ctrsim.vehicles.kernels import heading_kernel, turn_command_kernel

SMALL = """
name = "hybrid-small"
[world]
origin = [0.0, 0.0]
size = [80.0, 80.0]
resolution = 1.0
[target]
position = [65.0, 65.0]
[formation]
radius = 4.0
eps_g = 1.0
eps_a = 1.0
[agents]
speed = 1.0
detection_radius = 12.0
rho = 2.0
eps_w = 0.5
starts = [[8.0, 10.0], [12.0, 40.0]]
[sim]
dt = 0.1
t_max = 120.0
[vehicle]
model = "fixed-wing"
min_turn_radius = 2.0
[planning]
method = "hybrid"
[[obstacles]]
corner = [25.0, 20.0]
size = [20.0, 8.0]
[[obstacles]]
corner = [30.0, 45.0]
size = [8.0, 20.0]
"""


@pytest.fixture(scope="module")
def small() -> ctrsim.Scenario:
    return ctrsim.loads_scenario(SMALL)


@pytest.fixture(scope="module")
def small_run(small: ctrsim.Scenario) -> ctrsim.Result:
    return ctrsim.simulate(small)


def test_keys_are_validated_with_their_bounds(small: ctrsim.Scenario) -> None:
    point = ctrsim.load_scenario("paper-fig1")
    with pytest.raises(ScenarioError, match=r'planning.method = "hybrid" needs a turn-limited'):
        with_overrides(point, {"planning.method": "hybrid"})
    bad = {"planning.headings": 4, "planning.curvatures": 4, "planning.step": 0.5,
           "planning.separation_horizon": -1.0}  # fmt: skip
    for key, value in bad.items():
        with pytest.raises(ScenarioError, match=rf"{key} = {value:g} must"):
            with_overrides(small, {key: value})
    with pytest.raises(ScenarioError, match=r"planning.method = 'astar' must be one of"):
        with_overrides(small, {"planning.method": "astar"})


def test_grid_written_out_is_the_default_bit_for_bit() -> None:
    s = with_overrides(ctrsim.load_scenario("fixed-wing-fig1"), {"sim.t_max": 60.0})
    written = with_overrides(s, {"planning.method": "grid", "planning.separation": "blend"})
    a, b = ctrsim.simulate(s), ctrsim.simulate(written)
    assert np.array_equal(a.positions, b.positions)
    assert [e.to_json() for e in a.events] == [e.to_json() for e in b.events]


def test_a_hybrid_run_flies_arcs_within_the_plan_curvature(
    small: ctrsim.Scenario, small_run: ctrsim.Result
) -> None:
    plans = small_run.events_of("replan")
    assert plans and all("arcs" in e.detail for e in plans)
    m = small_run.metrics()
    assert m["plan_curvature_max"] == pytest.approx(1.0 / plan_radius(small))
    assert m["cross_track_max"] < small.agents.rho
    assert m["steps_inside_obstacle"] == 0
    for e in plans:  # each plan starts where the agent is when it is made
        k = round(e.time / small.sim.dt)
        start = np.asarray(e.detail["waypoints"][0])
        assert np.allclose(start, small_run.positions[k, e.agent, :2], atol=1e-12)


def test_a_hybrid_run_reproduces_bit_for_bit(small: ctrsim.Scenario,
                                             small_run: ctrsim.Result) -> None:  # fmt: skip
    again = ctrsim.simulate(small)
    assert np.array_equal(again.positions, small_run.positions)
    assert [e.to_json() for e in again.events] == [e.to_json() for e in small_run.events]


def test_on_conflict_replans_hybrid_plans_less(small: ctrsim.Scenario,
                                               small_run: ctrsim.Result) -> None:  # fmt: skip
    lazy = ctrsim.simulate(with_overrides(small, {"sim.replan": "on-conflict"}))
    assert 0 < lazy.metrics()["replans"] < small_run.metrics()["replans"]
    assert lazy.metrics()["steps_inside_obstacle"] == 0


def _encounter(angle: float, separation: str) -> tuple[float, float, list]:
    """The least distance (m) of two fixed-wings in open air steered to meet for 20 s
    (the second's heading angle: pi head-on, pi / 2 crossing), the target far beyond;
    the safe distance, and the avoid events."""
    s = with_overrides(ctrsim.loads_scenario(SMALL), {
        "agents.starts": [[20.0, 40.0], [40.0 - 20.0 * math.cos(angle),
                                          40.0 - 20.0 * math.sin(angle)]],
        "agents.headings": [0.0, math.degrees(angle)],
        "planning.separation": separation, "planning.method": "grid", "sim.t_max": 30.0,
        "obstacles": [], "agents.detection_radius": 20.0})  # fmt: skip
    sim = ctrsim.Simulation(s)
    towards = {0: 0.0, 1: angle}  # both at (40, 40) after 20 s, unless they turn
    least = math.inf
    while sim.steps_done < 200:
        state = sim.step(towards)
        least = min(least, float(np.hypot(*(state.positions[0, :2] - state.positions[1, :2]))))
    return least, s.safe_distance, sim.result().events_of("avoid")


@pytest.mark.parametrize("angle", [math.pi, math.pi / 2])
def test_predictive_separation_keeps_an_encounter_apart(angle: float) -> None:
    kept, safe, avoids = _encounter(angle, "predict")
    blended, _, none = _encounter(angle, "blend")
    assert blended < safe <= kept  # steered to meet, only R25b turns away
    assert not none
    starts = [e for e in avoids if e.detail["state"] == "start"]
    assert starts and all(e.detail["predicted_distance"] < safe for e in starts)


def _oracle(p, psi, omega, law, speed, r_d, horizon, safe, w_max):
    """R25b written from the SPEC, in numpy: agent 0's turn rate (nan: the law's)."""
    t = horizon * np.arange(TIMES + 1) / TIMES

    def track(x, y, heading, rate):
        if abs(rate * horizon) < 1e-12:
            return np.column_stack(
                [x + speed * t * np.cos(heading), y + speed * t * np.sin(heading)]
            )
        a = heading + rate * t
        return np.column_stack([x + speed / rate * (np.sin(a) - np.sin(heading)),
                                y + speed / rate * (np.cos(heading) - np.cos(a))])  # fmt: skip

    others = [track(*p[j], psi[j], omega[j]) for j in range(1, len(p))
              if np.hypot(*(p[j] - p[0])) <= r_d]  # fmt: skip

    def gap(rate):
        own = track(*p[0], psi[0], rate)
        return min((np.hypot(*(own - o).T).min() for o in others), default=np.inf)

    if gap(law) >= safe:
        return math.nan
    rates = [law, *(w_max * (2 * q / (SAMPLES - 1) - 1) for q in range(SAMPLES))]
    gaps = [gap(r) for r in rates]
    best = max(gaps)
    return min(
        (r for r, g in zip(rates, gaps, strict=True) if g == best), key=lambda r: abs(r - law)
    )


def test_the_separating_turn_is_the_oracles_on_random_states() -> None:
    s = with_overrides(ctrsim.loads_scenario(SMALL), {"agents.detection_radius": 20.0})
    params = params_of(s)
    rng = np.random.default_rng(7)
    separating = 0
    for _ in range(200):
        n = 3
        p = rng.uniform(0, 12, (n, 2))
        psi, omega = rng.uniform(-math.pi, math.pi, n), rng.uniform(-0.5, 0.5, n)
        command = np.column_stack([np.cos(psi + 0.3), np.sin(psi + 0.3)])  # the law's wish
        out, avoiding = np.full(n, np.nan), np.zeros(n, np.bool_)
        rows, xs, cursor = np.zeros((64, 5), np.int64), np.zeros(64), np.zeros(4, np.int64)
        separate(0, p, params, command, np.zeros((n, 2)), np.zeros(n), psi, omega,
                 np.full(n, np.nan), out, avoiding, rows, xs, cursor)  # fmt: skip
        psi_d = heading_kernel(command[0, 0], command[0, 1], 1.0, 0.0, 0.0)
        law = turn_command_kernel(psi[0], psi_d, params.heading_gain, params.omega_max, 0.0)
        want = _oracle(p, psi, omega, law, 1.0, s.agents.detection_radius,
                       params.separation_horizon, s.safe_distance, params.omega_max)  # fmt: skip
        if math.isnan(want):
            assert math.isnan(out[0])
        else:
            assert out[0] == pytest.approx(want, abs=1e-12)
            separating += 1
    assert separating > 20  # the separating branch was exercised


def test_the_replayed_arc_is_the_engines_along_a_run(small: ctrsim.Scenario) -> None:
    """Replayed along the recorded path from each plan (what the animation draws), the
    following rule gives the arc the compiled step flies, at every 25th step."""
    from ctrsim.control.transit import replayed_arc_kernel
    from ctrsim.results.plans import plan_rows

    sim = ctrsim.Simulation(small)
    checked = 0
    for k in range(1, 600):
        sim.step()
        if k % 25:
            continue
        result, plans = sim.result(), sim._run.state.plans
        for i in range(small.n_agents):
            made = [e for e in result.events_of("replan", i) if e.time <= (k - 1) * small.sim.dt]
            if not made or result.phase[k - 1, i] != 1:
                continue
            rows = plan_rows(made[-1].detail)
            since = round(made[-1].time / small.sim.dt)
            path = np.ascontiguousarray(result.positions[since:k, i, :2])
            leg = replayed_arc_kernel(path, np.ascontiguousarray(rows[:, :2]),
                                      np.ascontiguousarray(rows[:, 2:]))  # fmt: skip
            assert leg == int(plans.leg[i]), (k, i)
            checked += 1
    assert checked > 10


def test_the_law_study_draw_that_cut_into_an_obstacle_flies_clear() -> None:
    """law-study's draw (point 7, run 11: fixed-wings of R_min = 5 m in a wind of 0.3
    vbar) whose grid plans flew 230 steps inside an obstacle, in its first 200 s (they
    were at 49.7-134.7 s): the hybrid plans fly none of them."""
    path = Path(__file__).parent / "fixtures" / "law-study-fixed-wing-draw.toml"
    s = with_overrides(ctrsim.load_scenario(path), {"sim.t_max": 200.0})
    grid = ctrsim.simulate(s).metrics()
    hybrid = ctrsim.simulate(with_overrides(s, {"planning.method": "hybrid"})).metrics()
    assert grid["steps_inside_obstacle"] == 230
    assert hybrid["steps_inside_obstacle"] == 0 and hybrid["min_obstacle_clearance"] > 3.0


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper-fig1", "paper-fig2", "ring-6"])
def test_the_built_ins_flown_by_fixed_wings_with_hybrid_plans_form_clear(name: str) -> None:
    """Issue 27's target: the built-ins flown by fixed-wings with R_min up to rho (here
    at rho, 3 m) and hybrid plans, phase-lock in still air, form without a step inside
    an obstacle, the plans within their curvature bound."""
    s = ctrsim.load_scenario(name)
    s = with_overrides(s, {"vehicle.model": "fixed-wing", "vehicle.min_turn_radius": s.agents.rho,
                           "formation.law": "phase-lock", "planning.method": "hybrid"})  # fmt: skip
    m = ctrsim.simulate(s).metrics()
    assert m["formation_reached"], m["time_to_formation"]
    assert m["steps_inside_obstacle"] == 0 and m["min_obstacle_clearance"] > 0.0
    assert 0.0 < m["plan_curvature_max"] <= 1.0 / plan_radius(s) + 1e-12


def test_a_margin_below_the_measured_tracking_error_warns(small: ctrsim.Scenario) -> None:
    with pytest.warns(ctrsim.ScenarioWarning, match=r"agents.rho = 0.2 m is below the largest"):
        with_overrides(small, {"agents.rho": 0.2})
    with pytest.warns(ctrsim.ScenarioWarning, match=r"turn_time_constant = 0.5 s"):
        with_overrides(small, {"vehicle.turn_time_constant": 0.5})


def test_an_arc_may_turn_at_most_a_quarter_turn(small: ctrsim.Scenario) -> None:
    """The following measures progress by the angle turned (SPEC R25): a primitive that
    turns more than pi/2 is refused; the default step shrinks to fit a tight turn."""
    with pytest.raises(ScenarioError, match=r"planning.step = 2.828 m turns 2.83 rad on the"):
        with_overrides(small, {"vehicle.min_turn_radius": 1.0, "world.resolution": 2.0,
                               "agents.rho": 2.0, "formation.eps_a": 1.0})  # fmt: skip
    tight = with_overrides(small, {"vehicle.min_turn_radius": 1.0})
    assert primitive_step(tight) == pytest.approx(0.5 * math.pi)  # under 1.5 diagonals


def test_a_fixed_wing_with_no_heading_yet_plans_any_start_heading() -> None:
    """fixed-wing-safety's draw 9 (R_min = 5 m): agent 0 starts 7 m before an obstacle
    with the target behind it. From the direction to the target no flyable arc clears
    the obstacle, and the first plans found no path (R7 then flew it 246 steps into the
    obstacle); with no heading yet the search starts from every heading bin (the vehicle
    takes its first desired heading, R16), and the run plans at once and flies clear."""
    path = Path(__file__).parent / "fixtures" / "fixed-wing-start-by-a-wall.toml"
    s = ctrsim.load_scenario(path)
    assert s.planning.method == "hybrid" and s.initial_headings is None
    result = ctrsim.simulate(s)
    m = result.metrics()
    assert m["steps_inside_obstacle"] == 0 and m["no_path_events"] == 0
    first = result.events_of("replan", agent=0)[0]
    assert first.time == 0.0
    to_target = np.subtract(s.target.position, s.agents.starts[0])
    course = first.detail["arcs"][0][0]  # the plan's first course (rad)
    assert abs(wrap_kernel(course - math.atan2(to_target[1], to_target[0]))) > 0.5


def test_a_loiter_circle_beyond_what_an_agent_knows_warns() -> None:
    """fixed-wing-safety's world whose agent met an obstacle round a corner too late to
    turn clear (R_plan = 8.45 m in the wind) warns: a loiter circle, 2 R_plan across,
    does not fit in r_d less the tracking bound and 1.66 cells = 12.29 m (r_d = 15 m, 1 m
    cells); in still air R_min = 6 m fits (12 m) and does not warn, 6.2 m does."""
    path = Path(__file__).parent / "fixtures" / "fixed-wing-sensed-late.toml"
    with pytest.warns(ctrsim.ScenarioWarning, match=r"2 R_plan = 16.9 m \(R_plan = 8.45 m in "
                      r"the wind\), does not fit in the 12.29 m an agent knows"):  # fmt: skip
        s = ctrsim.load_scenario(path)
    still = {"wind.velocity": [0.0, 0.0], "vehicle.min_turn_radius": 6.0}
    with warnings.catch_warnings():
        warnings.simplefilter("error", ctrsim.ScenarioWarning)
        with_overrides(s, still)
    with pytest.warns(ctrsim.ScenarioWarning, match=r"2 R_plan = 12.4 m"):
        with_overrides(s, still | {"vehicle.min_turn_radius": 6.2})
