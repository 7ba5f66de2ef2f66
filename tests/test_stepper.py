"""The compiled step (ctrsim.engine.stepper): its exits to Python and its reuse of plans give
the same runs as the reference engine."""

from __future__ import annotations

import numpy as np
import pytest

import ctrsim
from ctrsim.engine import run as sim
from ctrsim.engine import stepper
from ctrsim.engine.state import ROWS_PER_AGENT, Log, new_plans
from ctrsim.oracle.planner import ReferencePlanner
from ctrsim.planning import PlanMemo, Planner
from ctrsim.scenario import with_overrides


def run(s: ctrsim.Scenario) -> ctrsim.Result:
    """s simulated by the compiled engine."""
    return ctrsim.simulate(s)


def same(a: ctrsim.Result, b: ctrsim.Result) -> bool:
    """Bit-identical trajectories, phases, ranks and events."""
    return (a.positions.tobytes() == b.positions.tobytes() and np.array_equal(a.phase, b.phase)
            and np.array_equal(a.rank, b.rank) and a.events == b.events)  # fmt: skip


def test_plans_are_reused_inside_the_loop_kernel(monkeypatch: pytest.MonkeyPatch) -> None:
    """In the pocket (memory none) most replans reuse a kept plan, and the loop kernel
    makes those reuses itself: Python's PlanMemo.plan sees only the rest."""
    memos: list[PlanMemo] = []
    real_init = PlanMemo.__init__

    def keep(self: PlanMemo, *args: object, **kwargs: object) -> None:
        real_init(self, *args, **kwargs)
        memos.append(self)

    python_calls = []
    real_plan = PlanMemo.plan
    monkeypatch.setattr(PlanMemo, "__init__", keep)
    monkeypatch.setattr(PlanMemo, "plan", lambda self, *a: python_calls.append(1) or
                        real_plan(self, *a))  # fmt: skip
    s = with_overrides(ctrsim.load_scenario("pocket"), {"sim.t_max": 150.0})
    fast = run(s)
    replans = len(fast.events_of("replan")) + len(fast.events_of("no_path"))
    assert memos[-1].reused > replans // 2
    assert len(python_calls) == replans - memos[-1].reused
    assert same(fast, ctrsim.simulate(s, engine="reference"))


def count_exits(monkeypatch: pytest.MonkeyPatch) -> dict[int, int]:
    """Count the statuses run_steps returns from now on."""
    counts: dict[int, int] = {}
    real = stepper.run_steps

    def counted(*args: object) -> int:
        status = real(*args)
        counts[status] = counts.get(status, 0) + 1
        return status

    monkeypatch.setattr(stepper, "run_steps", counted)
    return counts


def test_a_full_event_log_changes_nothing(monkeypatch: pytest.MonkeyPatch) -> None:
    """A log with room for one step's events: the loop returns (EXIT_ROOM) to have it
    emptied hundreds of times, and the run is the same."""
    s = with_overrides(ctrsim.load_scenario("pocket"), {"sim.t_max": 120.0,
                                                        "sim.deadlock": "resolve"})  # fmt: skip
    expected = run(s)
    real_init = sim.Run.__init__

    def small(self: sim.Run, *args: object) -> None:
        real_init(self, *args)
        rows = ROWS_PER_AGENT * s.n_agents
        log = Log(np.zeros((rows, 5), np.int64), np.zeros(rows), np.zeros(3, np.int64))
        self.state = self.state._replace(log=log)

    monkeypatch.setattr(sim.Run, "__init__", small)
    exits = count_exits(monkeypatch)
    assert same(run(s), expected)
    assert exits.get(stepper.EXIT_ROOM, 0) > 100


def test_plans_longer_than_the_memo_keeps_grow_the_plan_arrays(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """With plan arrays and kept plans of two waypoints, longer plans make the run's
    arrays grow; plans that fit are still reused in the loop; the run is the same."""
    s = with_overrides(ctrsim.load_scenario("pocket"), {"sim.t_max": 120.0})
    expected = run(s)
    grown = []
    real_install = sim.Run._install

    def install(self: sim.Run, i: int, plan: object) -> None:
        before = self.state.plans.wps.shape[1]
        real_install(self, i, plan)
        grown.append(self.state.plans.wps.shape[1] > before)

    real_init = sim.Run.__init__

    def two(self: sim.Run, *args: object) -> None:  # room for two waypoints per agent
        real_init(self, *args)
        self.state = self.state._replace(plans=new_plans(s.n_agents, 2))

    monkeypatch.setattr(PlanMemo, "KEEP", 2)
    monkeypatch.setattr(sim.Run, "__init__", two)
    monkeypatch.setattr(sim.Run, "_install", install)
    assert same(run(s), expected)
    assert any(grown)


def test_kept_no_path_answers_agree_with_the_reference(monkeypatch: pytest.MonkeyPatch) -> None:
    """With every search from a third of the cells failing (R7), the compiled step reuses
    kept 'no path' answers (an agent keeping its previous plan) and agrees with the
    reference engine."""
    memos: list[PlanMemo] = []
    real_init, real_plan, real_ref = PlanMemo.__init__, Planner.plan, ReferencePlanner.plan

    def keep(self: PlanMemo, *args: object, **kwargs: object) -> None:
        real_init(self, *args, **kwargs)
        memos.append(self)

    def fails(real):  # the planner, failing from cells (i, j) with i + j divisible by 3
        return lambda self, colour, start, *goal: None if sum(start) % 3 == 0 else real(
            self, colour, start, *goal)  # fmt: skip

    in_python = []  # the 'no path' answers given by PlanMemo.plan, from Python
    real_memo = PlanMemo.plan

    def memo_plan(self: PlanMemo, *args: object) -> object:
        plan = real_memo(self, *args)
        in_python.append(plan is None)
        return plan

    monkeypatch.setattr(PlanMemo, "__init__", keep)
    monkeypatch.setattr(PlanMemo, "plan", memo_plan)
    monkeypatch.setattr(Planner, "plan", fails(real_plan))
    monkeypatch.setattr(ReferencePlanner, "plan", fails(real_ref))
    s = with_overrides(ctrsim.load_scenario("pocket"), {"sim.t_max": 150.0})
    fast = run(s)
    no_path = fast.events_of("no_path")
    assert len(no_path) > 100 and memos[-1].reused > 100
    assert len(no_path) - sum(in_python) > 100  # kept answers reused in the loop kernel
    assert any(e.detail["fallback"] == "previous-plan" for e in no_path)
    assert same(fast, ctrsim.simulate(s, engine="reference"))


def test_ctrl_c_as_a_loop_call_returns_keeps_its_steps_and_events(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Ctrl-C reaches Python as a compiled call returns: the steps and events that call
    made are kept (here the first phase switch), and phases and ranks agree with the
    events."""
    s = ctrsim.load_scenario("paper-fig1")
    full = run(s)
    switch = round(full.events_of("phase_switch")[0].time / s.sim.dt)  # its step
    real = stepper.run_steps

    def interrupted(state: object, k: int, first: int, k_end: int, hearing: object) -> int:
        status = real(state, k, first, k_end, hearing)
        if k <= switch < k_end:  # the call that made the first switch
            raise KeyboardInterrupt
        return status

    monkeypatch.setattr(stepper, "run_steps", interrupted)
    r = run(s)
    error = r.events_of("error")[0]
    assert error.detail["interrupted"]
    last = len(r.t) - 1
    assert last >= switch and r.t[-1] == error.time
    assert r.positions.tobytes() == full.positions[: last + 1].tobytes()
    assert np.array_equal(r.phase, full.phase[: last + 1])
    kept = r.events[:-1]  # the full run's events, up to some made in the step in progress
    assert kept == full.events[: len(kept)]
    assert all(e.time >= error.time for e in full.events[len(kept) :])
    ranked = {e.agent: e.detail["rank"] for e in r.events_of("phase_switch")}
    assert ranked and all(r.rank[i] == ranked.get(i, 0) for i in range(s.n_agents))
