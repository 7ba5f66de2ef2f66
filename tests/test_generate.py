"""The scenario generator: validity over many seeds, determinism, clear errors, a short run."""

from __future__ import annotations

import dataclasses
import itertools
import math
import re
import warnings
from typing import Any

import numpy as np
import pytest
from scipy import ndimage

import ctrsim
from ctrsim.generate import GeneratorParams, random_scenario
from ctrsim.geometry import cell_of
from ctrsim.planning import astar
from ctrsim.scenario import Sim
from ctrsim.scenario.world import obstacle_grid


def _generate(seed: int, **params: Any) -> ctrsim.Scenario:
    """random_scenario from a fresh Generator, with every warning an error."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return random_scenario(np.random.default_rng(seed), **params)


def _full_knowledge_map(s: ctrsim.Scenario) -> np.ndarray:
    """Non-white cells when every obstacle is known: obstacle cells and their gray margin."""
    m = s.margin_cells
    return ndimage.binary_dilation(obstacle_grid(s) > 0, np.ones((2 * m + 1, 2 * m + 1), bool))


def _cell(s: ctrsim.Scenario, point: tuple[float, ...]) -> tuple[int, int]:
    return cell_of(np.asarray(point), np.asarray(s.world.origin), s.world.resolution, s.world.shape)


def _check(s: ctrsim.Scenario, **params: Any) -> None:
    """Every promise of random_scenario for one generated scenario."""
    p = GeneratorParams(**params)
    assert ctrsim.loads_scenario(s.to_toml()) == s
    assert s.n_agents == p.n_agents
    starts = np.asarray(s.agents.starts)
    target = np.asarray(s.target.position)
    for a, b in itertools.combinations(starts, 2):
        assert math.dist(a, b) >= p.min_start_spacing - 1e-9
    far = s.switch_radius + p.start_clearance
    assert (np.hypot(*(starts - target).T) > far).all()
    D, rho = s.switch_radius, s.agents.rho
    for o in s.obstacles:  # obstacles kept out of B(p_g, D) (SPEC R14)
        xmin, ymin, xmax, ymax = o.inflated(rho)
        gap = math.hypot(max(xmin - target[0], 0, target[0] - xmax),
                         max(ymin - target[1], 0, target[1] - ymax))  # fmt: skip
        assert gap > D
    grid = obstacle_grid(s)
    lo = math.ceil(p.obstacle_size[0] / p.resolution - 1e-9)
    tolerance = (lo * lo // 2 + 1) / grid.size
    assert abs(grid.mean() - p.obstacle_density) <= tolerance
    blocked = _full_knowledge_map(s)
    goal = _cell(s, s.target.position)
    assert not blocked[goal]
    for start in s.agents.starts:
        cell = _cell(s, start)
        assert not blocked[cell]
        assert astar(blocked, cell, goal) is not None


@pytest.mark.parametrize("seed", range(100))
def test_default_parameters_give_valid_scenarios(seed: int) -> None:
    """100 seeds with the defaults: valid, no warning, starts spread out and connected."""
    _check(_generate(seed))


CASES = {
    "dense": {"obstacle_density": 0.4},
    "very dense": {"obstacle_density": 0.6},
    "dense and small": {"obstacle_density": 0.5, "obstacle_size": (3.0, 12.0)},
    "many agents": {"n_agents": 12, "min_start_spacing": 15.0, "obstacle_density": 0.2},
    "border starts": {"start_border": 15.0, "n_agents": 5},
    "given target": {"target": (60.5, 140.5), "obstacle_density": 0.3},
    "fine grid": {"resolution": 0.25, "size": (60.0, 50.0), "origin": (-10.0, 5.0),
                  "radius": 4.0, "eps_g": 0.5, "rho": 0.75, "eps_w": 0.3,
                  "detection_radius": 6.0, "obstacle_size": (1.0, 6.0),
                  "min_start_spacing": 6.0, "start_clearance": 2.0},
    "no obstacles": {"obstacle_density": 0.0, "n_agents": 6},
}  # fmt: skip


@pytest.mark.parametrize(("case", "seed"), list(itertools.product(CASES, range(8))))
def test_other_parameters_give_valid_scenarios(case: str, seed: int) -> None:
    """High density, many agents, border starts, a given target, a fine grid, no obstacles."""
    _check(_generate(seed, **CASES[case]), **CASES[case])


def test_same_state_same_scenario() -> None:
    """Determinism: equal Generator states give equal scenarios and identical files."""
    a = random_scenario(np.random.default_rng(42), obstacle_density=0.3)
    np.random.seed(1)  # global random state must not matter
    b = random_scenario(np.random.default_rng(42), obstacle_density=0.3)
    assert a == b
    assert a.to_toml() == b.to_toml()


def test_different_states_different_scenarios() -> None:
    """Different seeds, and successive draws from one Generator, give different scenarios."""
    texts = {_generate(seed).to_toml() for seed in range(20)}
    assert len(texts) == 20
    rng = np.random.default_rng(3)
    assert random_scenario(rng) != random_scenario(rng)


def test_no_fly_share_and_parameters_reach_the_scenario() -> None:
    """no_fly_fraction sets the share of no-fly zones; the other fields land where named."""
    s = _generate(0, no_fly_fraction=0.5, n_agents=4, speed=2.0, dt=0.05, rho=2.0,
                  memory="static", replan="on-conflict", name="g")  # fmt: skip
    kinds = [o.kind for o in s.obstacles]
    assert kinds.count("no-fly") == round(0.5 * len(kinds))
    assert (s.name, s.agents.speed, s.sim.dt, s.agents.rho) == ("g", 2.0, 0.05, 2.0)
    assert (s.sim.memory, s.sim.replan, s.n_agents) == ("static", "on-conflict", 4)
    assert all(o.kind == "obstacle" for o in _generate(0, no_fly_fraction=0.0).obstacles)
    assert all(o.kind == "no-fly" for o in _generate(0, no_fly_fraction=1.0).obstacles)


def test_other_sim_keys_pass_through() -> None:
    """Every Sim field is a parameter; those without a GeneratorParams field pass through."""
    s = _generate(0, formation_tol=0.1, hold_time=30.0)
    assert (s.sim.formation_tol, s.sim.hold_time) == (0.1, 30.0)
    with pytest.raises(ctrsim.ScenarioError) as info:
        random_scenario(np.random.default_rng(0), bogus=1)
    for f in dataclasses.fields(Sim):
        assert re.search(rf"\b{f.name}\b", str(info.value))
    with pytest.raises(ctrsim.ScenarioError, match=re.escape("item ('dt', 1.0)")):
        GeneratorParams(sim_extra=(("dt", 1.0),))  # dt has a parameter of its own


IMPOSSIBLE = [
    ({"obstacle_density": 0.95}, "generator.obstacle_density = 0.95"),
    ({"n_agents": 50, "size": (60.0, 60.0), "min_start_spacing": 20.0},
     "generator.n_agents = 50 starts at least generator.min_start_spacing = 20.0"),
    ({"obstacle_densty": 0.1}, "generator.obstacle_densty: unknown parameter (did you mean "
     "obstacle_density?"),
    ({"obstacle_density": -0.1}, "generator.obstacle_density = -0.1 must lie in [0, 1)"),
    ({"obstacle_density": 0.8}, "generator.obstacle_density = 0.8"),
    ({"obstacle_density": 0.2, "obstacle_size": (100.0, 100.0), "target": (100.5, 100.5)},
     "generator.obstacle_density = 0.2 not reached"),
    ({"n_agents": 1}, "generator.n_agents = 1 must lie in [2, 255]"),
    ({"size": (200.5, 200.0)}, "generator.size[0] = 200.5 must be a positive multiple"),
    ({"obstacle_size": (2.2, 2.8)}, "generator.obstacle_size = (2.2, 2.8) holds no whole"),
    ({"target": (5.0, 100.0)}, "generator.target = (5.0, 100.0) is 5 from the border"),
    ({"target_border": 3.0}, "generator.target_border = 3.0 must be >= L_g + eps_g + l/2"),
    ({"size": (60.0, 60.0)}, "generator.size = (60.0, 60.0) leaves no target position"),
    ({"min_start_spacing": 0.0}, "generator.min_start_spacing = 0.0 must be > 0"),
    ({"radius": "10"}, "generator.radius = '10' must be a finite number"),
    ({"eps_w": 0.05}, "agents.eps_w = 0.05 must exceed agents.speed * sim.dt"),
]  # fmt: skip


@pytest.mark.parametrize(("params", "message"), IMPOSSIBLE)
def test_impossible_parameters_are_clear_errors(params: dict[str, Any], message: str) -> None:
    """Parameters that cannot give a valid scenario: a ScenarioError naming them and the value."""
    with pytest.raises(ctrsim.ScenarioError, match=re.escape(message)):
        _generate(0, **params)


def test_rng_must_be_a_generator() -> None:
    """A seed in place of a Generator is a TypeError that says what to pass."""
    with pytest.raises(TypeError, match="default_rng"):
        random_scenario(7)  # type: ignore[arg-type]


@pytest.mark.slow
def test_generated_scenario_runs_safely() -> None:
    """A generated scenario simulated briefly: no error event, no step inside an obstacle."""
    s = _generate(11, obstacle_density=0.2, t_max=300.0)
    result = ctrsim.simulate(s)
    assert result.completed
    assert result.metrics()["steps_inside_obstacle"] == 0
    assert len(result.t) == s.steps + 1
