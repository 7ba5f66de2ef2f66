"""The compiled step loop (ctrsim.stepper): its exits to Python and its reuse of plans
give the same runs as the stages called from Python and the reference engine."""

from __future__ import annotations

import numpy as np
import pytest

import ctrsim
from ctrsim import sim, stepper, warmup
from ctrsim.planning import PlanMemo, Planner
from ctrsim.reference import ReferencePlanner
from ctrsim.scenario import with_overrides


@pytest.fixture(autouse=True)
def _loop_kernel() -> None:
    warmup.ensure_compiled(loop=True)


def run(s: ctrsim.Scenario, monkeypatch: pytest.MonkeyPatch, loop: bool) -> ctrsim.Result:
    """s simulated by the compiled engine, with its step loop kernel or without."""
    monkeypatch.setattr(sim, "loop_ready", lambda: loop)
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
    fast = run(s, monkeypatch, loop=True)
    replans = len(fast.events_of("replan")) + len(fast.events_of("no_path"))
    assert memos[-1].reused > replans // 2
    assert len(python_calls) == replans - memos[-1].reused
    assert same(fast, run(s, monkeypatch, loop=False))


def test_a_full_event_log_and_growing_plan_arrays_change_nothing(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A log with room for one step (an EXIT_ROOM at nearly every step with events) and
    plans longer than the memo keeps (the plan arrays grow) give the same run."""
    s = with_overrides(ctrsim.load_scenario("pocket"), {"sim.t_max": 120.0,
                                                        "sim.deadlock": "resolve"})  # fmt: skip
    expected = run(s, monkeypatch, loop=True)
    real_init = sim._Run.__init__

    def small(self: sim._Run, *args: object) -> None:
        real_init(self, *args)
        self.log = np.zeros((stepper.ROWS_PER_AGENT * self.n, 5), np.int64)
        self.log_x = np.zeros(len(self.log))

    monkeypatch.setattr(sim._Run, "__init__", small)
    monkeypatch.setattr(PlanMemo, "KEEP", 2)
    assert same(run(s, monkeypatch, loop=True), expected)


def test_kept_no_path_answers_agree_with_the_reference(monkeypatch: pytest.MonkeyPatch) -> None:
    """With every search failing (R7), the loop kernel reuses kept 'no path' answers and
    still agrees with the stages and with the reference engine."""
    monkeypatch.setattr(Planner, "plan", lambda self, colour, start: None)
    monkeypatch.setattr(ReferencePlanner, "plan", lambda self, colour, start: None)
    s = with_overrides(ctrsim.load_scenario("pocket"), {"sim.t_max": 40.0})
    fast = run(s, monkeypatch, loop=True)
    assert len(fast.events_of("no_path")) > 100 and not fast.events_of("replan")
    assert same(fast, run(s, monkeypatch, loop=False))
    assert same(fast, ctrsim.simulate(s, engine="reference"))


def test_ctrl_c_as_a_loop_call_returns_keeps_its_steps_and_events(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Ctrl-C reaches Python as a compiled call returns: the steps and events that call
    made are kept (here the first phase switch), and phases and ranks agree with the
    events."""
    s = ctrsim.load_scenario("paper-fig1")
    full = run(s, monkeypatch, loop=True)
    switch = round(full.events_of("phase_switch")[0].time / s.sim.dt)  # its step
    real = stepper.run_steps

    def interrupted(k: int, first: int, k_end: int, *args: object) -> int:
        status = real(k, first, k_end, *args)
        if k <= switch < k_end:  # the call that made the first switch
            raise KeyboardInterrupt
        return status

    monkeypatch.setattr(stepper, "run_steps", interrupted)
    r = run(s, monkeypatch, loop=True)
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
