"""The one table of metrics (ctrsim.results.metric_table) is what metrics() reports, in
its order, and what the run folder, the sweep database and the report take from it."""

from __future__ import annotations

import ctrsim
from ctrsim.results import metric_table
from ctrsim.scenario import with_overrides
from ctrsim.sweep import METRIC_COLUMNS


def _metrics(name: str) -> dict:
    s = with_overrides(ctrsim.load_scenario(name), {"sim.t_max": 5.0})
    return ctrsim.simulate(s).metrics()


def test_metrics_reports_the_tables_rows_in_order() -> None:
    assert tuple(_metrics("paper-fig1")) == metric_table.names(2)
    assert tuple(_metrics("paper-fig3")) == metric_table.names(3)


def test_streamed_figures_are_the_ones_a_sparse_run_keeps() -> None:
    """A run recorded every 7 steps keeps its streamed figures in metrics.json: the same
    numbers as the run recorded every step, which the table calls streamed."""
    s = with_overrides(ctrsim.load_scenario("paper-fig1"), {"sim.t_max": 30.0})
    sparse = with_overrides(s, {"sim.record_every": 7})
    full, kept = ctrsim.simulate(s), ctrsim.simulate(sparse)
    assert set(kept.streamed) == set(metric_table.STREAMED)
    for name in metric_table.STREAMED:
        assert kept.metrics()[name] == full.metrics()[name], name


def test_the_sweep_stores_the_tables_stored_figures() -> None:
    assert METRIC_COLUMNS == metric_table.STORED
    assert set(metric_table.STORED) == set(metric_table.names(3))
