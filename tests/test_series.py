"""The figures: the kinds of time series a run has, t_f marked, replans binned; the
trajectory figure's time marks, ends, detection disks and inset."""

from __future__ import annotations

import numpy as np
import pytest

import ctrsim
from ctrsim.scenario import with_overrides
from ctrsim.viz.plot import mark_step, trajectory_figure
from ctrsim.viz.series import PHASE_BINS, kinds_of, series_figure


def _run(name: str, **overrides) -> ctrsim.Result:
    return ctrsim.simulate(with_overrides(ctrsim.load_scenario(name), overrides))


def test_kinds_follow_the_run() -> None:
    """altitude for 3D runs only, turn-rate for fixed-wing runs only; asking for a kind a
    run lacks names what it lacks."""
    assert kinds_of(_run("paper-fig3", **{"sim.t_max": 5.0}))[-1] == "altitude"
    flat = _run("pocket", **{"sim.t_max": 5.0})
    assert kinds_of(flat) == ("errors", "distances", "phases")
    with pytest.raises(ValueError, match="no altitudes"):
        series_figure(flat, "altitude")


def test_formation_time_is_marked_on_every_axis() -> None:
    """A formed run's errors, distances and altitude plots draw a vertical line at t_f on
    each axis, labelled with it; a run that never forms draws none."""
    formed = _run("paper-fig3")
    t_f = formed.metrics()["time_to_formation"]
    for kind in ("errors", "distances", "altitude"):
        for ax in series_figure(formed, kind).axes:
            marks = [ln for ln in ax.get_lines() if ln.get_label() == f"t_f = {t_f:.1f} s"]
            assert len(marks) == 1 and np.allclose(marks[0].get_xdata(), t_f), kind
    never = _run("pocket", **{"sim.t_max": 30.0})
    lines = series_figure(never, "errors").axes[0].get_lines()
    assert not any(ln.get_label().startswith("t_f") for ln in lines)


def test_replans_are_counted_per_bin() -> None:
    """The phases plot draws, per agent, replans per time bin; the heights add up to the
    agent's replans (the trapped pocket agent replans thousands of times)."""
    result = _run("pocket")
    ax = series_figure(result, "phases").axes[0]
    strips = [p for p in ax.patches if type(p).__name__ == "StepPatch"]
    assert len(strips) == 3
    counts = [len(result.events_of("replan", i)) for i in range(3)]
    assert counts[0] > 1000
    most = max(np.histogram([e.time for e in result.events_of("replan", i)],
                            np.linspace(0, result.t[-1], PHASE_BINS + 1))[0].max()
               for i in range(3))  # fmt: skip
    for i, strip in enumerate(strips):
        heights = (i + 0.5 - strip.get_data().values) / 0.16 * most
        assert len(heights) == PHASE_BINS and round(heights.sum()) == counts[i]


@pytest.mark.parametrize(("duration", "step"), [(800.0, 100.0), (265.5, 50.0), (12.0, 2.0),
                                                (0.7, 0.1)])  # fmt: skip
def test_mark_step_is_round(duration, step) -> None:
    """About 8 marks, at 1, 2 or 5 times a power of ten."""
    assert mark_step(duration) == pytest.approx(step)


def test_trajectory_figure_marks_the_same_times_on_every_path() -> None:
    """paper-fig1's figure: marks every 50 s on each path in phase 1, at the positions the
    agents had at those times; an end marker per agent; a detection disk per start; an
    inset on the formation."""
    result = _run("paper-fig1")
    fig = trajectory_figure(result)
    main, inset = fig.axes
    marks = [ln for ln in main.get_lines() if ln.get_marker() == "o" and ln.get_markersize() == 4]
    assert len(marks) == 3 and marks[0].get_label() == "every 50 s"
    for i, ln in enumerate(marks):
        rows = [k for k in range(50, 801, 50) if result.phase[10 * k, i] == 1]
        assert len(rows) >= 2
        assert np.array_equal(ln.get_xdata(), result.positions[[10 * k for k in rows], i, 0])
    ends = [ln for ln in main.get_lines() if ln.get_marker() == "s"]
    assert len(ends) == 3
    assert sum(1 for p in main.patches if getattr(p, "radius", None) == 15.0) == 3
    assert inset.get_title() == "near the target [m]"
    assert inset.get_xlim() == pytest.approx((134.0, 166.0))
