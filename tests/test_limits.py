"""Runs that validate finish within the documented limits (docs/model/limits.md): the memory
estimate refuses what would not fit and is measured against what a run allocates;
sim.record_every keeps every k-th step while the metrics still cover every step; drawing
is bounded whatever the name or the radius."""

from __future__ import annotations

import mmap
import subprocess
import sys
import tracemalloc
import warnings
from pathlib import Path

import numpy as np
import pytest

import ctrsim
from ctrsim import RunFolderError
from ctrsim.engine.run import Run
from ctrsim.scenario import MAX_BYTES, with_overrides
from ctrsim.scenario.checks import run_bytes
from ctrsim.viz.plot import trajectory_figure
from ctrsim.viz.style import MAX_TITLE_NAME, title_name


def fig1(**changes) -> ctrsim.Scenario:
    return with_overrides(ctrsim.load_scenario("paper-fig1"), changes)


@pytest.fixture(scope="module")
def full() -> ctrsim.Result:
    return ctrsim.simulate(fig1())


# ------------------------------------------------------------------ record_every


@pytest.mark.parametrize("every", [7, 1000, 10**6])
def test_record_every_keeps_every_kth_step_and_the_metrics_of_all(full, every: int) -> None:
    """Steps 0, k, 2k, ... and the last, bit for bit those of the full run; every metric
    (the least distances, the steps inside, the formation time, the path lengths) equal
    to the full run's, and the same events."""
    r = ctrsim.simulate(fig1(**{"sim.record_every": every}))
    kept = np.append(np.arange(0, 8001, every), 8000) if 8000 % every else np.arange(0, 8001, every)
    assert np.array_equal(r.t, full.t[kept])
    assert r.positions.tobytes() == full.positions[kept].tobytes()
    assert r.phase.tobytes() == full.phase[kept].tobytes()
    assert r.events == full.events
    drop = {"wall_time"}
    assert {k: v for k, v in r.metrics().items() if k not in drop} == {
        k: v for k, v in full.metrics().items() if k not in drop
    }


def test_record_every_gives_the_reference_engines_result() -> None:
    """The reference engine records every step and then keeps what the compiled one keeps."""
    s = fig1(**{"sim.record_every": 9, "sim.t_max": 120.0})
    fast, slow = ctrsim.simulate(s), ctrsim.simulate(s, engine="reference")
    assert fast.positions.tobytes() == slow.positions.tobytes()
    assert np.array_equal(fast.t, slow.t)
    assert fast.streamed == slow.streamed


def test_a_run_stopped_midway_keeps_its_last_step(full) -> None:
    """A failure at step 2,500 of a run recording every 1,000th step: steps 0, 1000, 2000
    and 2500 are kept, and the metrics cover steps 0 .. 2500."""

    def progress(step: int, steps: int) -> None:
        if step == 2500:
            raise RuntimeError("stop")

    r = ctrsim.simulate(fig1(**{"sim.record_every": 1000}), progress=progress)
    assert not r.completed
    assert r.t.tolist() == [0.0, 100.0, 200.0, 250.0]
    assert r.positions.tobytes() == full.positions[[0, 1000, 2000, 2500]].tobytes()
    m = r.metrics()
    assert m["steps"] == 2500
    cut = ctrsim.Result(full.scenario, full.t[:2501], full.positions[:2501],
                        full.phase[:2501], full.rank, [])  # fmt: skip
    assert m["min_interagent_distance"] == cut.metrics()["min_interagent_distance"]
    assert m["path_length"] == cut.metrics()["path_length"]


def test_a_thinned_run_folder_loads_back_with_its_metrics(tmp_path) -> None:
    """save/load keeps the figures over every step (metrics.json holds them); a folder
    whose metrics.json lost them is a RunFolderError naming the file."""
    r = ctrsim.simulate(fig1(**{"sim.record_every": 10, "sim.t_max": 200.0}))
    r.save(tmp_path)
    back = ctrsim.Result.load(tmp_path)
    assert back.metrics() == r.metrics() and len(back.t) == 201
    (tmp_path / "metrics.json").write_text('{"wall_time": 1.0}')
    with pytest.raises(RunFolderError, match=r"metrics\.json: a run recorded every 10 steps"):
        ctrsim.Result.load(tmp_path)


@pytest.mark.parametrize(("value", "message"), [
    (0, r"sim.record_every = 0 must lie in \[1, 20000000\]"),
    (2**70, r"sim.record_every = 1180591620717411303424 must lie in"),
    (1.5, "sim.record_every = 1.5 must be an integer"),
    (True, "sim.record_every = True must be an integer"),
])  # fmt: skip
def test_record_every_out_of_bounds_is_refused(value, message: str) -> None:
    with pytest.raises(ctrsim.ScenarioError, match=message):
        fig1(**{"sim.record_every": value})


def test_record_every_is_written_only_when_set() -> None:
    """At its default the key is not written (sweep fingerprints stay); set, it round-trips."""
    assert "record_every" not in fig1().to_toml()
    s = fig1(**{"sim.record_every": 5})
    assert ctrsim.loads_scenario(s.to_toml()) == s


# ------------------------------------------------------------------ the memory estimate


def test_a_run_beyond_the_memory_limit_is_refused_with_the_way_down() -> None:
    """ring-12 for 20 million steps on 4 million cells needs about 6.6 GiB: refused,
    naming the estimate, the limit and record_every; recording every 100th step it
    validates."""
    s = ctrsim.load_scenario("ring-12")
    big = {"sim.t_max": 2e6, "world.resolution": 0.1}
    with pytest.raises(ctrsim.ScenarioError) as info:
        with_overrides(s, big)
    (problem,) = info.value.problems
    assert "needs about 6.5" in problem and f"limit is {MAX_BYTES / 2**30:.0f} GiB" in problem
    assert "sim.record_every" in problem and "sim.t_max" in problem
    thinned = with_overrides(s, {**big, "sim.record_every": 100})
    assert sum(run_bytes(thinned).values()) < MAX_BYTES / 4


def _lazy_bytes(value) -> int:
    """Bytes of the arrays in a (nested) state that live in lazily mapped memory, which
    tracemalloc does not see."""
    if isinstance(value, np.ndarray):
        base = value
        while isinstance(base, np.ndarray) and base.base is not None:
            base = base.base
        mapped = isinstance(base, memoryview) and isinstance(base.obj, mmap.mmap)
        return value.nbytes if mapped else 0
    if isinstance(value, tuple):
        return sum(_lazy_bytes(v) for v in value)
    return 0


@pytest.mark.parametrize("changes", [
    {"sim.t_max": 20.0, "world.resolution": 0.125},  # 2.6 million cells
    {"sim.t_max": 20000.0},  # 200,000 steps
    {"sim.t_max": 20000.0, "sim.record_every": 50},
])  # fmt: skip
def test_the_memory_estimate_bounds_what_a_run_allocates(changes) -> None:
    """What a run allocates (tracemalloc's peak, plus its lazily mapped arrays at full
    size) stays under run_bytes, and is more than a third of it: the estimate that
    validation refuses on is an honest bound, not a vacuous one."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ctrsim.ScenarioWarning)
        s = fig1(**changes)
    ctrsim.simulate(with_overrides(s, {"sim.t_max": 1.0}))  # compiled, workspaces made
    lazy = _lazy_bytes(tuple(Run(s).state))
    tracemalloc.start()
    try:
        ctrsim.simulate(s).metrics()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    estimate = sum(run_bytes(s).values())
    assert estimate / 3 < peak + lazy < estimate


# ------------------------------------------------------------------ bounded drawing


def test_a_long_name_is_drawn_shortened() -> None:
    """A 1 MB name (matplotlib took minutes to lay it out) is a title of at most
    MAX_TITLE_NAME characters, control characters escaped."""
    assert len(title_name("x" * 10**6)) == MAX_TITLE_NAME
    assert title_name("a\x1b[2Jb") == "a\\x1b[2Jb"
    r = ctrsim.simulate(fig1(**{"name": "n" * 10**6, "sim.t_max": 10.0}))
    title = trajectory_figure(r).axes[0].get_title()
    assert len(title) < MAX_TITLE_NAME + 40


def test_a_huge_detection_radius_is_drawn_no_larger_than_the_area_needs() -> None:
    """r_d = 1e300 (the animation hung drawing its disk): the views draw sensing_reach."""
    s = fig1(**{"agents.detection_radius": 1e300})
    assert s.sensing_reach < 1e4
    from ctrsim.viz.report import replay_data

    r = ctrsim.simulate(with_overrides(s, {"sim.t_max": 5.0}))
    assert replay_data(r)["detection_radius"] == s.sensing_reach


SHORT_OF_MEMORY = """
import resource, ctrsim
from ctrsim.scenario import with_overrides
from ctrsim.engine.warmup import ensure_compiled
ensure_compiled()
s = with_overrides(ctrsim.load_scenario("paper-fig1"),
                   {"world.size": [4000.0, 4000.0], "sim.t_max": 20.0})
size = next(int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmSize"))
room = size * 1024 + 500 * 2**20
resource.setrlimit(resource.RLIMIT_AS, (room, room))
try:
    ctrsim.simulate(s)
except ctrsim.RunMemoryError as exc:
    print("refused:", exc)
"""


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="reads /proc (Linux)")
def test_a_run_this_machine_cannot_hold_is_one_clear_error() -> None:
    """A 4000 x 4000 world (about 2 GiB) under an address-space limit 500 MB above what
    the process holds: a RunMemoryError naming what the run needs, not numpy's
    _ArrayMemoryError from deep inside the planner."""
    done = subprocess.run([sys.executable, "-c", SHORT_OF_MEMORY], capture_output=True,
                          text=True, timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "refused: " in done.stdout and "allocates up to 2.07 GiB" in done.stdout


def test_a_long_run_draws_a_bounded_number_of_points() -> None:
    """Two million steps (a 10-million-step run drew for 11 s and took 1.2 GB more): each
    path is drawn from at most MAX_PATH_POINTS + 1 samples, the last one included."""
    from ctrsim.viz.style import MAX_PATH_POINTS

    r = ctrsim.simulate(fig1(**{"sim.t_max": 10.0}))
    steps = 2_000_000
    walk = np.cumsum(np.full((steps + 1, 3, 2), 1e-4), axis=0) + r.positions[0]
    long = ctrsim.Result(r.scenario, np.arange(steps + 1) * 0.1, walk,
                         np.ones((steps + 1, 3), np.int8), r.rank, [])  # fmt: skip
    lines = [
        ln
        for ln in trajectory_figure(long).axes[0].lines
        if len(ln.get_xdata()) > 1 and ln.get_marker() == "None"
    ]  # the paths, not the marks
    assert len(lines) == 3
    for i, line in enumerate(lines):
        assert len(line.get_xdata()) <= MAX_PATH_POINTS + 1
        assert line.get_xdata()[-1] == walk[-1, i, 0]


def test_an_animation_of_a_thinned_run_shows_the_recorded_steps(full) -> None:
    """With record_every = 10 a frame shows the agents where the full run has them at the
    frame's time (rows are found by time, not by step number)."""
    from ctrsim.viz.animate import _Frames

    thinned = ctrsim.simulate(fig1(**{"sim.record_every": 10}))
    for result in (thinned, full):
        frames = _Frames(result, dpi=40)
        frames.draw(250.0)
        assert frames.agents[1]["dot"].get_xdata()[0] == full.positions[2500, 1, 0]
