"""Deadlock detection and the Remark-3 heuristic (SPEC R8)."""

from __future__ import annotations

import numpy as np
import pytest

import ctrsim
from ctrsim.engine.deadlock import MAX_GROWTH, detect
from ctrsim.engine.state import new_detector
from ctrsim.scenario import with_overrides


class DeadlockDetector:
    """The step's detector (deadlock.detect on a state.Detector), fed by hand."""

    def __init__(self, n: int, window: int, threshold: float) -> None:
        self.window, self.threshold = window, threshold
        self.detector = new_detector(n, window)

    def update(self, k: int, distance: np.ndarray, active: np.ndarray) -> list[int]:
        d = self.detector
        m = detect(
            k, distance, active, d.best, d.ring, d.since, d.hits, self.window, self.threshold
        )
        return self.detector.hits[:m].tolist()


def test_detector_fires_on_stall_and_not_on_progress() -> None:
    """Agent 0 stalls, agent 1 closes in steadily: only agent 0 is flagged, once a window."""
    det = DeadlockDetector(2, window=10, threshold=1.0)
    hits = []
    for k in range(35):
        d = np.array([50.0 + np.sin(k), 100.0 - 0.5 * k])
        hits += [(k, i) for i in det.update(k, d, np.array([True, True]))]
    assert hits == [(10, 0), (20, 0), (30, 0)]


def test_detector_ignores_inactive_agents() -> None:
    """Agents in phase 2 (inactive) are never flagged."""
    det = DeadlockDetector(1, window=5, threshold=1.0)
    assert not any(det.update(k, np.array([7.0]), np.array([False])) for k in range(20))


def test_detector_needs_improvement_of_the_threshold() -> None:
    """Improving by just under the threshold per window is a deadlock; just over is not."""
    for rate, flagged in ((0.099, True), (0.101, False)):
        det = DeadlockDetector(1, window=10, threshold=1.0)
        hits = [det.update(k, np.array([100.0 - rate * k]), np.array([True])) for k in range(30)]
        assert any(hits) is flagged


@pytest.mark.slow
def test_pocket_memory_none_is_detected() -> None:
    """With memory none the pocket traps agent 0: deadlock events for it alone, every T_dl."""
    r = ctrsim.simulate(ctrsim.load_scenario("pocket"))
    events = r.events_of("deadlock")
    assert events and {e.agent for e in events} == {0}
    gaps = np.diff([e.time for e in events])
    assert np.allclose(gaps, r.scenario.sim.deadlock_window)
    assert r.metrics()["deadlocks"] == len(events)
    assert not r.events_of("deadlock_resolution")


@pytest.mark.slow
def test_resolve_gets_out_of_the_pocket() -> None:
    """deadlock = "resolve": the agent remembers walls and grows; the triangle forms."""
    s = with_overrides(ctrsim.load_scenario("pocket"), {"sim.deadlock": "resolve"})
    r = ctrsim.simulate(s)
    steps = r.events_of("deadlock_resolution", 0)
    assert steps and steps[0].detail == {"growth_cells": 1, "memory": "static"}
    assert all(e.detail["growth_cells"] <= MAX_GROWTH for e in steps)
    m = r.metrics()
    assert m["formation_reached"] and m["steps_inside_obstacle"] == 0 and m["ranks"][0] > 0


def test_off_records_nothing() -> None:
    """deadlock = "off" records no deadlock events and does not change the trajectory."""
    s = with_overrides(ctrsim.load_scenario("pocket"), {"sim.t_max": 150.0})
    off = ctrsim.simulate(with_overrides(s, {"sim.deadlock": "off"}))
    detect = ctrsim.simulate(s)
    assert not off.events_of("deadlock") and detect.events_of("deadlock")
    assert off.positions.tobytes() == detect.positions.tobytes()


def test_window_is_validated() -> None:
    """sim.deadlock_window must be positive and at least 10 steps; the mode one of three."""
    s = ctrsim.load_scenario("pocket")
    with pytest.raises(ctrsim.ScenarioError, match=r"sim\.deadlock_window = 0\.5 must be at least"):
        with_overrides(s, {"sim.deadlock_window": 0.5})
    with pytest.raises(ctrsim.ScenarioError, match="'off', 'detect', 'resolve'"):
        with_overrides(s, {"sim.deadlock": "fix"})


def test_grown_agent_occupies_a_block_of_cells() -> None:
    """R8 resolution: others see a grown agent as a (2g+1)^2 block of cells, clipped to the grid."""
    from ctrsim.engine.run import Run
    from ctrsim.engine.stepper import detected_cells

    st = Run(ctrsim.load_scenario("pocket")).state
    growth, team = st.agents.growth, st.team
    team.cells[:] = [[5, 5], [0, 159], [80, 80]]
    r_d2 = st.params.r_d2

    def sensed(p: np.ndarray) -> np.ndarray:
        return team.detected[
            : detected_cells(
                p, 2, r_d2, growth, team.cells, team.last_cell, team.detected, team.missed
            )
        ]

    p = np.zeros((3, 2))  # agent 2 detects both others
    np.testing.assert_array_equal(sensed(p), [[5, 5], [0, 159]])
    p[1] = (1e3, 0.0)  # now out of range
    np.testing.assert_array_equal(sensed(p), [[5, 5]])
    p[1] = 0.0
    growth[0] = 2
    growth[1] = 1
    block = {tuple(c) for c in sensed(p).tolist()}
    expected = {(5 + di, 5 + dj) for di in range(-2, 3) for dj in range(-2, 3)}
    expected |= {(a, b) for a in (0, 1) for b in (158, 159)}  # the corner block, clipped
    assert block == expected
