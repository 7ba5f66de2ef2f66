"""Bounds of the step-wise API and the env (issue 31, item 10): documented errors naming
the value and the bound, never an AttributeError, an OverflowError or a 9 GiB patch."""

from __future__ import annotations

import numpy as np
import pytest

import ctrsim
from ctrsim import Simulation


@pytest.fixture(scope="module")
def fig1() -> ctrsim.Scenario:
    return ctrsim.load_scenario("paper-fig1")


@pytest.mark.parametrize("given", ["paper-fig1", None, 3])
def test_a_simulation_needs_a_scenario(given) -> None:
    said = r"scenario = .* must be a ctrsim.Scenario \(for a file or a built-in name: Simulation"
    with pytest.raises(TypeError, match=said):
        Simulation(given)


def test_a_map_patch_is_at_most_twice_the_grid(fig1) -> None:
    sim = Simulation(fig1)
    assert sim.map_patch(0, 401).shape == (401, 401)  # paper-fig1: 200 x 200 cells
    with pytest.raises(ValueError, match="size = 403 must be at most 401 cells"):
        sim.map_patch(0, 403)


def test_the_envs_patch_is_bounded_as_the_simulations() -> None:
    pytest.importorskip("pettingzoo")
    from ctrsim.env import parallel_env

    with pytest.raises(ValueError, match="patch = 100001 must be at most 401 cells"):
        parallel_env("paper-fig1", patch=100001)


@pytest.mark.parametrize(("commands", "said"), [
    ({0: 10**400}, r"commands\[0\] = an integer of 401 digits: an angle must be finite"),
    ({0: [10**400, 0]}, r"a unit 2D vector of finite numbers"),
])  # fmt: skip
def test_a_command_beyond_a_float_is_a_value_error(fig1, commands, said) -> None:
    sim = Simulation(fig1)
    with pytest.raises(ValueError, match=said):
        sim.step(commands)
    assert sim.steps_done == 0


def test_a_turn_rate_beyond_a_float_is_a_value_error(fig1) -> None:
    from ctrsim.scenario import with_overrides

    s = with_overrides(fig1, {"vehicle.model": "fixed-wing", "vehicle.min_turn_radius": 3.0})
    with pytest.raises(ValueError, match=r"turn_rates\[1\] = an integer of 401 digits must be "):
        Simulation(s).step(turn_rates={1: -(10**400)})


def test_two_agents_cannot_be_placed_on_one_point(fig1) -> None:
    sim = Simulation(fig1)
    p = np.array([[50.0, 50.0], [60.0, 50.0], [60.0, 50.0]])
    with pytest.raises(ValueError, match=r"agents 1 and 2 both at \[60.0, 50.0\] m"):
        sim.place(p)
    p[2, 1] = 51.0
    sim.place(p)
    assert np.array_equal(sim.step().positions, sim.result().positions[-1])
