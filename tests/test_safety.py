"""The safety invariants over random valid worlds: every generated world of
the grid in tests/safety_worlds.py, once each, keeps every agent out of every obstacle
and the agents more than 0.5 m apart, with no error. The 10,000-world version is that
module run as a script."""

from __future__ import annotations

import pytest

from ctrsim.sweep import read_rows, run_sweep
from safety_worlds import broken, least_formation_distance, safety_sweep, summary


@pytest.fixture(scope="module")
def rows(tmp_path_factory) -> list[dict]:
    out = tmp_path_factory.mktemp("safety")
    sweep = safety_sweep(worlds=1)
    assert sweep.runs_per_point == 1 and len(sweep.points) == 36
    run_sweep(sweep, out, workers=1, progress=None)
    return read_rows(out)[1]


def test_random_worlds_keep_the_safety_invariants(rows) -> None:
    """No step inside an obstacle, no error, no two agents within 0.5 m."""
    assert len(rows) == 36
    assert [(r["run_id"], broken(r)) for r in rows if broken(r)] == []


def test_the_figures_count_what_the_rows_say(rows) -> None:
    """The summary's line for each team size counts its runs; a broken row is named."""
    lines = summary(rows)
    assert [line.split()[:2] for line in lines[1:]] == [["3", "12"], ["4", "12"], ["6", "12"]]
    bad = dict(rows[0], steps_inside_obstacle=4)
    assert broken(bad) == ["4 steps inside an obstacle"]
    assert broken(dict(rows[0], status="error", error="boom")) == ["status error: boom"]


def test_lemma_2s_bound_for_three_agents_is_the_papers() -> None:
    """l = sqrt(3) L_g, eps_a = 2: l_a - eps_a = l / 2 - 4 (the bound the documentation quotes)."""
    assert least_formation_distance(3) == pytest.approx(10.0 * 3**0.5 / 2 - 4.0)
