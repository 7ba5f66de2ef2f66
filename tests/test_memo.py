"""Plan reuse (planning.PlanMemo): an earlier plan is reused only for an equal map and cell."""

from __future__ import annotations

import numpy as np

import ctrsim
from ctrsim.geometry import BLACK, WHITE
from ctrsim.planning import KEPT, N_COPIES, N_KEYS, PlanMemo, Planner
from ctrsim.scenario import with_overrides


def planner() -> Planner:
    """A planner on a 20 x 20 world of unit cells, goal at cell (18, 18)."""
    return Planner((20, 20), np.array([0.0, 0.0, 1.0, 18.5, 18.5, 2.0]), (18, 18))


def wall(gap: int) -> np.ndarray:
    """A colour grid with a black wall across j = 10, open at i = gap."""
    colour = np.full((20, 20), WHITE, np.uint8)
    colour[:, 10] = BLACK
    colour[gap, 10] = WHITE
    return colour


def test_reused_from_the_third_time_and_equal_to_a_fresh_plan() -> None:
    """A (map, cell) seen twice is stored; the third time its plan is reused, and every
    answer equals what the planner gives afresh."""
    memo = PlanMemo(planner(), (20, 20))
    colour = wall(3)
    fresh = planner().plan(colour, (1, 1))
    assert fresh is not None
    for k in range(4):
        plan = memo.plan(colour, (1, 1), 12345)
        assert plan is not None and np.array_equal(plan.cells, fresh.cells)
        assert np.array_equal(plan.targets, fresh.targets)
        assert memo.reused == max(0, k - 1)


def test_a_different_map_with_the_same_fingerprint_is_planned_afresh() -> None:
    """The fingerprint only finds a candidate: the stored map must equal the current one."""
    memo = PlanMemo(planner(), (20, 20))
    for _ in range(3):
        memo.plan(wall(3), (1, 1), 99)
    other = memo.plan(wall(16), (1, 1), 99)  # same fingerprint, other map
    expected = planner().plan(wall(16), (1, 1))
    assert other is not None and expected is not None
    assert np.array_equal(other.cells, expected.cells)
    assert not np.array_equal(other.cells, memo.plan(wall(3), (1, 1), 7).cells)
    assert memo.plan(wall(3), (2, 1), 99) is not None  # another cell: another key


def test_no_path_is_remembered_as_such() -> None:
    """A map with no way through gives None, fresh or reused."""
    memo = PlanMemo(planner(), (20, 20))
    closed = np.full((20, 20), WHITE, np.uint8)
    closed[:, 10] = BLACK
    assert [memo.plan(closed, (1, 1), 5) for _ in range(4)] == [None] * 4
    assert memo.reused == 2


def test_memory_is_bounded() -> None:
    """The kept maps stay within max_bytes, the keys within max_keys; beyond that the
    memo starts afresh (and still answers right)."""
    colour = wall(3)
    memo = PlanMemo(planner(), (20, 20), max_bytes=3 * PlanMemo.copy_bytes((20, 20)))
    for start in range(6):
        for _ in range(3):
            memo.plan(colour, (start, 1), start)
        assert memo.counts[N_COPIES] == start % 3 + 1  # it restarted at start 3
        assert memo.reused == start + 1
    assert int((memo.tags == KEPT).sum()) == 3
    memo = PlanMemo(planner(), (20, 20), max_keys=4)
    for start in range(10):
        memo.plan(colour, (start, 2), 1000 + start)
        assert 1 <= memo.counts[N_KEYS] == int((memo.tags != 0).sum()) <= 4
    plan = memo.plan(colour, (9, 2), 1009)
    expected = planner().plan(colour, (9, 2))
    assert plan is not None and expected is not None
    assert np.array_equal(plan.cells, expected.cells)


def test_long_plans_are_planned_afresh_not_kept() -> None:
    """A plan with more waypoints than KEEP is not kept, and the answers stay right."""
    memo = PlanMemo(planner(), (20, 20))
    memo.KEEP = 1
    colour = wall(3)
    plans = [memo.plan(colour, (1, 1), 8) for _ in range(4)]
    assert memo.reused == 0 and not (memo.tags == KEPT).any()
    assert all(np.array_equal(p.cells, plans[0].cells) for p in plans)


def test_a_map_changed_in_place_is_not_confused_with_its_stored_copy() -> None:
    """The memo keeps a copy: the caller's array changing afterwards (as an agent's map
    does) is a different map, even under the same fingerprint."""
    memo = PlanMemo(planner(), (20, 20))
    colour = wall(3)
    memo.plan(colour, (1, 1), 42)
    memo.plan(colour, (1, 1), 42)
    colour[3, 10] = BLACK  # close the gap, open another one
    colour[16, 10] = WHITE
    plan = memo.plan(colour, (1, 1), 42)
    expected = planner().plan(wall(16), (1, 1))
    assert plan is not None and expected is not None
    assert np.array_equal(plan.cells, expected.cells)
    assert memo.reused == 0


def test_a_stuck_agent_reuses_plans_and_the_run_equals_the_reference(monkeypatch) -> None:
    """In the pocket (memory none) the trapped agent replans from recurring maps: most
    plans are reused, and the run still equals the reference engine's bit for bit."""
    reused = []
    real = PlanMemo.plan

    def spy(self: PlanMemo, *args: object) -> object:
        out = real(self, *args)
        reused.append(self.reused)
        return out

    monkeypatch.setattr(PlanMemo, "plan", spy)
    s = with_overrides(ctrsim.load_scenario("pocket"), {"sim.t_max": 150.0})
    fast = ctrsim.simulate(s)
    slow = ctrsim.simulate(s, engine="reference")
    assert reused[-1] > len(reused) // 2
    assert fast.positions.tobytes() == slow.positions.tobytes()
    assert fast.events == slow.events
