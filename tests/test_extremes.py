"""Extreme numbers, deep nesting and a detection radius beyond everything: refused with
the reason, or run to the end, never an OverflowError or RecursionError."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import ctrsim
from ctrsim.cli.main import main
from ctrsim.scenario import with_overrides
from ctrsim.scenario.load import scenario_from_dict

REFUSED = {
    "sim.dt": (5e-324, "sim.t_max / sim.dt = inf steps exceeds the limit"),
    "sim.t_max": (1e308, "sim.t_max / sim.dt = inf steps exceeds the limit"),
    "world.resolution": (5e-324, "must be a multiple of world.resolution"),
    "world.size": ([1e308, 1e308], "world: inf cells exceeds the limit"),
    "formation.radius": (1e308, r"D = 2 l \+ L_g is not finite"),
    "agents.rho": (1e300, "cells; at most 100 cells"),
}
RUN = {
    "agents.speed": 5e-324,
    "sim.hold_time": 1e308,
    "agents.detection_radius": 1e300,
    "sim.deadlock_window": 1e308,
    "formation.eps_g": 1e308,
}


def short() -> ctrsim.Scenario:
    return with_overrides(ctrsim.load_scenario("paper-fig1"), {"sim.t_max": 20.0})


@pytest.mark.parametrize("key", REFUSED)
def test_extreme_values_are_refused_with_the_reason(key: str) -> None:
    """Overflowing derived values are problems naming the key, not OverflowErrors."""
    value, message = REFUSED[key]
    with pytest.raises(ctrsim.ScenarioError, match=message):
        with_overrides(short(), {key: value})


@pytest.mark.parametrize("key", RUN)
def test_extreme_values_that_validate_run_to_the_end(key: str) -> None:
    """A tiny speed (a hold of inf s), a hold or deadlock window of 1e308 s, an r_d of
    1e300 m: the run completes and its metrics are computed."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ctrsim.ScenarioWarning)
        s = with_overrides(short(), {key: RUN[key]})
    r = ctrsim.simulate(s)
    assert r.completed
    m = r.metrics()
    assert m["steps_inside_obstacle"] == 0


def test_a_huge_detection_radius_senses_what_the_whole_area_shows() -> None:
    """r_d = 1e19 m (its cell arithmetic overflowed: 750 steps inside obstacles on
    paper-fig1): the same run as r_d = the area's diagonal, and no step inside."""
    s = ctrsim.load_scenario("paper-fig1")
    (L, W) = s.world.size
    huge = ctrsim.simulate(with_overrides(s, {"agents.detection_radius": 1e19}))
    whole = ctrsim.simulate(with_overrides(s, {"agents.detection_radius": 4.0 * (L + W)}))
    assert huge.metrics()["steps_inside_obstacle"] == 0
    assert huge.positions.tobytes() == whole.positions.tobytes()


@pytest.mark.parametrize("depth", [2000, 30000])
def test_deeply_nested_toml_is_an_invalid_scenario(depth: int, tmp_path, capsys) -> None:
    """Arrays nested thousands deep: exit 2 and a problem, not a RecursionError."""
    path = tmp_path / "deep.toml"
    path.write_text('name = "x"\na = ' + "[" * depth + "]" * depth + "\n")
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "nested too deeply" in err or "not valid TOML" in err
    assert "Traceback" not in err


def test_a_large_detection_radius_in_3d_senses_agents_in_space_as_the_reference() -> None:
    """The cap on r_d is for the maps' obstacle window (in the plane): agents are sensed
    with r_d itself, in space, so both engines agree when altitudes are far apart."""
    text = ctrsim.load_scenario("paper-fig3").to_toml()
    s = with_overrides(ctrsim.loads_scenario(text), {"agents.detection_radius": 2000.0,
                                                     "agents.altitudes": [0.0, 900.0, 1800.0],
                                                     "sim.t_max": 30.0})  # fmt: skip
    fast, slow = ctrsim.simulate(s), ctrsim.simulate(s, engine="reference")
    assert fast.positions.tobytes() == slow.positions.tobytes()
    assert fast.events == slow.events


@pytest.mark.parametrize("seed", range(40))
def test_generated_starts_keep_the_formations_least_distance(seed: int) -> None:
    """A min_start_spacing below l_a - eps_a: the generator spaces by the larger, so what
    it returns still validates."""
    import numpy as np

    from ctrsim.generate import random_scenario

    s = random_scenario(np.random.default_rng(seed), min_start_spacing=1.0, n_agents=3,
                        radius=20.0, eps_a=1.0, obstacle_density=0.0, start_border=3.0)  # fmt: skip
    s.validate(warn=False)


@pytest.mark.parametrize("replan", ["on-change", "on-conflict"])
@pytest.mark.parametrize(
    ("key", "edge", "refused"),
    [("agents.detection_radius", 0.1 + 1e-9, 1e-6), ("agents.eps_w", 3.0 - 1e-9, 7.0)],
)
def test_the_safety_bounds_refuse_what_flew_through_obstacles(key, edge, refused, replan):
    """Item 2: r_d = 1e-6 (4,068 steps inside on paper-fig1) and eps_w = 7 (131) are
    refused; just inside the bounds (r_d above speed * dt, eps_w below the margin of
    ceil(rho / delta_r) cells) the run keeps every agent out of every obstacle."""
    s = with_overrides(ctrsim.load_scenario("paper-fig1"), {"sim.replan": replan})
    with pytest.raises(ctrsim.ScenarioError, match=key.split(".")[1]):
        with_overrides(s, {key: refused})
    m = ctrsim.simulate(with_overrides(s, {key: edge})).metrics()
    assert m["steps_inside_obstacle"] == 0
    assert m["min_obstacle_clearance"] > 0


def test_an_altitude_of_1e300_runs_and_measures_without_overflow() -> None:
    """Found by the fuzz test: the inter-agent distance squared its differences, and an
    agent at z = 1e300 m overflowed (a RuntimeWarning); it is a distance of 1e300."""
    s = with_overrides(ctrsim.load_scenario("paper-fig3"),
                       {"agents.altitudes": [1e300, 60.0, 90.0], "sim.t_max": 20.0})  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = ctrsim.simulate(s).metrics()
    low = ctrsim.simulate(with_overrides(s, {"agents.altitudes": [1e6, 60.0, 90.0]})).metrics()
    assert m["min_interagent_distance"] == low["min_interagent_distance"] < 1e3


def test_a_run_that_meets_a_non_finite_position_ends_readable(tmp_path, monkeypatch) -> None:
    """A fault planted in the plant's input (the gust of step 137 made inf: no scenario
    that validates reaches one) turns agent 0's position non-finite at step 138: the run
    ends there with an error event naming the agent and the time, keeps only finite rows
    (steps 0 .. 137), and its folder reads back."""
    from ctrsim.engine.run import Run

    real = Run.blow

    def faulty(run, end: int) -> None:
        real(run, end)
        if end > 137:
            run.state.craft.gusts[137 % len(run.state.craft.gusts), 0, 0] = np.inf

    monkeypatch.setattr(Run, "blow", faulty)
    s = with_overrides(ctrsim.load_scenario("fixed-wing-fig1"),
                       {"wind.gust": 0.05, "sim.t_max": 30.0})  # fmt: skip
    result = ctrsim.simulate(s)
    (error,) = result.events_of("error")
    assert "agent 0's position is not finite at t = 13.8 s (step 138)" in error.detail["message"]
    assert not result.completed and len(result.t) == 138
    assert np.isfinite(result.positions).all()
    back = ctrsim.Result.load(result.save(tmp_path / "run"))
    assert np.array_equal(back.positions, result.positions) and not back.completed


@pytest.mark.parametrize("bank", [1e-310, 5e-324])
def test_a_denormal_bank_is_refused_naming_it(bank: float) -> None:
    """Issue 31, item 3: vehicle.max_bank denormal raised ZeroDivisionError in validation."""
    said = r"vehicle.max_bank = .* degrees is too small to turn: R_min = vbar\^2 / \(g tan"
    with pytest.raises(ctrsim.ScenarioError, match=said):
        with_overrides(short(), {"vehicle.model": "fixed-wing", "vehicle.max_bank": bank})


@pytest.mark.parametrize(("table", "message"), [
    ({"corner_geo": [10**400, 8.5], "size": [10.0, 10.0]}, "needs size = \\[east, north\\]"),
    ({"corner_geo": [47.4, 8.5], "size": [10**400, 10.0]}, "needs size = \\[east, north\\]"),
])  # fmt: skip
def test_an_integer_beyond_a_float_is_refused_in_geographic_obstacles(table, message) -> None:
    """Issue 31, item 3: a corner_geo with a huge integer raised OverflowError."""
    pytest.importorskip("shapely")
    pytest.importorskip("pymap3d")
    data = short().to_dict()
    data["world"]["geo_origin"] = [47.4, 8.5, 400.0]
    data["obstacles"] = [table]
    with pytest.raises(ctrsim.ScenarioError, match=message):
        scenario_from_dict(data)


def test_recording_fewer_steps_than_one_record_still_draws(tmp_path) -> None:
    """Issue 31, item 4: sim.record_every above the run's steps made the figure ask for
    4e12 floats; the run keeps its first and last step and draws them."""
    out = tmp_path / "run"
    assert main(["run", "paper-fig1", "--out", str(out), "--set", "sim.t_max=50",
                 "--set", "sim.record_every=100000"]) == 0  # fmt: skip
    result = ctrsim.Result.load(out)
    assert result.t[0] == 0.0 and result.t[-1] == pytest.approx(50.0)
    assert (out / "trajectory.png").stat().st_size > 10_000


@pytest.mark.parametrize(("overrides", "said"), [
    ({"vehicle.model": "fixed-wing", "vehicle.min_turn_radius": 3.0, "vehicle.heading_gain": 1e-6},
     r"the heading loop settles over .* = 1e\+06 m at the fastest ground speed v, beyond"),
    ({"vehicle.model": "fixed-wing", "vehicle.min_turn_radius": 3.0,
      "vehicle.turn_time_constant": 1e6}, "the heading loop settles over"),
    ({"sensing.miss_probability": 0.999999}, r"sensing.miss_probability = 0.999999 must be at "
     r"most 0.9441: a cell missed in all 120 steps"),
    ({"sensing.own_position_noise": 50.0}, "sensing.own_position_noise = 50 must be at most "
     "agents.rho = 3 m"),
    ({"sensing.position_noise": 50.0}, "sensing.position_noise = 50 must be at most l_a - "
     "eps_a = 4.66 m"),
])  # fmt: skip
def test_what_the_scheme_cannot_survive_is_refused(overrides, said) -> None:
    """Issue 31, item 1: each of these validated and flew hundreds of steps inside an
    obstacle (or pairs 0.02 m apart); the bounds are derived in the messages."""
    with pytest.raises(ctrsim.ScenarioError, match=said):
        with_overrides(short(), overrides)


@pytest.mark.parametrize("overrides", [
    {"vehicle.model": "fixed-wing", "vehicle.min_turn_radius": 5.0},
    {"sensing.miss_probability": 0.3}, {"sensing.own_position_noise": 1.0},
    {"sensing.position_noise": 1.0},
])  # fmt: skip
def test_what_the_robustness_study_flies_stays_valid(overrides) -> None:
    with_overrides(short(), overrides)
