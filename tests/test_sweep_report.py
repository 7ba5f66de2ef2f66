"""Sweep summaries with 95 % intervals, and the sweep report's grouped bars and CSVs."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from ctrsim.sweep import load_sweep, read_rows, run_sweep, summarise
from ctrsim.sweep.summary import bootstrap_mean, format_table, wilson
from ctrsim.viz import sweep_report
from ctrsim.viz.sweep_report import _dimension_figure, write_sweep_report

SWEEP = """
scenario = "pocket"
runs_per_point = 3
seed = 5
[perturb]
starts = 4.0
[grid]
"sim.memory" = ["none", "static"]
"sim.t_max" = [30.0, 400.0]
"""


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """A 12-run sweep folder: 2 x 2 points, 3 runs each."""
    out = tmp_path_factory.mktemp("sweep")
    (out / "s.toml").write_text(SWEEP)
    run_sweep(load_sweep(out / "s.toml"), out / "res", workers=1, progress=None)
    return out / "res"


def test_wilson_matches_the_formula() -> None:
    """The Wilson score interval: (p + z^2/2n +- z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)."""
    z = 1.959963984540054
    for k, n in ((8, 10), (0, 10), (10, 10), (3, 7)):
        p = k / n
        mid, half = p + z * z / (2 * n), z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
        assert wilson(k, n) == pytest.approx(((mid - half) / (1 + z * z / n),
                                              (mid + half) / (1 + z * z / n)))  # fmt: skip
    assert wilson(0, 0) is None


def test_bootstrap_mean_is_reproducible_and_brackets_the_mean() -> None:
    """Same values, same interval; it holds the mean; one value has none, equal values a
    point."""
    values = [1.0, 2.0, 3.0, 10.0, 4.5]
    lo, hi = bootstrap_mean(values)
    assert (lo, hi) == bootstrap_mean(values)
    assert lo < np.mean(values) < hi and lo >= 1.0 and hi <= 10.0
    assert bootstrap_mean([3.0]) is None and bootstrap_mean([2.0, 2.0]) == (2.0, 2.0)


def test_table_and_points_csv_carry_the_intervals(folder) -> None:
    """Every rate and mean of summarise() has its interval; report.md shows it in
    brackets; points.csv has one row per grid point with _lo and _hi columns."""
    grid, rows = read_rows(folder)
    table = summarise(grid, rows, ["sim.memory"])
    for r in table:
        lo, hi = r["success_rate_ci"]
        assert lo <= r["success_rate"] <= hi
        assert r["success_rate_ci"] == wilson(round(r["success_rate"] * r["runs"]), r["runs"])
    text = format_table(table)
    assert f"{table[0]['success_rate']:.3g} [{table[0]['success_rate_ci'][0]:.3g}, " in text
    write_sweep_report(folder, csv_out=True)
    with open(folder / "points.csv", encoding="utf-8") as fh:
        points = list(csv.DictReader(fh))
    assert len(points) == 4
    assert {"success_rate_lo", "success_rate_hi", "time_to_formation_mean_lo"} <= set(points[0])
    assert "[" in (folder / "report.md").read_text()


def test_bars_are_grouped_by_the_other_keys(folder, monkeypatch) -> None:
    """Against sim.memory: a bar per memory value and t_max value in each panel, with
    error bars and n; with too many combinations, one bar per value, pooled, said in the
    title."""
    grid, rows = read_rows(folder)
    fig = _dimension_figure(grid, rows, "sim.memory")
    for ax in fig.axes[:3]:
        assert len(ax.patches) == 4
    assert fig.axes[2].get_legend().get_texts()[0].get_text() == "t_max 30.0"
    assert any(t.get_text() == "n=3" for t in fig.axes[0].texts)
    monkeypatch.setattr(sweep_report, "MAX_GROUPS", 1)
    pooled = _dimension_figure(grid, rows, "sim.memory")
    assert len(pooled.axes[0].patches) == 2
    assert "pooled over 2 combinations of sim.t_max" in pooled._suptitle.get_text()


def test_an_empty_sweep_folder_reports_no_runs(tmp_path) -> None:
    """A sweep folder with no stored run: report.md says so; no figure, no traceback."""
    from ctrsim.sweep.store import Store

    (tmp_path / "s.toml").write_text(SWEEP)
    Store(tmp_path / "res", load_sweep(tmp_path / "s.toml")).close()
    text = write_sweep_report(tmp_path / "res", csv_out=True).read_text()
    assert "0 runs, 0 errors" in text and "(no runs)" in text
    assert not list((tmp_path / "res").glob("*.png"))


def test_the_mean_time_bar_counts_the_runs_that_formed(folder) -> None:
    """The n under the mean time to formation is the runs that formed, not all runs."""
    grid, rows = read_rows(folder)
    table = summarise(grid, rows, ["sim.memory", "sim.t_max"])
    short = [r for r in table if r["sim.t_max"] == 30.0]
    assert all(r["formed"] == 0 for r in short)
    assert all(r["time_to_formation_mean"] is None for r in short)
    fig = _dimension_figure(grid, rows, "sim.memory")
    labels = sorted(t.get_text() for t in fig.axes[2].texts)
    want = sorted("n/a" if r["formed"] == 0 else f"n={r['formed']}" for r in table)
    assert labels == want and any(r["formed"] > 0 for r in table)


def test_tables_that_read_alike_get_keyed_ticks_and_their_own_places() -> None:
    """Grid tables whose values alone read the same ({position_noise = 0.1} and
    {own_position_noise = 0.1}) get their keys in the ticks, and each row goes to its
    own table's place, stored as JSON or not."""
    from ctrsim.viz.sweep_report import _place, _ticks

    options = [{}, {"position_noise": 0.1}, {"own_position_noise": 0.1}]
    assert _ticks(options) == ["none", "position_noise 0.1", "own_position_noise 0.1"]
    assert _ticks([{"model": "point"}, {"model": "fixed-wing", "min_turn_radius": 3.0}]) == [
        "point",
        "fixed-wing 3",
    ]
    assert _place(options, '{"own_position_noise": 0.1}') == 2
    assert _place(options, {"position_noise": 0.1}) == 1
