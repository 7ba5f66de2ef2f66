"""Formation in a moving frame (SPEC section 13): a moving target (R26), the airspeed
band (R27), time spacing (R28) and the slot order over the hold (R21b)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

import ctrsim
from ctrsim.control.time_phase import time_phases
from ctrsim.engine.simulation import Simulation
from ctrsim.planning import PlanMemo, planner_for
from ctrsim.scenario import with_overrides
from ctrsim.targets import moving


def fig1(**changes) -> ctrsim.Scenario:
    return with_overrides(ctrsim.load_scenario("paper-fig1"), changes)


def polygon(centre, radius: float, leader_angle: float, order) -> np.ndarray:
    """Positions (n, 2) on the circle: agent order[k] at the slot of rank k + 1."""
    n = len(order)
    out = np.empty((n, 2))
    for k, agent in enumerate(order):
        a = leader_angle - 2.0 * math.pi * k / n
        out[agent] = (centre[0] + radius * math.cos(a), centre[1] + radius * math.sin(a))
    return out


# ------------------------------------------------------------------ R21b


def test_a_team_swapped_then_right_is_dated_from_when_the_order_held() -> None:
    """SPEC R21b, built with Simulation: the team is placed on a turning triangle about
    the target, ranks 2 and 3 swapped for the first 200 s and in their slots after. The
    sides are perfect all along, so a check of the order at the last step only dated the
    formation from 0 s; the order over the whole hold dates it from 200 s."""
    s = fig1(**{"sim.t_max": 400.0})
    sim = Simulation(s)
    swapped, right = (0, 2, 1), (0, 1, 2)  # agent at the slot of rank 1, 2, 3
    while not sim.done:
        t = sim.t
        order = swapped if t < 200.0 - 1e-9 else right
        sim.place(polygon(s.target.position, s.formation.radius, 0.1 * t, order))
        sim.step()
    m = sim.result().metrics()
    assert list(sim.state.ranks) == [1, 2, 3]
    assert m["time_to_formation"] == pytest.approx(200.0)
    assert m["formation_reached"] and m["slot_order_ok"]


def test_ground_speeds_are_the_vehicles_velocity_not_the_chord() -> None:
    """SPEC R21b: a fixed-wing turning at omega_max flies a chord shorter than its arc;
    its ground speed in still air is vbar exactly, which the displacement over dt read
    low."""
    s = with_overrides(ctrsim.load_scenario("fixed-wing-fig1"), {"wind.velocity": [0.0, 0.0]})
    m = ctrsim.simulate(with_overrides(s, {"sim.t_max": 200.0})).metrics()
    assert m["turn_saturation_fraction"] > 0  # it does turn at omega_max
    assert m["ground_speed_min"] == pytest.approx(1.0, abs=1e-12)
    assert m["ground_speed_max"] == pytest.approx(1.0, abs=1e-12)


# ------------------------------------------------------------------ R26: the target moves


def test_a_path_is_piecewise_linear_and_held_after_its_last_point() -> None:
    """target.path from target.position at t = 0, linear between its points, still after."""
    s = fig1(**{"target.path": [[100.0, 140.0, 150.0], [200.0, 140.0, 130.0]]})
    where = moving.states(s, np.array([0, 500, 1000, 1500, 2000, 5000]))
    np.testing.assert_allclose(
        where[:, :2],
        [[150, 150], [145, 150], [140, 150], [140, 140], [140, 130], [140, 130]],
        atol=1e-12,
    )
    np.testing.assert_allclose(where[:, 2:], [[-0.1, 0], [-0.1, 0], [0, -0.2], [0, -0.2],
                                              [0, 0], [0, 0]], atol=1e-12)  # fmt: skip


def test_the_step_moves_the_target_as_the_figures_place_it() -> None:
    """The compiled step's p_g at step k is the track's (one kernel): Simulation's state
    and SimState.target agree with states() bit for bit."""
    s = fig1(**{"target.velocity": [-0.1, -0.05], "sim.t_max": 50.0})
    sim = Simulation(s)
    sim.run(until=30.0)
    k = sim.state.step
    assert np.array_equal(sim.state.target, moving.states(s, np.array([k]))[0, :2])
    sim.step()
    assert np.array_equal(sim._run.state.team.target, moving.states(s, np.array([k]))[0, :2])


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"target.velocity": [0.1, 0.0], "target.path": [[10.0, 150.0, 140.0]]},
         "one of velocity"),
        ({"target.path": [[10.0, 150.0, 140.0], [5.0, 150.0, 130.0]]}, "must increase"),
        ({"target.path": [[0.0, 150.0, 140.0]]}, "must increase from a first time > 0"),
        ({"target.path": [[10.0, 250.0, 140.0]]}, r"target.path\[0\] = \[250, 140\] lies outside"),
        ({"target.velocity": [0.3, 0.0]}, "the target at sim.t_max = \\[390, 150\\] lies outside"),
        ({"target.velocity": [-0.1, 0.0], "wind.velocity": [0.95, 0.0]},
         "effective wind .* reaches 1.05 m/s; it must stay < agents.speed = 1"),
        ({"target.path": [[10.0, 150.0]]},
         r"target.path\[0\] = \[10.0, 150.0\] must be a list of 3"),
    ],
)  # fmt: skip
def test_target_motion_is_validated_with_named_bounds(changes, message) -> None:
    with pytest.raises(ctrsim.ScenarioError, match=message):
        fig1(**changes)


def test_a_still_target_written_as_a_zero_velocity_flies_the_same_run() -> None:
    """target.velocity = [0, 0] takes the moving target's path through the step (its
    kernel, the goal cell's checks, the planner aimed at the goal cell, the frames): the
    same trajectory as the still target (paper-fig1 never plans to the ball, whose centre
    alone differs)."""
    still = ctrsim.simulate(fig1(**{"sim.t_max": 300.0}))
    zero = ctrsim.simulate(fig1(**{"sim.t_max": 300.0, "target.velocity": [0.0, 0.0]}))
    assert zero.scenario.has("moves")
    np.testing.assert_array_equal(still.positions, zero.positions)


def test_the_memo_keys_plans_by_goal_cell_and_gives_fresh_plans() -> None:
    """SPEC R26: the plan memo's key includes the goal cell; a memo asked for the same map
    and start with two goals gives each goal's fresh plan, kept or not."""
    s = fig1(**{"target.velocity": [-0.1, -0.05]})
    colour = np.zeros(s.world.shape, np.uint8)
    colour[100:110, 60:140] = 2
    memo, fresh = PlanMemo(planner_for(s), s.world.shape), planner_for(s)
    for _ in range(3):  # seen, kept, reused
        for goal in ((150, 150), (120, 170)):
            got = memo.plan(colour, (20, 20), 7, goal)
            want = fresh.plan(colour, (20, 20), goal)
            assert np.array_equal(got.cells, want.cells) and got.cells[-1].tolist() == list(goal)
    assert memo.reused > 0


def test_a_still_planner_refuses_another_goal() -> None:
    s = fig1()
    with pytest.raises(ValueError, match="target is still"):
        planner_for(s).plan(np.zeros(s.world.shape, np.uint8), (20, 20), (120, 170))


@pytest.mark.parametrize("name", ["convoy", "target-orbit"])
def test_the_moving_target_built_ins_form_and_stay_clear(name: str) -> None:
    """convoy (a road at 0.3 vbar) and target-orbit (a target that turns) form about the
    moving target, with nothing inside an obstacle and no pair below l_a - eps_a."""
    s = ctrsim.load_scenario(name)
    m = ctrsim.simulate(s).metrics()
    assert m["formation_reached"] and m["time_to_formation"] < 400.0
    assert m["steps_inside_obstacle"] == 0
    assert m["min_interagent_distance"] > s.safe_distance
    assert m["final_slot_error_max"] < 0.01 and m["final_radius_error_max"] < 0.25


def test_agents_circle_the_target_where_it_is_not_where_it_was() -> None:
    """The radius errors are taken about p_g(t): a polygon placed about the moving target
    is formed from the start, one placed about its first position is not."""
    s = fig1(**{"target.velocity": [-0.05, 0.0], "sim.t_max": 150.0})
    for about_now, formed in ((True, True), (False, False)):
        sim = Simulation(s)
        while not sim.done:
            centre = sim.state.target if about_now else s.target.position
            sim.place(polygon(centre, s.formation.radius, 0.1 * sim.t, (0, 1, 2)))
            sim.step()
        assert sim.result().metrics()["formation_reached"] is formed


# ------------------------------------------------------------------ R28: time spacing


def test_time_phases_are_the_integral_of_the_inverse_ground_speed() -> None:
    """tau(theta) against scipy's quad of L_g / v_g(theta) (an independent integration)."""
    speed, radius, wind = 1.0, 10.0, (0.3, -0.2)

    def inverse(theta: float) -> float:
        tx, ty = -math.sin(theta), math.cos(theta)
        cross = tx * wind[1] - ty * wind[0]
        return radius / (tx * wind[0] + ty * wind[1] + math.sqrt(speed**2 - cross**2))

    period = quad(inverse, -math.pi, math.pi, limit=200)[0]
    angles = np.array([-3.0, -1.0, 0.0, 0.5, 2.0, 3.1])
    want = [quad(inverse, -math.pi, a, limit=200)[0] / period for a in angles]
    np.testing.assert_allclose(time_phases(angles, wind, speed, radius), want, atol=2e-7)


def test_without_effective_wind_time_spacing_is_angle_spacing() -> None:
    """SPEC R28: w_eff = 0 gives tau = (theta + pi) / (2 pi) to rounding, so the
    phase-lock law flies the same triangle by either spacing."""
    angles = np.linspace(-math.pi, math.pi, 1001)[:-1]
    np.testing.assert_allclose(time_phases(angles, (0.0, 0.0), 1.0, 10.0),
                               (angles + math.pi) / (2 * math.pi), atol=1e-12)  # fmt: skip
    base = {"formation.law": "phase-lock", "sim.t_max": 500.0}
    angle = ctrsim.simulate(fig1(**base)).metrics()
    time = ctrsim.simulate(fig1(**base, **{"formation.spacing": "time"})).metrics()
    assert time["time_to_formation"] == pytest.approx(angle["time_to_formation"], abs=0.5)


def test_time_spacing_needs_the_phase_lock_law() -> None:
    with pytest.raises(
        ctrsim.ScenarioError, match=r'only meaningful with formation\.law = "phase-lock"'
    ):
        fig1(**{"formation.spacing": "time"})


def test_time_spacing_holds_the_formation_in_wind_where_angles_cannot() -> None:
    """SPEC R28 on paper-fig1 in a 0.3 vbar wind: angle spacing never comes within 1 % of
    the sides; time spacing forms and ends within 1e-3 of a slot and 0.05 m of radius."""
    base = {"formation.law": "phase-lock", "wind.velocity": [0.3, 0.0]}
    angle = ctrsim.simulate(fig1(**base)).metrics()
    time = ctrsim.simulate(fig1(**base, **{"formation.spacing": "time"})).metrics()
    assert not angle["formation_reached"] and angle["formation_time_1pct"] is None
    assert time["formation_reached"] and time["formation_time_1pct"] < 400.0
    assert time["final_slot_error_max"] < 1e-3 and time["final_radius_error_max"] < 0.05


def test_fixed_wing_wind_forms() -> None:
    """The built-in fixed-wing-wind (fixed-wing-fig1's world, R_min 3 m, wind 0.2 vbar,
    time spacing) forms, where fixed-wing-fig1 (angle spacing) does not."""
    m = ctrsim.simulate(ctrsim.load_scenario("fixed-wing-wind")).metrics()
    assert m["formation_reached"] and m["slot_order_ok"]
    assert m["final_slot_error_max"] < 0.01


# ------------------------------------------------------------------ R27: the airspeed band


def test_the_band_holds_the_relative_speed_and_forms_in_wind() -> None:
    """SPEC R27: with the band vbar +- (|w| + 0.05) and angle spacing, phase-lock forms
    in a 0.3 vbar wind; the airspeed stays in the band and reaches vbar +- |w|."""
    s = fig1(**{"formation.law": "phase-lock", "wind.velocity": [0.3, 0.0],
                "vehicle.airspeed_range": [0.65, 1.35]})  # fmt: skip
    r = ctrsim.simulate(s)
    m = r.metrics()
    assert m["formation_reached"] and m["final_side_error_max"] < 0.05
    assert 0.65 <= m["airspeed_min"] < 0.72 and 1.28 < m["airspeed_max"] <= 1.35
    assert m["airspeed_saturation_fraction"] == 0.0
    assert r.airspeed.shape == (s.steps, s.n_agents)


def test_a_narrow_band_saturates_and_says_so() -> None:
    """A band narrower than vbar +- |w| clips the airspeed: the metrics count it."""
    s = fig1(**{"formation.law": "phase-lock", "wind.velocity": [0.3, 0.0],
                "vehicle.airspeed_range": [0.9, 1.1], "sim.t_max": 400.0})  # fmt: skip
    m = ctrsim.simulate(s).metrics()
    assert m["airspeed_min"] == pytest.approx(0.9) and m["airspeed_max"] == pytest.approx(1.1)
    assert m["airspeed_saturation_fraction"] > 0.1


@pytest.mark.parametrize(
    ("band", "message"),
    [
        ([0.5, 0.9], r"vehicle.airspeed_range = \[0.5, 0.9\] must hold 0 < v_min <= agents.speed"),
        ([0.0, 1.2], "must hold 0 < v_min"),
        ([1.2], "must be \\[v_min, v_max\\]"),
    ],
)
def test_the_band_is_validated(band, message) -> None:
    with pytest.raises(ctrsim.ScenarioError, match=message):
        fig1(**{"vehicle.airspeed_range": band})


def test_a_band_the_wind_leaves_warns() -> None:
    with pytest.warns(ctrsim.ScenarioWarning, match="airspeed_range"):
        fig1(**{"vehicle.airspeed_range": [0.9, 1.1], "wind.velocity": [0.3, 0.0]})


def test_the_bridge_setpoint_about_a_moving_target_adds_its_velocity() -> None:
    """The velocities the MAVLink bridge sends (Simulation.law_velocities): a phase-2
    agent flies vbar u_d relative to a moving target, so vbar u_d + v_T over the ground;
    a phase-1 agent vbar u_d."""
    s = ctrsim.load_scenario("convoy")
    sim = Simulation(s)
    sim.run(until=150.0)
    state = sim.state
    velocity = sim.law_velocities()
    command = sim._run.state.team.command
    assert set(state.phases) == {1, 2} or set(state.phases) == {2}
    v_t = moving.states(s, np.array([state.step]))[0, 2:]
    assert np.linalg.norm(v_t) == pytest.approx(0.3)
    for i, phase in enumerate(state.phases):
        want = command[i] + (v_t if phase == 2 else 0.0)
        np.testing.assert_array_equal(velocity[i], want)
    np.testing.assert_array_equal(state.target_velocity, v_t)


def test_with_a_band_time_phases_are_angles() -> None:
    """An airspeed band holds vbar relative to the frame, so the circle is flown at a
    uniform speed and its time phases are its angles: time spacing with a band flies as
    angle spacing with it, and forms in wind."""
    base = {"formation.law": "phase-lock", "wind.velocity": [0.3, 0.0],
            "vehicle.airspeed_range": [0.65, 1.35], "sim.t_max": 500.0}  # fmt: skip
    angle = ctrsim.simulate(fig1(**base))
    time = ctrsim.simulate(fig1(**base, **{"formation.spacing": "time"}))
    np.testing.assert_allclose(time.positions, angle.positions, atol=1e-6)
    assert time.metrics()["formation_reached"]


def test_the_env_observes_the_moving_target_in_the_agents_frame() -> None:
    """PettingZoo observations: the target's offset and its velocity, both in the
    agent's own frame (x along its heading), where the target is at that step."""
    pytest.importorskip("pettingzoo", reason='the rl extra: pip install "ctrsim[rl]"')
    from ctrsim.env import parallel_env

    env = parallel_env("convoy")
    observations, _ = env.reset(seed=0)
    for _ in range(30):
        observations, *_ = env.step({})
    state = env.sim.state
    for i, agent in enumerate(env.agents):
        psi = state.headings[i]
        c, s = math.cos(psi), math.sin(psi)
        frame = np.array([[c, s], [-s, c]])
        np.testing.assert_allclose(observations[agent]["target_velocity"],
                                   frame @ state.target_velocity, atol=1e-12)  # fmt: skip
        np.testing.assert_allclose(
            observations[agent]["target"],
            frame @ (state.target - state.positions[i, :2]),
            atol=1e-9,
        )
    assert np.linalg.norm(state.target_velocity) == pytest.approx(0.3)
