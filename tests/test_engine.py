"""The engine's named state and its slots: the law and vehicle-model names of the
schema, the records built from a scenario, and the controller/plant split of the step."""

from __future__ import annotations

import numpy as np
import pytest

import ctrsim
from ctrsim import registry
from ctrsim.engine import stepper, warmup
from ctrsim.engine.run import Run
from ctrsim.engine.state import Params, RunState, params_of
from ctrsim.scenario import with_overrides


def test_law_and_model_keys_take_the_registry_names() -> None:
    """formation.law and [vehicle] model accept exactly the registry's names, default to
    the paper's, stay out of the TOML at their defaults, and read back."""
    s = ctrsim.load_scenario("paper-fig1")
    assert (s.formation.law, s.vehicle.model) == ("paper", "point")
    assert "law" not in s.to_toml() and "[vehicle]" not in s.to_toml()
    assert with_overrides(s, {"formation.law": "paper", "vehicle.model": "point"}) == s
    with pytest.raises(
        ctrsim.ScenarioError, match=r"vehicle\.model = 'jet' must be one of 'point'"
    ):
        with_overrides(s, {"vehicle.model": "jet"})
    with pytest.raises(ctrsim.ScenarioError, match=r"formation\.law = 'fast' must be one of"):
        with_overrides(s, {"formation.law": "fast"})
    text = s.to_toml().replace("[world]", '[vehicle]\nmodel = "point"\n\n[world]')
    assert ctrsim.loads_scenario(text) == s
    with pytest.raises(ctrsim.ScenarioError, match=r"vehicle\.mass: unknown key"):
        ctrsim.loads_scenario(s.to_toml().replace("[world]", "[vehicle]\nmass = 2.0\n\n[world]"))


def test_params_name_the_scenarios_scalars() -> None:
    """Params holds the scalars by name, the law and model as registry indices."""
    s = with_overrides(ctrsim.load_scenario("pocket"), {"sim.deadlock": "resolve"})
    p = params_of(s)
    assert isinstance(p, Params)
    assert p.law == registry.index("law", "paper") and p.model == registry.index("vehicle", "point")
    assert (p.speed, p.eps_w, p.radius) == (s.agents.speed, s.agents.eps_w, s.formation.radius)
    assert p.switch_radius == s.switch_radius and p.deadlock == 2
    assert p.window == round(s.sim.deadlock_window / s.sim.dt)


@pytest.mark.parametrize("name", ["paper-fig1", "paper-fig3"])
def test_the_state_is_built_in_one_place_with_its_documented_shapes(name: str) -> None:
    """One RunState of named records, shaped as state.py documents them."""
    s = ctrsim.load_scenario(name)
    st = Run(s).state
    n, dim, (nx, ny) = s.n_agents, s.dim, s.world.shape
    assert isinstance(st, RunState)
    assert st.trajectory.positions.shape == (s.steps + 1, n, dim)
    assert st.trajectory.phase.shape == (s.steps + 1, n)
    assert st.maps.colour.shape == (n, nx, ny) and st.maps.status.shape == (n, 4)
    assert st.team.command.shape == (n, dim) and st.team.heading.shape == (n, 2)
    assert st.plans.wps.shape[:1] == (n,) and st.agents.growth.shape == (n,)
    np.testing.assert_array_equal(st.trajectory.positions[0], s.start_positions)


def test_the_plant_moves_each_agent_by_its_command() -> None:
    """Controller and plant meet in team.command: after each step of the point model
    the positions moved by dt times the commands the laws wrote, of norm vbar."""
    s = ctrsim.load_scenario("paper-fig1")
    run = Run(s)
    warmup.ensure_compiled()
    positions, command = run.state.trajectory.positions, run.state.team.command
    for k in range(0, 3000, 300):
        run.advance(k + 1)
        np.testing.assert_array_equal(positions[k + 1], positions[k] + s.sim.dt * command)
        np.testing.assert_allclose(np.hypot(*command.T), s.agents.speed, rtol=1e-12)
    assert run.state.team.phase.max() == 2  # both phases' laws were seen


def test_resuming_a_step_after_a_fresh_plan_changes_nothing(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """EXIT_REPLAN hands one agent's plan to Python and the step resumes at the next
    agent: running one step per call gives the run of whole chunks, bit for bit."""
    s = with_overrides(ctrsim.load_scenario("paper-fig2"), {"sim.t_max": 60.0})
    whole = ctrsim.simulate(s)
    run = Run(s)
    statuses = set()
    real = stepper.run_steps

    def counted(*args: object) -> int:
        status = real(*args)
        statuses.add(status)
        return status

    monkeypatch.setattr(stepper, "run_steps", counted)
    for k in range(s.steps + 1):
        run.advance(k + 1)
    assert stepper.EXIT_REPLAN in statuses
    assert run.state.trajectory.positions.tobytes() == whole.positions.tobytes()
    assert run.events == whole.events
