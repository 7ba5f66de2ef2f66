"""The simulator end to end: built-ins, the paper's claims (SPEC section 7), R7, R15, repeats."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ctrsim
from ctrsim.results.metrics import radius_errors, side_errors
from ctrsim.scenario import with_overrides

pytestmark = pytest.mark.slow

PAPER = ("paper-fig1", "paper-fig2")


@pytest.fixture(scope="module")
def runs() -> dict[str, ctrsim.Result]:
    """Each built-in run once, shared by the tests of this module."""
    out = {name: ctrsim.simulate(ctrsim.load_scenario(name)) for name in PAPER}
    pocket = ctrsim.load_scenario("pocket")
    out["pocket"] = ctrsim.simulate(pocket)
    out["pocket-static"] = ctrsim.simulate(with_overrides(pocket, {"sim.memory": "static"}))
    return out


def _entry_step(result: ctrsim.Result, agent: int) -> int:
    """First recorded step at which agent is in phase 2."""
    return int(np.flatnonzero(result.phase[:, agent] == 2)[0])


def _by_rank(result: ctrsim.Result) -> list[int]:
    return [int(i) for i in np.argsort(result.rank)]


@pytest.mark.parametrize("name", PAPER)
def test_paper_scenarios_reach_formation_safely(runs: dict, name: str) -> None:
    """Both paper-like built-ins reach the triangle with no step inside an obstacle."""
    m = runs[name].metrics()
    assert runs[name].completed
    assert m["formation_reached"] is True
    assert m["steps_inside_obstacle"] == 0
    assert sorted(m["ranks"]) == [1, 2, 3]
    assert m["final_radius_error_max"] < 0.05 * 10.0
    assert m["final_side_error_max"] < 0.05 * math.sqrt(3) * 10.0
    assert m["no_path_events"] == 0
    assert m["deadlocks"] == 0  # SPEC R8's detector raises no false alarm here


@pytest.mark.parametrize("name", PAPER)
def test_every_agent_plans_around_an_obstacle(runs: dict, name: str) -> None:
    """The built-ins are meant to make each agent plan around something: > 2 waypoints."""
    r = runs[name]
    for agent in range(3):
        longest = max(len(e.detail["waypoints"]) for e in r.events_of("replan", agent))
        assert longest > 2


def test_pocket_traps_memory_none_and_static_escapes(runs: dict) -> None:
    """R2: with memory none agent 0 never enters B(p_g, D); with memory static it does."""
    none, static = runs["pocket"].metrics(), runs["pocket-static"].metrics()
    assert none["ranks"][0] == 0
    assert none["formation_reached"] is False
    assert static["ranks"][0] > 0
    assert static["formation_reached"] is True
    assert none["steps_inside_obstacle"] == static["steps_inside_obstacle"] == 0


@pytest.mark.parametrize("name", [*PAPER, "pocket-static"])
def test_leader_lyapunov_non_increasing_outside_band(runs: dict, name: str) -> None:
    """Lemma 1: V_1 = (||p_1 - p_g||^2 - L_g^2)^2 / 4 never increases outside the eps_g band."""
    r = runs[name]
    s = r.scenario
    leader = _by_rank(r)[0]
    k0 = _entry_step(r, leader)
    d = np.linalg.norm(r.positions[k0:, leader] - s.target.position, axis=1)
    V = 0.25 * (d**2 - s.formation.radius**2) ** 2
    outside = np.abs(d[:-1] - s.formation.radius) > s.formation.eps_g
    assert outside.any()
    assert (V[1:][outside] <= V[:-1][outside] * (1 + 1e-12)).all()
    assert abs(d[-1] - s.formation.radius) < 0.01


@pytest.mark.parametrize("name", [*PAPER, "pocket-static"])
def test_followers_keep_distance_after_entry(runs: dict, name: str) -> None:
    """Lemmas 2-3 (i): after entry, d_jk >= l_a - eps_a - vbar*dt to every lower rank j."""
    r = runs[name]
    s = r.scenario
    bound = s.l_a - s.formation.eps_a - s.agents.speed * s.sim.dt
    order = _by_rank(r)
    for k in range(1, 3):
        start = _entry_step(r, order[k])
        for j in range(k):
            gap = r.positions[start:, order[k]] - r.positions[start:, order[j]]
            d = np.linalg.norm(gap, axis=1)
            assert d.min() >= bound


@pytest.mark.parametrize("name", [*PAPER, "pocket-static"])
def test_formation_errors_shrink(runs: dict, name: str) -> None:
    """Lemmas 2-3 (v): radius and side errors at the end are far below those at full entry."""
    r = runs[name]
    s = r.scenario
    k = max(_entry_step(r, i) for i in range(3))
    target = np.asarray(s.target.position)
    rad = radius_errors(r.positions, target, s.formation.radius).max(axis=1)
    side = side_errors(r.positions, target, s.side).max(axis=1)
    assert rad[-1] < 0.1 * max(rad[k], 1.0)
    assert side[-1] < 0.1 * max(side[k], 1.0)
    tail = slice(len(rad) - 500, None)
    assert rad[tail].max() < 0.05 and side[tail].max() < 0.5


@pytest.mark.parametrize("name", [*PAPER, "pocket"])
def test_constant_speed_every_step(runs: dict, name: str) -> None:
    """||p(k+1) - p(k)|| = vbar dt for every agent and step (constant-speed UAVs)."""
    r = runs[name]
    step = np.linalg.norm(np.diff(r.positions, axis=0), axis=-1)
    s = r.scenario
    np.testing.assert_allclose(step, s.agents.speed * s.sim.dt, rtol=1e-12)


def test_ranks_follow_order_of_entry(runs: dict) -> None:
    """R9: phase_switch events come in rank order; phase never returns to 1."""
    r = runs["paper-fig1"]
    switches = r.events_of("phase_switch")
    assert [e.detail["rank"] for e in switches] == [1, 2, 3]
    assert [e.time for e in switches] == sorted(e.time for e in switches)
    for e in switches:
        k = round(e.time / r.scenario.sim.dt)
        assert (r.phase[k:, e.agent] == 2).all() and (r.phase[:k, e.agent] == 1).all()
        d = np.linalg.norm(r.positions[k, e.agent] - r.scenario.target.position)
        assert d <= r.scenario.switch_radius


def test_records_steps_plus_one(runs: dict) -> None:
    """R15: steps + 1 positions, t_k = k dt, the first row the starts."""
    r = runs["paper-fig2"]
    s = r.scenario
    assert r.positions.shape == (s.steps + 1, 3, 2)
    assert r.phase.shape == (s.steps + 1, 3)
    np.testing.assert_array_equal(r.positions[0], np.asarray(s.agents.starts))
    np.testing.assert_allclose(r.t, np.arange(s.steps + 1) * s.sim.dt)


def test_repeat_runs_are_bit_identical(runs: dict) -> None:
    """The same scenario gives the same trajectory and events, bit for bit."""
    again = ctrsim.simulate(ctrsim.load_scenario("paper-fig1"))
    first = runs["paper-fig1"]
    assert again.positions.tobytes() == first.positions.tobytes()
    assert again.events == first.events
    np.testing.assert_array_equal(again.phase, first.phase)


def test_save_load_round_trip(runs: dict, tmp_path) -> None:
    """Result.save then Result.load gives back equal arrays, events, metrics and scenario."""
    r = runs["paper-fig2"]
    r.save(tmp_path / "run")
    back = ctrsim.Result.load(tmp_path / "run")
    assert back.scenario == r.scenario
    for key in ("t", "positions", "phase", "rank"):
        a, b = getattr(r, key), getattr(back, key)
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes()
    assert back.events == r.events
    assert back.metrics() == r.metrics()


def test_on_conflict_replans_less_and_still_forms() -> None:
    """R6 on-conflict keeps a plan while it stays clear: fewer replans, same outcome."""
    s = ctrsim.load_scenario("paper-fig1")
    change = ctrsim.simulate(s).metrics()
    conflict = ctrsim.simulate(with_overrides(s, {"sim.replan": "on-conflict"})).metrics()
    assert conflict["replans"] < change["replans"]
    assert conflict["formation_reached"] and conflict["steps_inside_obstacle"] == 0


BOXED = """
name = "boxed"
[world]
origin = [0.0, 0.0]
size = [100.0, 100.0]
resolution = 1.0
[[obstacles]]
corner = [10.0, 10.0]
size = [20.0, 2.0]
[[obstacles]]
corner = [10.0, 28.0]
size = [20.0, 2.0]
[[obstacles]]
corner = [10.0, 12.0]
size = [2.0, 16.0]
[[obstacles]]
corner = [28.0, 12.0]
size = [2.0, 16.0]
[target]
position = [80.0, 80.0]
[formation]
radius = 5.0
eps_g = 1.0
eps_a = 1.0
[agents]
speed = 1.0
detection_radius = 15.0
rho = 1.0
eps_w = 0.5
starts = [[20.0, 20.0], [60.0, 20.0], [20.0, 60.0]]
[sim]
dt = 0.1
t_max = 30.0
"""


def test_no_path_is_recorded_and_run_finishes() -> None:
    """R7: an agent walled in gets no_path events, flies at the target, and the run ends."""
    s = ctrsim.loads_scenario(BOXED)
    r = ctrsim.simulate(s)
    assert r.completed and len(r.t) == s.steps + 1
    no_path = r.events_of("no_path", 0)
    assert no_path and no_path[0].detail["fallback"] == "direct"
    assert r.metrics()["no_path_events"] == len(r.events_of("no_path"))
    assert not r.events_of("no_path", 1)
    heading = r.positions[1, 0] - r.positions[0, 0]
    to_target = np.asarray(s.target.position) - r.positions[0, 0]
    assert np.dot(heading, to_target) / (np.linalg.norm(heading) * np.linalg.norm(to_target)) > (
        1 - 1e-9
    )


def test_interrupt_keeps_the_steps_so_far() -> None:
    """Ctrl-C (or any failure) mid-run ends the run with an error event and keeps p(0..k)."""
    s = with_overrides(ctrsim.load_scenario("pocket"), {"sim.t_max": 50.0})

    def progress(step: int, steps: int) -> None:
        if step == 200:
            raise KeyboardInterrupt

    r = ctrsim.simulate(s, progress=progress)
    assert not r.completed
    assert len(r.t) == 201 and r.positions.shape == (201, 3, 2)
    assert r.events_of("error")[0].time == pytest.approx(20.0)
    assert r.metrics()["steps"] == 200
