"""The vehicle models and the wind (SPEC R16-R18b): the fixed-wing's invariants, the wind
correction, validation, the circle warning, headings, gusts and both engines."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import ctrsim
from ctrsim.angles import wrap_kernel
from ctrsim.scenario import with_overrides
from ctrsim.scenario.vehicle_checks import circle_turn_rate
from ctrsim.vehicles import fixed_wing
from ctrsim.vehicles.kernels import arc_kernel, fixed_wing_kernel, heading_kernel, point_kernel

FIXED = {"vehicle.model": "fixed-wing", "vehicle.min_turn_radius": 3.0}


def fig1(**changes) -> ctrsim.Scenario:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ctrsim.ScenarioWarning)
        return with_overrides(ctrsim.load_scenario("paper-fig1"), changes)


@pytest.fixture(scope="module")
def windy() -> ctrsim.Result:
    """paper-fig1 flown by fixed-wings with R_min = 3 m, a 0.5 s turn lag, in wind."""
    return ctrsim.simulate(fig1(**FIXED, **{"vehicle.turn_time_constant": 0.5,
                                            "wind.velocity": [0.2, -0.1]}))  # fmt: skip


# ------------------------------------------------------------------ the invariants


def test_the_turn_rate_never_exceeds_omega_max(windy) -> None:
    s = windy.scenario
    assert windy.turn_rate.shape == (s.steps, 3)
    assert np.abs(windy.turn_rate).max() <= s.max_turn_rate * (1 + 1e-12)
    m = windy.metrics()
    assert m["max_turn_rate"] <= s.max_turn_rate * (1 + 1e-9)
    assert 0 < m["turn_saturation_fraction"] < 1


def test_the_airspeed_is_vbar_exactly(windy) -> None:
    """Each step's displacement less the wind's is the chord of an arc of length vbar dt
    flown at the step's turn rate (to 1e-12)."""
    s, dt = windy.scenario, windy.scenario.sim.dt
    air = np.diff(windy.positions, axis=0) - dt * np.asarray(s.wind.velocity)
    chord = np.hypot(air[..., 0], air[..., 1])
    turn = windy.turn_rate * dt
    with np.errstate(divide="ignore", invalid="ignore"):
        arc = 2 * s.agents.speed / np.abs(windy.turn_rate) * np.abs(np.sin(turn / 2))
    expected = np.where(np.abs(turn) < 1e-9, s.agents.speed * dt, arc)
    assert np.allclose(chord, expected, rtol=0, atol=1e-12)


def test_the_arc_is_integrated_exactly() -> None:
    """arc_kernel against 100,000 tiny Euler steps of p' = v (cos psi, sin psi), psi' = w."""
    psi, omega, v, dt = 0.7, 0.3, 1.0, 0.5
    dx, dy, after = arc_kernel(psi, omega, v, dt)
    steps = 100_000
    h = dt / steps
    angles = psi + omega * h * (np.arange(steps) + 0.5)  # the midpoint rule
    assert dx == pytest.approx(v * h * np.cos(angles).sum(), abs=1e-10)
    assert dy == pytest.approx(v * h * np.sin(angles).sum(), abs=1e-10)
    assert after == pytest.approx(psi + omega * dt)
    assert arc_kernel(psi, 1e-12, v, dt)[:2] == pytest.approx((v * dt * math.cos(psi),
                                                               v * dt * math.sin(psi)))  # fmt: skip


@pytest.mark.parametrize("seed", range(5))
def test_the_wind_correction_keeps_the_ground_track_on_u_d(seed: int) -> None:
    """The point model's ground velocity is along u_d, whatever the wind below vbar; a
    fixed-wing's too once its heading has converged on a straight command."""
    rng = np.random.default_rng(seed)
    angle, w = rng.uniform(-math.pi, math.pi), rng.uniform(-0.6, 0.6, 2)
    u = np.array([math.cos(angle), math.sin(angle)])
    dx, dy, _ = point_kernel(u[0], u[1], w[0], w[1], w[0], w[1], 0.1)
    assert abs(dx * u[1] - dy * u[0]) < 1e-15 and dx * u[0] + dy * u[1] > 0
    psi, omega = angle + 2.0, 0.0
    for _ in range(2000):
        dx, dy, _, omega, psi = fixed_wing_kernel(u[0], u[1], psi, omega, w[0], w[1], w[0],
                                                  w[1], 0.4, 0.5, 0.0, 0.1, np.nan,
                                                  0.0)  # fmt: skip
    assert abs(dx * u[1] - dy * u[0]) < 1e-12 and dx * u[0] + dy * u[1] > 0
    assert abs(wrap_kernel(psi - heading_kernel(u[0], u[1], 1.0, w[0], w[1]))) < 1e-9


def test_the_point_model_in_still_air_is_the_papers(windy) -> None:
    """With no wind the point model's step is p + dt v exactly (the engine digests hold it
    bit for bit); its heading is the command's direction."""
    r = ctrsim.simulate(fig1(**{"sim.t_max": 50.0}))
    v = np.diff(r.positions, axis=0) / r.scenario.sim.dt
    assert np.allclose(np.hypot(v[..., 0], v[..., 1]), 1.0, atol=1e-9)
    assert np.allclose(np.cos(r.heading[:-1]), v[..., 0], atol=1e-9)
    assert r.turn_rate is None


# ------------------------------------------------------------------ validation, warning


@pytest.mark.parametrize(("changes", "message"), [
    ({"vehicle.model": "fixed-wing"}, "exactly one of min_turn_radius"),
    ({**FIXED, "vehicle.max_bank": 30.0}, "exactly one of min_turn_radius"),
    ({"vehicle.min_turn_radius": 3.0}, r"min_turn_radius = 3 is only meaningful with"),
    ({**FIXED, "vehicle.min_turn_radius": 10.0}, "formation.radius = 10 must exceed the"),
    ({"vehicle.model": "fixed-wing", "vehicle.max_bank": 95.0}, r"max_bank = 95 must lie in"),
    ({**FIXED, "vehicle.heading_gain": 0.0}, "heading_gain = 0 must be > 0"),
    ({**FIXED, "vehicle.turn_time_constant": -1.0}, "turn_time_constant = -1 must be >= 0"),
    ({"wind.velocity": [0.8, 0.6]}, "has a speed of 1 m/s; it must be < agents.speed = 1"),
    ({"wind.gust": -0.1}, r"wind.gust = -0.1 must lie in \[0, agents.speed - \|wind.veloc"),
    ({"wind.gust": 1e308}, r"wind.gust = 1e\+308 must lie in \[0, .* = 1\)"),
    ({"wind.velocity": [0.6, 0.0], "wind.gust": 0.4}, r"gust = 0.4 must lie in \[0, .* = 0.4\)"),
    ({**FIXED, "agents.headings": [0.0, 90.0]}, "agents.headings has 2 values; one per agent"),
    ({**FIXED, "vehicle.min_turn_radius": 6.0, "formation.law": "phase-lock"},
     "leaves a smallest circle of 5.5 m, not above R_min = 6"),
])  # fmt: skip
def test_bad_vehicles_and_winds_are_refused(changes, message: str) -> None:
    with pytest.raises(ctrsim.ScenarioError, match=message):
        with_overrides(ctrsim.load_scenario("paper-fig1"), changes)


def test_a_bank_angle_gives_r_min_and_the_defaults() -> None:
    s = fig1(**{"vehicle.model": "fixed-wing", "vehicle.max_bank": 30.0})
    assert s.min_turn_radius == pytest.approx(1.0 / (9.80665 * math.tan(math.radians(30))))
    assert fixed_wing.heading_gain(s) == pytest.approx(4 * s.max_turn_rate / math.pi)
    assert ctrsim.loads_scenario(s.to_toml()) == s
    assert "[wind]" not in ctrsim.load_scenario("paper-fig1").to_toml()


def test_the_circle_bound_is_the_largest_turn_rate_around_the_circle() -> None:
    """Numerically: along C(p_g, L_g) flown with the R17 heading, the heading's rate
    dpsi/dtheta * ground speed / L_g peaks at (vbar + |w|)^2 / (vbar L_g), downwind."""
    s = fig1(**FIXED, **{"wind.velocity": [0.3, 0.1]})
    vbar, w, radius = 1.0, np.array([0.3, 0.1]), s.formation.radius
    theta = np.linspace(-math.pi, math.pi, 200_001)
    t = np.column_stack([-np.sin(theta), np.cos(theta)])  # counter-clockwise tangent
    cross = w[0] * t[:, 1] - w[1] * t[:, 0]
    psi = np.unwrap(np.arctan2(t[:, 1], t[:, 0]) + np.arcsin(cross / vbar))
    ground = t @ w + np.sqrt(vbar**2 - cross**2)
    rate = np.gradient(psi, theta) * ground / radius
    assert rate.max() == pytest.approx(circle_turn_rate(s), rel=1e-6)


def test_the_circle_warning_fires_exactly_beyond_the_bound() -> None:
    """R_min = 3, L_g = 10: the bound (1 + |w|/vbar)^2 R_min < L_g holds up to |w| =
    sqrt(10/3) - 1 = 0.826 m/s; a little above, a ScenarioWarning."""
    edge = math.sqrt(10 / 3) - 1
    with warnings.catch_warnings():
        warnings.simplefilter("error", ctrsim.ScenarioWarning)
        with_overrides(fig1(**FIXED), {"wind.velocity": [edge - 1e-6, 0.0], "sim.t_max": 1.0})
    with pytest.warns(ctrsim.ScenarioWarning, match="more than omega_max"):
        with_overrides(fig1(**FIXED), {"wind.velocity": [edge + 1e-6, 0.0]})


# ------------------------------------------------------------------ headings, gusts, engines


def test_given_headings_start_the_fixed_wings_and_by_default_the_first_command() -> None:
    given = ctrsim.simulate(fig1(**FIXED, **{"agents.headings": [0.0, 90.0, -45.0],
                                             "sim.t_max": 5.0}))  # fmt: skip
    assert given.heading[0] == pytest.approx(np.radians([0.0, 90.0, -45.0]))
    default = ctrsim.simulate(fig1(**FIXED, **{"sim.t_max": 5.0}))
    first = np.diff(default.positions[:2], axis=0)[0]
    assert np.allclose(np.cos(default.heading[0]), first[:, 0] / np.hypot(*first.T), atol=1e-6)


def test_gusts_come_from_the_seed_alone() -> None:
    base = {"wind.velocity": [0.1, 0.0], "wind.gust": 0.05, "sim.t_max": 100.0}
    a, b = (ctrsim.simulate(fig1(**base, **{"sim.seed": 3})) for _ in range(2))
    c = ctrsim.simulate(fig1(**base, **{"sim.seed": 4}))
    assert a.positions.tobytes() == b.positions.tobytes() != c.positions.tobytes()
    speeds = np.hypot(*np.diff(a.positions, axis=0).T) / 0.1
    assert speeds.std() > 0.01  # the gusts do move the agents


@pytest.mark.parametrize("changes", [
    {**FIXED, "wind.velocity": [0.2, -0.1], "vehicle.turn_time_constant": 0.5},
    {"vehicle.model": "fixed-wing", "vehicle.max_bank": 30.0, "formation.law": "phase-lock",
     "agents.headings": [0.0, 90.0, 180.0]},
    {"wind.velocity": [0.1, 0.2], "wind.gust": 0.05, "sim.seed": 9},
])  # fmt: skip
def test_both_engines_fly_the_vehicles_alike(changes) -> None:
    s = fig1(**changes, **{"sim.t_max": 200.0})
    fast, slow = ctrsim.simulate(s), ctrsim.simulate(s, engine="reference")
    assert fast.positions.tobytes() == slow.positions.tobytes()
    assert fast.heading.tobytes() == slow.heading.tobytes()
    assert fast.events == slow.events
    if s.records_turn_rate:
        assert fast.turn_rate.tobytes() == slow.turn_rate.tobytes()


def test_a_fixed_wing_run_folder_round_trips(windy, tmp_path) -> None:
    windy.save(tmp_path)
    back = ctrsim.Result.load(tmp_path)
    assert back.turn_rate.tobytes() == windy.turn_rate.tobytes()
    assert back.metrics() == windy.metrics()


def test_the_views_draw_headings_wind_and_turn_rates(windy) -> None:
    """A fixed-wing run has the turn-rate series with +-omega_max; the figure draws one
    heading arrow per agent and the wind; the report carries the wind and the headings
    flown; a point-model run has no turn-rate series."""
    from ctrsim.viz.plot import trajectory_figure
    from ctrsim.viz.report import replay_data
    from ctrsim.viz.series import kinds_of, series_figure

    assert kinds_of(windy)[-1] == "turn-rate"
    ax = series_figure(windy, "turn-rate").axes[0]
    limits = sorted(line.get_ydata()[0] for line in ax.lines if len(line.get_ydata()) == 2)
    assert limits == pytest.approx([-1 / 3, 1 / 3])
    figure = trajectory_figure(windy).axes[0]
    assert figure.collections[-1].get_offsets().shape == (3, 2)  # the heading arrows
    assert any("wind 0.22 m/s" in text.get_text() for text in figure.texts)
    data = replay_data(windy)
    assert data["wind"] == [0.2, -0.1]
    assert data["agents"][0]["heading"][0] == pytest.approx(windy.heading[0, 0], abs=1e-3)
    still = ctrsim.simulate(fig1(**{"sim.t_max": 5.0}))
    with pytest.raises(ValueError, match="no turn rates"):
        series_figure(still, "turn-rate")


def test_the_detection_bound_counts_the_wind() -> None:
    """In wind the ground speed reaches vbar + |w|, so r_d must exceed (vbar + |w|) dt."""
    s = ctrsim.load_scenario("paper-fig1")
    with_overrides(s, {"agents.detection_radius": 0.12, "sim.t_max": 1.0})
    with pytest.raises(ctrsim.ScenarioError, match=r"\(agents.speed \+ \|wind.velocity\|\)"):
        with_overrides(s, {"agents.detection_radius": 0.12, "wind.velocity": [0.3, 0.0]})


# ------------------------------------------------------------------ found in review


def test_a_stopped_fixed_wing_run_keeps_the_heading_of_its_last_step() -> None:
    """Stopped at step 800 after its move: heading[800] is the one flown from step 800
    (not the state after it), so the turn rate from the headings stays within omega_max."""
    s = ctrsim.load_scenario("fixed-wing-fig1")
    full = ctrsim.simulate(with_overrides(s, {"sim.t_max": 100.0}))

    def stop(step: int, steps: int) -> None:
        if step == 800:
            raise RuntimeError("stop")

    cut = ctrsim.simulate(s, progress=stop)
    assert cut.heading[-1].tobytes() == full.heading[800].tobytes()
    assert cut.metrics()["max_turn_rate"] <= s.max_turn_rate * (1 + 1e-9)


@pytest.mark.parametrize("where", ["before", "after"])
def test_a_ctrl_c_inside_a_take_neither_loses_nor_repeats_steps(where: str, monkeypatch) -> None:
    """A KeyboardInterrupt as the recorder hands a block to the Tally (before or after
    the Tally took it): the figures at the end are those of a clean run."""
    from ctrsim.engine.recording import Recorder
    from ctrsim.results.metrics import Tally

    s = fig1(**{"sim.record_every": 10, "sim.t_max": 300.0})
    clean = ctrsim.simulate(s)
    positions = clean.positions
    full = ctrsim.simulate(with_overrides(s, {"sim.record_every": 1}))
    add = Tally.add
    calls = []

    def interrupted(self, *args, **kwargs):
        calls.append(1)
        if len(calls) == 1 and where == "before":
            raise KeyboardInterrupt
        add(self, *args, **kwargs)
        if len(calls) == 1:
            raise KeyboardInterrupt

    rec = Recorder(s)
    monkeypatch.setattr(Tally, "add", interrupted)
    nan = np.full((3001, 3), np.nan)
    with pytest.raises(KeyboardInterrupt):
        rec.take(
            {
                "positions": full.positions,
                "phase": full.phase,
                "heading": full.heading,
                "turn_rate": nan,
            },
            0,
            full.rank,
        )
    figures = rec.finish()["streamed"]
    assert figures == clean.streamed
    assert positions.tobytes() == rec.kept["positions"].tobytes()


@pytest.mark.parametrize(("changes", "message"), [
    ({"vehicle.model": "fixed-wing", "vehicle.min_turn_radius": 1e-320}, "omega_max \\* sim.dt"),
    ({"vehicle.model": "fixed-wing", "vehicle.max_bank": 89.99999999}, "omega_max \\* sim.dt"),
    ({"vehicle.model": "fixed-wing", "vehicle.min_turn_radius": 0.03}, "must be at most pi/2"),
    ({"sim.seed": -1}, r"sim.seed = -1 must lie in \[0, 2\^63\)"),
    ({"agents.headings": [0.0, 90.0, 180.0]}, "agents.headings is only meaningful with"),
])  # fmt: skip
def test_what_review_found_is_refused(changes, message: str) -> None:
    with pytest.raises(ctrsim.ScenarioError, match=message):
        with_overrides(ctrsim.load_scenario("paper-fig1"), changes)


def test_headings_are_wrapped_and_the_phase_lock_circle_warns_in_wind() -> None:
    s = fig1(**FIXED, **{"agents.headings": [720.0, -540.0, 190.0]})
    assert s.initial_headings == pytest.approx((0.0, math.pi, math.radians(-170.0)))
    with pytest.warns(ctrsim.ScenarioWarning, match="circle of radius 5.5 m"):
        with_overrides(ctrsim.load_scenario("paper-fig1"), {
            "vehicle.model": "fixed-wing", "vehicle.min_turn_radius": 5.0,
            "formation.law": "phase-lock", "wind.velocity": [0.2, 0.0]})  # fmt: skip


def test_a_fixed_wing_run_stopped_at_once_has_no_turn_rate_series(tmp_path) -> None:
    from ctrsim.viz.series import kinds_of

    def stop(step: int, steps: int) -> None:
        raise RuntimeError("stop")

    r = ctrsim.simulate(fig1(**FIXED), progress=stop)
    assert len(r.t) == 1 and len(r.turn_rate) == 0
    assert "turn-rate" not in kinds_of(r)
    r.save(tmp_path)
    assert "turn-rate" not in kinds_of(ctrsim.Result.load(tmp_path))


def test_each_sweep_run_with_gusts_draws_its_own_seed() -> None:
    from ctrsim.sweep import build_scenario, run_seed, sweep_from_dict

    sweep = sweep_from_dict({"runs_per_point": 3, "seed": 1, "scenario": "paper-fig1",
                             "grid": {"wind.gust": [0.05]}})  # fmt: skip
    seeds = {build_scenario(sweep, sweep.points[0],
                            np.random.default_rng(run_seed(sweep, 0, r))).sim.seed
             for r in range(3)}  # fmt: skip
    assert len(seeds) == 3


def test_no_final_formation_is_drawn_where_none_was_reached() -> None:
    """fixed-wing-fig1 does not form: no "final formation" polygon; paper-fig1 does; the
    axes carry their units."""
    from ctrsim.viz.plot import trajectory_figure

    def labels(result) -> list[str]:
        return trajectory_figure(result).axes[0].get_legend_handles_labels()[1]

    failed = ctrsim.simulate(ctrsim.load_scenario("fixed-wing-fig1"))
    assert "final formation" not in labels(failed)
    formed = ctrsim.simulate(ctrsim.load_scenario("paper-fig1"))
    assert "final formation" in labels(formed)
    assert trajectory_figure(formed).axes[0].get_xlabel() == "x [m]"
