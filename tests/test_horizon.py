"""The committed horizon of hybrid plans (SPEC R25's safety, ctrsim.planning.horizon):
what an agent commits to on constructed maps, its loiter circle, and runs that meet a
passage narrower than a turn whose end they cannot see."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import ctrsim
from ctrsim.geometry import GRAY, WHITE
from ctrsim.planning.horizon import (
    NONE,
    commit_row,
    horizon_due,
    known_rows,
    loiter_rows,
    loiter_turn,
    to_row,
    uncommitted_cells,
)
from ctrsim.planning.hybrid import arc_point
from ctrsim.scenario import with_overrides
from ctrsim.scenario.planning import horizon_known
from ctrsim.viz.report import event_list

KNOWN = 15.0 - 1.05 - (math.sqrt(2.0) + 0.25) * 1.0  # r_d = 15 m, tracking 1.05 m, 1 m cells
KMAX = 1.0 / 2.5  # R_plan = 2.5 m
AHEAD = 0.2
CORRIDOR = Path(__file__).parent / "fixtures" / "fixed-wing-corridor-dead-end.toml"


def _straight(x0: float, x1: float, y: float, step: float = 2.0) -> tuple[np.ndarray, ...]:
    """A plan flying east along y from x0 to x1 in rows of step (m): xy, arcs, cells."""
    xs = np.arange(x0, x1 + 1e-9, step)
    xy = np.column_stack([xs, np.full(len(xs), y)])
    arcs = np.zeros((len(xs), 3))
    arcs[:-1, 2] = step
    return xy, arcs, np.floor(xy).astype(np.int64)


def _corridor() -> np.ndarray:
    """A 100 x 60 map of 1 m cells, white but for gray walls from x = 40 on that leave a
    corridor y in [29, 31) (2 m, narrower than a 5 m turn)."""
    colour = np.full((100, 60), WHITE, np.uint8)
    colour[40:, :29] = GRAY
    colour[40:, 31:] = GRAY
    return colour


def test_the_known_radius_is_r_d_less_the_tracking_bound_and_a_cell() -> None:
    s = ctrsim.load_scenario(CORRIDOR)
    assert horizon_known(s) == pytest.approx(KNOWN)


def test_in_the_open_the_agent_commits_to_a_row_whose_circle_it_knows_free() -> None:
    colour = np.full((100, 60), WHITE, np.uint8)
    xy, arcs, _ = _straight(30.0, 90.0, 30.5)
    row, turn = commit_row(colour, 0.0, 0.0, 1.0, 30.0, 30.5, KNOWN, xy, arcs, len(xy), 0,
                           0.0, AHEAD, KMAX, True)  # fmt: skip
    assert row > 0 and turn in (1, -1)
    # its circle lies within the known disk; the next row's does not
    q = xy[row]
    for s in np.linspace(0.0, 2.0 * math.pi / KMAX, 50):
        x, y, _ = arc_point(q[0], q[1], 0.0, turn * KMAX, s)
        assert math.hypot(x - 30.0, y - 30.5) <= KNOWN + 1e-9
    nxt = xy[row + 1]
    assert loiter_turn(colour, 0.0, 0.0, 1.0, 30.0, 30.5, KNOWN, nxt[0], nxt[1], 0.0, KMAX) == 0


def test_a_plan_known_free_to_its_end_in_the_ball_is_committed_to_its_end() -> None:
    colour = np.full((100, 60), WHITE, np.uint8)
    xy, arcs, _ = _straight(30.0, 36.0, 30.5)
    args = (colour, 0.0, 0.0, 1.0, 30.0, 30.5, KNOWN, xy, arcs, len(xy), 0, 0.0, AHEAD, KMAX)
    assert commit_row(*args, True) == (NONE, 1)
    assert commit_row(*args, False)[0] >= 0  # a loiter's end is not the ball: a row


def test_a_corridor_narrower_than_a_turn_is_committed_to_before_its_entrance() -> None:
    colour = _corridor()
    xy, arcs, cells = _straight(30.0, 90.0, 30.0)
    row, _ = commit_row(colour, 0.0, 0.0, 1.0, 30.0, 30.0, KNOWN, xy, arcs, len(xy), 0, 0.0,
                        AHEAD, KMAX, True)  # fmt: skip
    assert row > 0 and xy[row, 0] + 1.0 / KMAX <= 40.0  # its circle (R ahead) before the walls
    inside = (36.0, 30.0)  # in the corridor's mouth, heading in: nothing to commit to
    k = int(np.searchsorted(xy[:, 0], inside[0]))
    assert commit_row(colour, 0.0, 0.0, 1.0, *inside, KNOWN, xy, arcs, len(xy), k, 0.0, AHEAD,
                      KMAX, True) == (NONE, 0)  # fmt: skip
    # the cells it could not commit to from there: the corridor's, as far as it knows
    marked = uncommitted_cells(colour, np.array([0.0, 0.0, 1.0]), inside, KNOWN, AHEAD, KMAX,
                               xy[k:], arcs[k:], cells[k:])  # fmt: skip
    last = known_rows(colour, 0.0, 0.0, 1.0, *inside, KNOWN, xy[k:], arcs[k:], len(xy) - k, 0,
                      0.0)  # fmt: skip
    assert len(marked) == last and marked[:, 0].max() >= 40
    assert (colour[marked[:, 0], marked[:, 1]] == WHITE).all()


def test_the_loiter_flies_the_plan_to_its_horizon_then_a_closed_circle() -> None:
    xy, arcs, _ = _straight(30.0, 90.0, 30.5)
    points, rows = loiter_rows(xy, arcs, 1, 4, -1, KMAX)
    assert np.array_equal(points[:3], xy[1:4]) and np.array_equal(rows[:3], arcs[1:4])
    assert np.allclose(points[3], xy[4]) and (rows[3:7, 1] == -KMAX).all()
    assert rows[3:7, 2].sum() == pytest.approx(2.0 * math.pi / KMAX)
    assert np.allclose(points[-1], xy[4], atol=1e-9)  # back at Q
    assert to_row(rows, 0, 0.0, len(rows) - 1) == pytest.approx(3 * 2.0 + 2.0 * math.pi / KMAX)


@pytest.mark.parametrize("memory", ["none", "static"])
def test_the_corridor_world_flies_no_step_inside_and_goes_round(memory) -> None:
    """fixed-wing-safety's world 144 (R_min = 2.5 m, still air), whose agent flew 136
    steps inside an obstacle before plans were committed to: it loiters at the
    corridor, keeps out of it from then on and reaches B(p_g, D) round the obstacles."""
    s = with_overrides(ctrsim.load_scenario(CORRIDOR), {"sim.memory": memory})
    result = ctrsim.simulate(s)
    assert result.metrics()["steps_inside_obstacle"] == 0
    assert (result.rank > 0).all()
    loiter = result.events_of("loiter", 0)[0]
    listed = [row for row in event_list(result)["rows"] if row[2] == "loiter"]
    x, y = loiter.detail["at"]
    assert listed[0][3] == f"loiters from ({x:.4g}, {y:.4g}) m: no plan it can commit to further"
    assert 165.0 < x < 172.0 and 140.0 < y < 152.0  # at the corridor's mouth (x > 166)


def test_a_horizon_is_due_within_ahead_of_its_row() -> None:
    """horizon_due: the plan length from the agent to the committed row's start, against
    ahead; the agent's progress along its row by projection."""
    xy, arcs, _ = _straight(30.0, 50.0, 30.5)
    assert horizon_due(33.0, 30.7, xy, arcs, len(xy), 1, 3, 3.1) == (True, 1.0)
    assert horizon_due(33.0, 30.7, xy, arcs, len(xy), 1, 3, 2.9) == (False, 1.0)
    assert horizon_due(33.0, 30.7, xy, arcs, len(xy), 1, 4, 3.1)[0] is False
