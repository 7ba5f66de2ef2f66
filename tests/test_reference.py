"""The compiled engine against the plain-Python reference: the same runs, bit for bit."""

from __future__ import annotations

import json

import numpy as np
import pytest

import ctrsim
from ctrsim.scenario import with_overrides

pytestmark = pytest.mark.slow

# built-in, override: windows that cover every agent's planning, kept short because the
# reference recolours whole maps and runs a Python A* (it is the slow path)
CASES = [
    ("paper-fig1", {"sim.t_max": 120.0}),
    ("paper-fig2", {"sim.t_max": 100.0, "sim.replan": "on-conflict"}),
    ("pocket", {"sim.t_max": 130.0, "sim.deadlock": "resolve"}),
    ("pocket", {"sim.t_max": 110.0, "sim.memory": "static"}),
    ("paper-fig3", {"sim.t_max": 60.0}),
]


def reference_run(name: str, overrides: str) -> ctrsim.Result:
    """The reference engine's run of a case."""
    s = with_overrides(ctrsim.load_scenario(name), json.loads(overrides))
    return ctrsim.simulate(s, engine="reference")


@pytest.mark.parametrize(("name", "overrides"), CASES, ids=[f"{n}-{i}" for i, (n, _) in
                                                             enumerate(CASES)])  # fmt: skip
def test_compiled_equals_reference(name: str, overrides: dict) -> None:
    """Same positions (bit for bit), phases, ranks and events from both engines."""
    s = with_overrides(ctrsim.load_scenario(name), overrides)
    fast = ctrsim.simulate(s)
    slow = reference_run(name, json.dumps(overrides))
    assert fast.completed and slow.completed
    assert fast.positions.tobytes() == slow.positions.tobytes()
    np.testing.assert_array_equal(fast.phase, slow.phase)
    np.testing.assert_array_equal(fast.rank, slow.rank)
    assert fast.events == slow.events
    assert len(fast.events_of("replan")) > 3


def test_unknown_engine_is_an_error() -> None:
    """engine must be compiled or reference."""
    with pytest.raises(ValueError, match="engine = 'fast' must be one of compiled, reference"):
        ctrsim.simulate(ctrsim.load_scenario("pocket"), engine="fast")


@pytest.mark.parametrize("seed", range(4))
def test_compiled_equals_reference_on_generated_worlds(seed: int) -> None:
    """Generated worlds of 4 to 7 agents (R12's ranks beyond three, memories, policies,
    deadlock modes), the first 60 s: the same runs from both engines."""
    from ctrsim.generate import random_scenario

    s = random_scenario(np.random.default_rng(900 + seed), n_agents=4 + seed,
                        obstacle_density=0.15, memory=("none", "static")[seed % 2],
                        replan=("on-change", "on-conflict")[seed // 2], t_max=60.0,
                        deadlock=("detect", "resolve")[seed % 2], start_clearance=2.0)  # fmt: skip
    fast, slow = ctrsim.simulate(s), ctrsim.simulate(s, engine="reference")
    assert fast.positions.tobytes() == slow.positions.tobytes()
    np.testing.assert_array_equal(fast.phase, slow.phase)
    assert fast.events == slow.events


MOVING = [  # SPEC R26-R28 on a small world: a target on a path, time spacing, a band
    ({"target.path": [[40.0, 40.5, 32.0], [90.0, 46.0, 38.0]], "formation.law": "phase-lock",
      "formation.spacing": "time", "wind.velocity": [0.1, 0.05]}),
    ({"target.velocity": [-0.1, 0.05], "vehicle.airspeed_range": [0.7, 1.3],
      "wind.velocity": [0.15, 0.0], "formation.law": "phase-lock"}),
    ({"target.velocity": [-0.1, 0.0], "vehicle.model": "fixed-wing",
      "vehicle.min_turn_radius": 1.5, "formation.law": "phase-lock",
      "formation.spacing": "time"}),
]  # fmt: skip


@pytest.mark.parametrize("overrides", MOVING, ids=["path-time", "band", "fixed-wing-time"])
def test_compiled_equals_reference_about_a_moving_target(overrides: dict) -> None:
    """A moving target (its goal cell, stale plans, the target's frame), time spacing's
    tables and the airspeed band: the reference engine's own plain-Python step gives the
    compiled engine's run bit for bit, airspeeds too."""
    from ctrsim.generate import random_scenario

    base = random_scenario(np.random.default_rng(4), size=(80.0, 80.0), n_agents=3,
                           obstacle_density=0.08, target=(40.5, 40.5), radius=5.0,
                           t_max=150.0, min_start_spacing=8.0)  # fmt: skip
    s = with_overrides(base, overrides)
    fast, slow = ctrsim.simulate(s), ctrsim.simulate(s, engine="reference")
    assert fast.positions.tobytes() == slow.positions.tobytes()
    np.testing.assert_array_equal(fast.phase, slow.phase)
    assert fast.events == slow.events
    if s.has_airspeed_band:
        assert fast.airspeed.tobytes() == slow.airspeed.tobytes()
    assert fast.rank.min() > 0  # every agent reached phase 2, where the frame is the target's
