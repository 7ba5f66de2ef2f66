"""ctrsim.Simulation: stepping a run, a caller's commands, and the same Result as simulate()."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ctrsim
from ctrsim.engine.simulation import Simulation
from ctrsim.geometry import BLACK
from ctrsim.scenario import with_overrides


def _same(a: ctrsim.Result, b: ctrsim.Result) -> None:
    """Two Results equal bit for bit, wall time aside."""
    for field in ("t", "positions", "phase", "rank", "heading", "turn_rate"):
        x, y = getattr(a, field), getattr(b, field)
        assert (x is None) == (y is None), field
        if x is not None:
            assert np.array_equal(x, y, equal_nan=True), field
    assert a.events == b.events
    ma, mb = a.metrics(), b.metrics()
    ma.pop("wall_time"), mb.pop("wall_time")
    assert ma == mb


CASES = [(name, {}) for name in ctrsim.builtin_names()] + [
    ("fixed-wing-fig1", {"wind.gust": 0.05, "sim.seed": 3}),
    ("pocket", {"sim.record_every": 7}),
]


@pytest.mark.parametrize(("name", "overrides"), CASES)
def test_stepping_to_the_end_is_simulate(name, overrides) -> None:
    """Every built-in (and gusts, and record_every): step() to the end, no commands, gives
    simulate()'s Result bit for bit."""
    s = with_overrides(ctrsim.load_scenario(name), overrides)
    if s.steps > 3000:
        s = with_overrides(s, {"sim.t_max": 300.0})
    sim = Simulation(s)
    while not sim.done:
        state = sim.step()
    assert state.step == s.steps and state.t == pytest.approx(s.sim.t_max)
    _same(sim.result(), ctrsim.simulate(s))
    with pytest.raises(RuntimeError, match="the run has ended"):
        sim.step()


def test_run_until_and_the_state() -> None:
    """run(until) stops at that time; the state is a snapshot: positions of the time
    reached, phases, ranks, each phase-1 agent's waypoints ahead; a map on request."""
    s = ctrsim.load_scenario("paper-fig1")
    sim = Simulation(s)
    state = sim.run(until=60.0)
    assert state.step == 600 and state.t == pytest.approx(60.0)
    full = ctrsim.simulate(s)
    assert np.array_equal(state.positions, full.positions[600])
    assert state.phases.tolist() == [1, 1, 1] and state.ranks.tolist() == [0, 0, 0]
    assert all(len(w) >= 1 and w.shape[1] == 2 for w in state.plans)
    before = state.positions.copy()
    sim.step()
    assert np.array_equal(state.positions, before), "a snapshot does not move"
    m = sim.agent_map(0)
    assert m.shape == s.world.shape and (m == BLACK).any()
    m[:] = 0
    assert (sim.agent_map(0) == BLACK).any(), "a copy"
    end = sim.run()
    assert end.phases.tolist() == [2, 2, 2] and sorted(end.ranks.tolist()) == [1, 2, 3]
    assert all(len(w) == 0 for w in end.plans)


def test_until_before_now_is_refused() -> None:
    """run(until) to a time already passed is a ValueError naming both times."""
    sim = Simulation(ctrsim.load_scenario("pocket"))
    sim.run(until=20.0)
    with pytest.raises(ValueError, match="until = 10 s lies before the time reached, 20 s"):
        sim.run(until=10.0)


def test_a_commanded_point_agent_flies_the_direction() -> None:
    """paper-fig1's agent 0 told to fly east (as an angle, then as a vector) moves
    vbar dt east each step; the others, far from it, fly as without commands."""
    s = ctrsim.load_scenario("paper-fig1")
    free = ctrsim.simulate(s)
    sim = Simulation(s)
    for k in range(40):
        state = sim.step({0: 0.0} if k < 20 else {0: (1.0, 0.0)})
        step = state.positions[0] - (free.positions[0, 0] + [0.1 * k, 0.0])
        assert np.allclose(step, [0.1, 0.0], atol=1e-12)
        assert np.array_equal(state.positions[1:], free.positions[k + 1, 1:])
    assert state.headings[0] == 0.0
    after = sim.run(until=5.0).positions[0]  # its law takes over again
    assert not np.allclose(after - state.positions[0], [1.0, 0.0])


def test_a_commanded_fixed_wing_keeps_its_turn_limit() -> None:
    """A fixed-wing told to turn back flies at most omega_max, and at it while far from
    the commanded heading; a turn-rate command is flown exactly, clipped to omega_max."""
    s = with_overrides(ctrsim.load_scenario("fixed-wing-fig1"), {"wind.velocity": [0.0, 0.0]})
    sim = Simulation(s)
    sim.step()
    back = sim.state.headings[1] + math.pi - 0.1
    for _ in range(5):
        sim.step({1: back})
    r = sim.result()
    assert np.all(np.abs(r.turn_rate[1:6, 1]) == pytest.approx(s.max_turn_rate, abs=1e-12))
    sim.step(turn_rates={1: 0.5 * s.max_turn_rate, 2: -10.0})
    r = sim.result()
    assert r.turn_rate[6, 1] == pytest.approx(0.5 * s.max_turn_rate, abs=1e-15)
    assert r.turn_rate[6, 2] == pytest.approx(-s.max_turn_rate, abs=1e-15)
    with pytest.raises(ValueError, match="a point vehicle turns at once"):
        Simulation(ctrsim.load_scenario("pocket")).step(turn_rates={0: 0.1})


@pytest.mark.parametrize(
    ("commands", "said"),
    [({3: 0.0}, "agent 3 is not an agent of the run (0 .. 2)"),
     ({-1: 0.0}, "agent -1 is not"), ({"0": 0.0}, "agent '0' is not"),
     ({True: 0.0}, "agent True is not"),
     ({0: math.nan}, "commands[0] = nan: an angle must be finite"),
     ({1: (1.0, 0.0, 0.0)}, "commands[1] = (1.0, 0.0, 0.0): a direction vector has 2 "
                            "components, not shape (3,)"),
     ({2: (2.0, 0.0)}, "commands[2] = (2.0, 0.0): a direction vector must be finite and of "
                       "length 1 (within 1e-06), not 2"),
     ({2: (math.nan, 1.0)}, "must be finite"), ({0: "east"}, "commands[0] = 'east': a "
                                                               "direction is an angle"),
     ({0: None}, "commands[0] = None"), ({0: True}, "commands[0] = True")],
)  # fmt: skip
def test_bad_commands_name_the_agent_and_the_value(commands, said) -> None:
    """A bad command is a ValueError naming the agent and the value; the run stays where
    it was and steps on afterwards."""
    sim = Simulation(ctrsim.load_scenario("pocket"))
    with pytest.raises(ValueError) as info:
        sim.step(commands)
    assert said in str(info.value)
    assert sim.state.step == 0
    assert sim.step().step == 1


def test_seed_sets_the_gusts() -> None:
    """seed replaces sim.seed: the same seed gives the same gusty run, another seed
    another."""
    s = with_overrides(ctrsim.load_scenario("fixed-wing-fig1"), {"wind.gust": 0.1,
                                                                 "sim.t_max": 20.0})  # fmt: skip
    a, b, c = (Simulation(s, seed=k).run() for k in (1, 1, 2))
    assert np.array_equal(a.positions, b.positions)
    assert not np.array_equal(a.positions, c.positions)
    same = ctrsim.simulate(with_overrides(s, {"sim.seed": 1}))
    assert np.array_equal(a.positions, same.positions[-1])


def test_a_failing_step_is_an_error_event_and_ends_the_run(monkeypatch) -> None:
    """An exception inside a step reaches the caller, after it is recorded: the run has
    ended, its Result holds the steps before it and an error event."""
    import ctrsim.engine.run

    sim = Simulation(ctrsim.load_scenario("pocket"))
    sim.run(until=3.0)

    def broken(self, k_end):
        raise FloatingPointError("planted")

    monkeypatch.setattr(ctrsim.engine.run.Run, "advance", broken)
    with pytest.raises(FloatingPointError, match="planted"):
        sim.step()
    assert sim.done
    r = sim.result()
    assert len(r.t) == 31 and r.events[-1].kind == "error"
    assert "planted" in r.events[-1].detail["message"]


def test_the_env_without_the_rl_extra_says_how_to_install_it() -> None:
    """import ctrsim.env without pettingzoo: an ImportError with the install hint."""
    import subprocess
    import sys

    code = "import sys; sys.modules['pettingzoo'] = None; import ctrsim.env"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 1
    assert 'ctrsim.env needs the rl extra: pip install "ctrsim[rl]"' in out.stderr


def test_asking_the_laws_changes_nothing() -> None:
    """law_commands() every step (and again in the same step) leaves the run bit for bit
    as simulate()'s; its directions are unit vectors, the law's own."""
    s = with_overrides(ctrsim.load_scenario("paper-fig1"), {"sim.t_max": 120.0})
    sim = Simulation(s)
    while not sim.done:
        laws = sim.law_commands()
        assert sim.law_commands() == laws
        assert all(abs(math.hypot(*u) - 1.0) < 1e-12 for u in laws.values())
        sim.step()
    _same(sim.result(), ctrsim.simulate(s))
    paused = Simulation(s)
    paused.law_commands()
    paused.run()
    _same(paused.result(), ctrsim.simulate(s))


def test_the_laws_turn_rates_fly_as_the_law() -> None:
    """A fixed-wing commanded its own heading controller's turn rates (law_turn_rates)
    flies as without commands, to rounding."""
    s = with_overrides(ctrsim.load_scenario("fixed-wing-fig1"), {"sim.t_max": 60.0})
    sim = Simulation(s)
    while not sim.done:
        sim.step(turn_rates=sim.law_turn_rates())
    free = ctrsim.simulate(s)
    assert np.abs(sim.result().positions - free.positions).max() < 1e-9
    with pytest.raises(ValueError, match="a point vehicle turns at once"):
        Simulation(ctrsim.load_scenario("pocket")).law_turn_rates()


def test_map_patch_pads_outside_the_area_with_black() -> None:
    """An agent at a corner of the area: the patch's cells beyond the border are black;
    inside it is the agent's map; a bad size is refused."""
    sim = Simulation(ctrsim.load_scenario("paper-fig1"))  # agent 0 starts at (10, 10)
    sim.run(until=1.0)
    patch = sim.map_patch(0, 31)
    cell = np.floor(sim.state.positions[0]).astype(int)
    own = sim.agent_map(0)
    assert (patch[: 15 - cell[0]] == BLACK).all() and (patch[:, : 15 - cell[1]] == BLACK).all()
    assert np.array_equal(
        patch[15 - cell[0] :, 15 - cell[1] :], own[: cell[0] + 16, : cell[1] + 16]
    )
    with pytest.raises(ValueError, match="size = 4 must be an odd integer"):
        sim.map_patch(0, 4)


def test_a_mid_run_result_is_a_snapshot_and_changes_nothing() -> None:
    """result() in the middle of a run (record_every 7, own-position noise, paused after
    the laws or not) leaves the run as simulate() gives it; its events are a copy; the
    finished run's result() may be asked twice."""
    s = with_overrides(ctrsim.load_scenario("paper-fig1"), {
        "sim.record_every": 7, "sim.t_max": 100.0, "sensing.own_position_noise": 0.2})  # fmt: skip
    sim = Simulation(s)
    sim.run(until=1.0)
    early = sim.result()
    count = len(early.events)
    sim.law_commands()
    paused = sim.result()
    assert not np.isnan(paused.estimate[-1]).any(), "a paused step has drawn its estimate"
    sim.run()
    assert len(early.events) == count
    free = ctrsim.simulate(s)
    for r in (sim.result(), sim.result()):
        _same(r, free)
        assert np.array_equal(r.estimate, free.estimate)


def test_a_rejected_command_is_not_flown() -> None:
    """A step refused for one bad command sets none of them: the run goes on as without."""
    s = with_overrides(ctrsim.load_scenario("fixed-wing-fig1"), {"sim.t_max": 30.0})
    sim = Simulation(s)
    with pytest.raises(ValueError):
        sim.step({0: 0.0, 1: math.nan})
    with pytest.raises(ValueError):
        sim.step(turn_rates={2: 0.3, 5: 0.1})
    sim.run()
    _same(sim.result(), ctrsim.simulate(s))


def test_in_3d_the_laws_commands_fly_as_the_laws() -> None:
    """paper-fig3: each step commanded with its laws' own directions (climbing agents
    included) flies as simulate() to rounding; after run() the laws are asked afresh."""
    s = ctrsim.load_scenario("paper-fig3")
    sim = Simulation(s)
    while not sim.done:
        sim.step(sim.law_commands())
    assert np.abs(sim.result().positions - ctrsim.simulate(s).positions).max() < 1e-9
    other = Simulation(s)
    first = other.law_commands()
    other.run(until=50.0)
    assert other.law_commands() != first


def test_until_must_be_a_finite_time() -> None:
    """run(until) with nan, inf or text names until."""
    sim = Simulation(ctrsim.load_scenario("pocket"))
    for bad in (math.nan, math.inf, "3"):
        with pytest.raises(ValueError, match=r"until = .* must be a finite time"):
            sim.run(until=bad)


def test_place_moves_the_agents_for_the_next_step() -> None:
    """place(): the step senses and is recorded at the placed positions, the headings
    replace those held; placing where the vehicle model took them changes nothing."""
    s = ctrsim.load_scenario("paper-fig1")
    sim, twin = ctrsim.Simulation(s), ctrsim.Simulation(s)
    for _ in range(5):
        sim.place(sim.state.positions)  # where they are: the run stays simulate()'s
        sim.step()
        twin.step()
    assert np.array_equal(sim.result().positions, twin.result().positions)
    moved = sim.state.positions + [[30.0, 0.0], [0.0, -20.0], [5.0, 5.0]]
    sim.place(moved, headings=[0.0, np.nan, 7.0])
    assert np.array_equal(sim.state.positions, moved) and sim.steps_done == 5
    assert sim.state.headings[0] == 0.0 and sim.state.headings[2] == pytest.approx(7.0 - 2 * np.pi)
    velocities = sim.law_velocities()
    assert sim.paused and velocities.shape == (3, 2)
    assert np.allclose(np.hypot(*velocities.T), s.agents.speed)
    sim.step()
    assert np.array_equal(sim.result().positions[5], moved)
    assert np.allclose(sim.result().positions[6], moved + velocities * s.sim.dt)


def test_place_refuses_what_it_cannot_record() -> None:
    s = ctrsim.load_scenario("paper-fig1")
    sim = ctrsim.Simulation(s)
    with pytest.raises(
        ValueError, match=r"positions of shape \(3, 3\) must be finite, of shape \(3, 2\)"
    ):
        sim.place(np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"must be finite"):
        sim.place(np.full((3, 2), np.nan))
    sim.law_commands()
    with pytest.raises(ValueError, match=r"laws are computed already"):
        sim.place(sim.state.positions)
    every = ctrsim.Simulation(with_overrides(s, {"sim.record_every": 10}))
    with pytest.raises(ValueError, match=r"sim.record_every = 10 must be 1"):
        every.place(every.state.positions)
