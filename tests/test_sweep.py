"""Monte Carlo sweeps: seeding, storage, resume, failures, workers, dask, the report."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import ctrsim
import ctrsim.engine.simulate
from ctrsim.cli.main import main
from ctrsim.sweep import (
    SweepError,
    build_scenario,
    builtin_sweeps,
    load_sweep,
    read_rows,
    run_seed,
    run_sweep,
    sweep_from_dict,
)

pytestmark = pytest.mark.slow

SMALL = """
scenario = "pocket"
runs_per_point = 2
seed = 5
[perturb]
starts = 4.0
[grid]
"sim.memory" = ["none", "static"]
"sim.t_max" = [30.0, 40.0]
"""

GENERATED = """
runs_per_point = 2
seed = 11
[generator]
t_max = 60.0
size = [120.0, 120.0]
[grid]
"generator.obstacle_density" = [0.05, 0.15]
"sim.deadlock" = ["detect", "resolve"]
"""


def _write(tmp_path, text: str, name: str = "sweep.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _results(directory) -> list[dict]:
    """Stored rows without wall_time, the only field allowed to differ between runs."""
    return [{k: v for k, v in r.items() if k != "wall_time"} for r in read_rows(directory)[1]]


def test_grid_points_and_seeds() -> None:
    """The grid is the cartesian product; seeds come from (sweep seed, point, repetition)."""
    sweep = load_sweep(_write_tmp(SMALL))
    assert sweep.total == 8 and len(sweep.points) == 4
    assert sweep.points[1] == {"sim.memory": "none", "sim.t_max": 40.0}
    a = np.random.default_rng(run_seed(sweep, 2, 1)).random()
    b = np.random.default_rng(run_seed(sweep, 2, 1)).random()
    c = np.random.default_rng(run_seed(sweep, 2, 0)).random()
    assert a == b != c
    # no generator keys: every point shares the draws of each repetition (paired runs)
    assert run_seed(sweep, 0, 1).spawn_key == run_seed(sweep, 3, 1).spawn_key == (0, 1)


def test_points_differing_outside_generator_share_scenarios() -> None:
    """Generated sweeps: same density and repetition -> same scenario, whatever sim.* says."""
    sweep = load_sweep(_write_tmp(GENERATED))

    # points: (0.05, detect), (0.05, resolve), (0.15, detect), (0.15, resolve)
    def draw(p: int, rep: int):
        return build_scenario(
            sweep, sweep.points[p], np.random.default_rng(run_seed(sweep, p, rep))
        )

    assert draw(0, 1).obstacles == draw(1, 1).obstacles
    assert draw(0, 1).obstacles != draw(2, 1).obstacles
    assert draw(0, 0).obstacles != draw(0, 1).obstacles


def _write_tmp(text: str):
    import tempfile

    folder = tempfile.mkdtemp()
    path = os.path.join(folder, "sweep.toml")
    with open(path, "w") as fh:
        fh.write(text)
    return path


def test_perturb_moves_starts_and_keeps_them_valid() -> None:
    """perturb.starts jitters each start within the radius; every run differs; all valid."""
    sweep = load_sweep(_write_tmp(SMALL))
    base = np.asarray(ctrsim.load_scenario("pocket").agents.starts)
    seen = []
    for rep in range(6):
        s = build_scenario(sweep, sweep.points[0], np.random.default_rng(run_seed(sweep, 0, rep)))
        moved = np.linalg.norm(np.asarray(s.agents.starts) - base, axis=1)
        assert (moved <= 4.0 + 1e-6).all() and (moved > 0).any()
        seen.append(s.agents.starts)
    assert len(set(seen)) == 6


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("runs_per_point = 2\n", "exactly one of scenario"),
        ('scenario = "pocket"\nrun_per_point = 2\n', "run_per_point: unknown key"),
        ('scenario = "pocket"\n[grid]\n"sim.memory" = ["forever"]\n', "sim.memory = 'forever'"),
        ('scenario = "pocket"\n[grid]\nmemory = ["none"]\n', "must be dotted"),
        (
            'scenario = "pocket"\n[grid]\n"generator.obstacle_density" = [0.1]\n',
            "need a [generator]",
        ),
        ('scenario = "pocket"\nruns_per_point = 0\n', "runs_per_point = 0"),
        ("[generator]\nt_max = 10.0\n[perturb]\nstarts = 2.0\n", "perturb applies to a fixed"),
    ],
)
def test_bad_sweep_files_are_clear_errors(text: str, message: str) -> None:
    """Every problem of a sweep file is a SweepError naming the key and value."""
    with pytest.raises(SweepError) as err:
        load_sweep(_write_tmp(text))
    assert message in str(err.value)


def test_same_results_with_1_and_2_workers_and_dask(tmp_path) -> None:
    """Every metric of every run is identical with 1 worker, 2 workers and a dask cluster."""
    sweep = load_sweep(_write(tmp_path, GENERATED))
    run_sweep(sweep, tmp_path / "one", workers=1, progress=None)
    run_sweep(sweep, tmp_path / "two", workers=2, progress=None)
    one, two = _results(tmp_path / "one"), _results(tmp_path / "two")
    assert len(one) == sweep.total and one == two
    assert all(r["status"] == "ok" for r in one)
    pytest.importorskip("distributed", reason="the dask extra is not installed")
    run_sweep(sweep, tmp_path / "dask", workers=2, dask="local", progress=None)
    assert _results(tmp_path / "dask") == one


def test_existing_dask_cluster_by_address(tmp_path) -> None:
    """--dask ADDRESS submits to a running scheduler; results equal the process pool's."""
    distributed = pytest.importorskip("distributed", reason="the dask extra is not installed")
    sweep = load_sweep(_write(tmp_path, SMALL))
    run_sweep(sweep, tmp_path / "pool", workers=1, progress=None)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:  # fmt: skip
        run_sweep(sweep, tmp_path / "remote", workers=1, dask=cluster.scheduler_address,
                  progress=None)  # fmt: skip
    assert _results(tmp_path / "remote") == _results(tmp_path / "pool")


def test_dask_batches_shrink_and_cover_every_run_once() -> None:
    """Guided self-scheduling: each batch is 1 / (4 slots) of the rest, 1 to MAX_BATCH runs."""
    from ctrsim.sweep import batches

    specs = list(range(200))
    out = batches(specs, 2)  # type: ignore[arg-type]
    assert [s for b in out for s in b] == specs  # in order, none lost or repeated
    sizes = [len(b) for b in out]
    assert sizes[0] == 16 and sizes[-1] == 1  # capped at MAX_BATCH, single runs at the end
    assert sizes == sorted(sizes, reverse=True)
    assert len(out) < 60  # far fewer tasks than runs
    assert batches([], 2) == []
    assert [len(b) for b in batches(list(range(3)), 4)] == [1, 1, 1]


def _default_sigint() -> None:
    """In a child before it runs: SIGINT's default action (Ctrl-C ends it)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _wait_for_rows(out, proc: subprocess.Popen, n: int) -> int:
    """Wait (at most 120 s) until a sweep process has stored n runs or ended; the count."""
    db = out / "results.sqlite"
    deadline = time.monotonic() + 120
    stored = 0
    while time.monotonic() < deadline and proc.poll() is None and stored < n:
        if db.exists():
            try:
                with sqlite3.connect(db, timeout=1) as con:
                    stored = con.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
            except sqlite3.OperationalError:
                stored = 0
        time.sleep(0.05)
    return stored


# a sweep (one worker, so runs go in order) whose process kills itself with SIGKILL as
# its fourth run starts: kill -9 mid-sweep at a known point, however fast runs are
KILLED_AT_FOURTH_RUN = """
import os, signal, sys
import ctrsim.engine.simulate as sim, ctrsim.sweep as sweep
real, calls = sim.simulate, []
def simulate(*args, **kwargs):
    calls.append(1)
    if len(calls) == 4:
        os.kill(os.getpid(), signal.SIGKILL)
    return real(*args, **kwargs)
sim.simulate = simulate
sweep.run_sweep(sweep.load_sweep(sys.argv[1]), sys.argv[2], workers=1, progress=None)
"""


def test_resume_after_kill_minus_9(tmp_path) -> None:
    """kill -9 mid-sweep loses only the run in flight; resuming completes with no duplicate."""
    path = _write(tmp_path, SMALL)
    reference = tmp_path / "reference"
    run_sweep(load_sweep(path), reference, workers=1, progress=None)
    out = tmp_path / "killed"
    command = [sys.executable, "-c", KILLED_AT_FOURTH_RUN, str(path), str(out)]
    proc = subprocess.run(command, capture_output=True, timeout=300)
    assert proc.returncode == -signal.SIGKILL
    partial = len(read_rows(out)[1])
    assert partial == 3, "the three runs before the kill are stored"
    ran, skipped = run_sweep(load_sweep(path), out, workers=2, progress=None)
    assert skipped == partial and ran == 8 - partial
    rows = _results(out)
    assert [r["run_id"] for r in rows] == list(range(8))
    assert rows == _results(reference)


def test_failing_run_is_recorded_and_sweep_goes_on(tmp_path, monkeypatch) -> None:
    """A run that raises becomes a row with status error and its message; others finish."""
    real = ctrsim.engine.simulate.simulate

    def flaky(scenario, *args, **kwargs):
        if scenario.sim.t_max == 40.0 and scenario.sim.memory == "static":
            raise RuntimeError("planted failure")
        return real(scenario, *args, **kwargs)

    monkeypatch.setattr(ctrsim.engine.simulate, "simulate", flaky)
    run_sweep(load_sweep(_write(tmp_path, SMALL)), tmp_path / "out", workers=1, progress=None)
    rows = read_rows(tmp_path / "out")[1]
    failed = [r for r in rows if r["status"] == "error"]
    assert len(rows) == 8 and len(failed) == 2
    assert all("planted failure" in r["error"] for r in failed)
    assert all(r["status"] == "ok" and r["steps"] > 0 for r in rows if r not in failed)


def test_different_sweep_in_same_folder_is_refused(tmp_path) -> None:
    """Resuming into a folder of another sweep is an error, not a silent mix."""
    run_sweep(load_sweep(_write(tmp_path, SMALL)), tmp_path / "out", workers=1, progress=None)
    other = load_sweep(_write(tmp_path, SMALL.replace("seed = 5", "seed = 6"), "other.toml"))
    with pytest.raises(SweepError, match="different sweep"):
        run_sweep(other, tmp_path / "out", workers=1, progress=None)


def test_cli_sweep_report_and_csv(tmp_path, capsys) -> None:
    """ctrsim sweep prints a summary; sweep-report writes report.md, PNGs and runs.csv."""
    path = _write(tmp_path, SMALL)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1",
                 "--keep-trajectories"]) == 0  # fmt: skip
    printed = capsys.readouterr().out
    assert "8 runs now" in printed and "| sim.memory |" in printed
    assert len(list((out / "runs").iterdir())) == 8
    assert main(["sweep-report", str(out), "--csv"]) == 0
    report = (out / "report.md").read_text()
    assert "## Against `sim.memory`" in report and "by-sim-memory.png" in report
    assert (out / "by-sim-memory.png").stat().st_size > 0
    assert len((out / "runs.csv").read_text().splitlines()) == 9


def test_progress_bar_shows_runs_rate_and_eta(tmp_path, capsys, monkeypatch) -> None:
    """On a terminal the default progress bar reports runs done of the total, the rate
    and an ETA; into a file or a pipe it writes nothing."""
    run_sweep(load_sweep(_write(tmp_path, SMALL)), tmp_path / "piped", workers=1)
    assert capsys.readouterr().err == ""
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    run_sweep(load_sweep(_write(tmp_path, SMALL)), tmp_path / "out", workers=1)
    err = capsys.readouterr().err
    assert "1/8 runs" in err and "8/8 runs" in err
    assert "runs/s" in err and "ETA" in err and err.endswith("\n")


def test_dask_without_the_extra_gives_the_install_hint(tmp_path, monkeypatch) -> None:
    """--dask with distributed missing fails before anything is written, naming the extra."""
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed fails
    with pytest.raises(ctrsim.CtrsimError, match=r'pip install "ctrsim\[dask\]"'):
        run_sweep(load_sweep(_write(tmp_path, SMALL)), tmp_path / "out", dask="local")
    assert not (tmp_path / "out").exists()


def test_builtin_deadlock_study_is_valid() -> None:
    """The built-in sweep loads: memory x deadlock x density, 10 runs per point."""
    assert "deadlock-study" in builtin_sweeps()
    sweep = load_sweep("deadlock-study")
    assert sweep.total == 120
    assert sweep.keys == ["sim.memory", "sim.deadlock", "generator.obstacle_density"]


def test_ctrl_c_stops_the_sweep_and_resume_completes(tmp_path, monkeypatch) -> None:
    """Ctrl-C in a run stops the sweep (nothing stored for that run); re-running finishes."""
    real = ctrsim.engine.simulate.simulate
    calls = []

    def interrupted(scenario, *args, **kwargs):
        calls.append(1)
        if len(calls) == 3:

            def stop(step: int, steps: int) -> None:
                if step == 100:
                    raise KeyboardInterrupt

            return real(scenario, progress=stop)
        return real(scenario, *args, **kwargs)

    monkeypatch.setattr(ctrsim.engine.simulate, "simulate", interrupted)
    path = _write(tmp_path, SMALL)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(load_sweep(path), tmp_path / "out", workers=1, progress=None)
    assert [r["run_id"] for r in read_rows(tmp_path / "out")[1]] == [0, 1]
    monkeypatch.setattr(ctrsim.engine.simulate, "simulate", real)
    run_sweep(load_sweep(path), tmp_path / "out", workers=1, progress=None)
    rows = read_rows(tmp_path / "out")[1]
    assert len(rows) == 8 and all(r["status"] == "ok" for r in rows)


def test_summary_follows_grid_order(tmp_path) -> None:
    """Tables list grid values in the sweep file's order, not as sorted text."""
    text = SMALL.replace('"sim.t_max" = [30.0, 40.0]', '"sim.t_max" = [5.0, 10.0, 20.5]')
    text = text.replace("runs_per_point = 2", "runs_per_point = 1")
    sweep = load_sweep(_write(tmp_path, text))
    run_sweep(sweep, tmp_path / "out", workers=1, progress=None)
    grid, rows = read_rows(tmp_path / "out")
    from ctrsim.sweep import summarise

    assert [r["sim.t_max"] for r in summarise(grid, rows, ["sim.t_max"])] == [5.0, 10.0, 20.5]


def test_scenario_file_is_read_once_and_fingerprinted(tmp_path) -> None:
    """A relative scenario path is found beside the sweep file; editing it blocks a resume."""
    (tmp_path / "sub").mkdir()
    scen = tmp_path / "sub" / "my.toml"
    scen.write_text(ctrsim.load_scenario("pocket").to_toml())
    text = SMALL.replace('scenario = "pocket"', 'scenario = "my.toml"')
    path = _write(tmp_path / "sub", text)
    run_sweep(load_sweep(path), tmp_path / "out", workers=1, progress=None)
    scen.write_text(
        ctrsim.load_scenario("pocket").to_toml().replace("t_max = 500.0", "t_max = 90.0")
    )
    with pytest.raises(SweepError, match="different sweep"):
        run_sweep(load_sweep(path), tmp_path / "out", workers=1, progress=None)


def test_repeated_grid_values_and_bad_workers_are_refused(tmp_path) -> None:
    """A grid value given twice and --workers 0 are errors naming them."""
    with pytest.raises(SweepError, match="repeats a value"):
        load_sweep(_write(tmp_path, SMALL.replace("[30.0, 40.0]", "[30.0, 30.0]")))
    with pytest.raises(SystemExit) as exit_info:
        main(["sweep", str(_write(tmp_path, SMALL)), "--out", str(tmp_path / "o"),
              "--workers", "0"])  # fmt: skip
    assert exit_info.value.code == 2
    assert not (tmp_path / "o").exists()


def test_ctrl_c_of_a_dask_sweep_is_quiet_and_keeps_what_finished(tmp_path) -> None:
    """Ctrl-C in a terminal (SIGINT to the whole process group, workers included) stops a
    --dask local sweep with exit status 130, the finished runs stored, and no worker
    tracebacks (the workers ignore SIGINT; the client closes them)."""
    pytest.importorskip("distributed", reason="the dask extra is not installed")
    out = tmp_path / "dl"
    cmd = [sys.executable, "-m", "ctrsim", "sweep", "deadlock-study", "--out", str(out),
           "--dask", "local", "--workers", "2"]  # fmt: skip
    # SIGINT as a terminal's program has it: a test run started in the background by a
    # shell without job control ignores SIGINT, and its children inherit that
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=_default_sigint)  # fmt: skip
    stored = _wait_for_rows(out, proc, 1)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    total = load_sweep("deadlock-study").total
    assert stored >= 1 and len(read_rows(out)[1]) < total, "interrupted part-way"
    assert proc.returncode == 130
    assert "Traceback" not in err and "CancelledError" not in err
    assert "interrupted; the finished runs are stored, and the sweep resumes" in err


def _children(pid: int) -> list[int]:
    """The child processes of pid (Linux /proc)."""
    out: list[int] = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        out += [int(c) for c in (task / "children").read_text().split()]
    return out


def _alive(pid: int) -> bool:
    """Is pid a process that has not ended (a zombie has)?"""
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] != "Z"
    except (FileNotFoundError, IndexError):
        return False


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux /proc")
def test_pool_workers_end_when_the_sweep_is_killed(tmp_path) -> None:
    """kill -9 of `ctrsim sweep --workers 2`: both workers notice and end, instead of
    running on with parent 1 (no process outlives the sweep)."""
    path = _write(tmp_path, GENERATED.replace("runs_per_point = 2", "runs_per_point = 400"))
    proc = subprocess.Popen([sys.executable, "-m", "ctrsim", "sweep", str(path), "--out",
                             str(tmp_path / "out"), "--workers", "2"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while len(workers := _children(proc.pid)) < 2 and time.monotonic() < deadline:
            time.sleep(0.1)
        assert len(workers) >= 2, "the pool's workers started"
        time.sleep(1.0)  # past their start-up, into runs
    finally:
        proc.kill()
        proc.wait()
    deadline = time.monotonic() + 10
    while any(_alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(w) for w in workers)


def test_pool_workers_start_under_a_fork_server(tmp_path) -> None:
    """With the forkserver start method (Python 3.14's default on Linux) the workers'
    parent is the fork server, not the sweep: they must run, not end at once."""
    if "forkserver" not in __import__("multiprocessing").get_all_start_methods():
        pytest.skip("no forkserver start method here")
    path = _write(tmp_path, SMALL)
    code = ("import multiprocessing, sys; multiprocessing.set_start_method('forkserver'); "
            "import ctrsim.sweep as w; w.run_sweep(w.load_sweep(sys.argv[1]), sys.argv[2], "
            "workers=2, progress=None)")  # fmt: skip
    done = subprocess.run([sys.executable, "-c", code, str(path), str(tmp_path / "fs")],
                          capture_output=True, text=True, timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    assert len(read_rows(tmp_path / "fs")[1]) == 8


def test_a_read_only_store_is_refused_before_any_run(tmp_path, monkeypatch) -> None:
    """An incomplete sweep whose results.sqlite cannot be written (here opened read-only
    by sqlite itself, as a root-run test cannot make a file unwritable):
    a SweepError saying so before anything runs, not an OperationalError after a run."""
    import sqlite3

    path = _write(tmp_path, SMALL)
    out = tmp_path / "ro"
    run_sweep(load_sweep(path), out, workers=1, progress=None)
    with sqlite3.connect(out / "results.sqlite") as con:  # incomplete: half the runs to do
        con.execute("DELETE FROM runs WHERE run_id >= 4")
    real = sqlite3.connect

    def read_only(database, *args, **kwargs):
        return real(f"file:{database}?mode=ro", *args, uri=True, **kwargs)

    runs = []
    monkeypatch.setattr(ctrsim.engine.simulate, "simulate", lambda *a, **k: runs.append(1))
    monkeypatch.setattr(sqlite3, "connect", read_only)
    with pytest.raises(SweepError, match=r"results\.sqlite cannot be written"):
        run_sweep(load_sweep(path), out, workers=1, progress=None)
    assert runs == []


def test_a_grid_may_vary_a_whole_optional_table() -> None:
    """law-study varies [vehicle] whole (a point or fixed-wings of three turn radii):
    16 points, each a valid scenario; a value that is not a table is refused."""
    with pytest.warns(ctrsim.ScenarioWarning, match="circle of radius 5.5 m"):  # phase-lock 5 m
        sweep = load_sweep("law-study")
    assert len(sweep.points) == 16 and sweep.total == 320
    vehicles = {json.dumps(p["vehicle"]) for p in sweep.points}
    assert len(vehicles) == 4
    s = build_scenario(sweep, sweep.points[5], np.random.default_rng(0))
    assert (
        s.vehicle.model == "fixed-wing"
        and s.min_turn_radius == 3.0
        and s.wind.velocity == (0.3, 0.0)
    )
    with pytest.raises(SweepError, match="each value must be a table"):
        sweep_from_dict({"runs_per_point": 1, "seed": 0, "generator": {},
                         "grid": {"vehicle": ["fixed-wing"]}})  # fmt: skip


def _rows_by_run(directory) -> dict[tuple, dict]:
    """The stored rows keyed by (grid values, rep), without the run's bookkeeping."""
    grid, rows = read_rows(directory)
    keys = [k for k, _ in grid]
    skip = {"run_id", "point", "wall_time"}
    return {(tuple(r[k] for k in keys), r["rep"]): {k: v for k, v in r.items() if k not in skip}
            for r in rows}  # fmt: skip


def test_a_sweep_grows_by_runs_and_by_grid_values(tmp_path) -> None:
    """Raising runs_per_point and appending grid values runs only the new runs; the old
    rows stay as they were, and every row equals the row of a fresh run of the grown
    sweep (same seeds, same figures), kept trajectories included."""
    out = tmp_path / "out"
    first = load_sweep(_write(tmp_path, GENERATED))
    assert run_sweep(first, out, workers=1, progress=None, keep_trajectories=True) == (8, 0)
    before = _rows_by_run(out)
    text = GENERATED.replace("runs_per_point = 2", "runs_per_point = 3").replace(
        '["detect", "resolve"]', '["detect", "resolve", "off"]'
    )
    grown = load_sweep(_write(tmp_path, text, "grown.toml"))
    assert run_sweep(grown, out, workers=1, progress=None, keep_trajectories=True) == (10, 8)
    after = _rows_by_run(out)
    assert len(after) == grown.total == 18
    assert all(after[run] == row for run, row in before.items())
    fresh = tmp_path / "fresh"
    run_sweep(grown, fresh, workers=1, progress=None)
    assert _rows_by_run(fresh) == after
    _, rows = read_rows(out)
    assert sorted(r["run_id"] for r in rows) == list(range(18))
    for r in rows:  # renumbered with its kept trajectory
        kept = ctrsim.Result.load(out / "runs" / f"{r['run_id']:06d}")
        assert kept.metrics()["steps"] == r["steps"]
        assert kept.scenario.sim.deadlock == r["sim.deadlock"]
    assert run_sweep(grown, out, workers=1, progress=None) == (0, 18)


@pytest.mark.parametrize(
    ("change", "said"),
    [(("seed = 11", "seed = 12"), "seed changed (11 -> 12)"),
     (("runs_per_point = 2", "runs_per_point = 1"), "runs_per_point lowered from 2 to 1"),
     (('["detect", "resolve"]', '["resolve", "detect"]'),
      "grid.sim.deadlock was ['detect', 'resolve'] and is ['resolve', 'detect']: its values "
      "must stay first"),
     (("t_max = 60.0", "t_max = 61.0"), "generator changed"),
     (('"sim.deadlock"', '"sim.memory"'), "the grid keys changed")],
)  # fmt: skip
def test_a_sweep_that_changes_otherwise_is_refused_saying_what(tmp_path, change, said) -> None:
    """Anything but growth is refused, and the message names what changed."""
    out = tmp_path / "out"
    run_sweep(load_sweep(_write(tmp_path, GENERATED)), out, workers=1, progress=None)
    text = GENERATED.replace(*change)
    if change[0] == '"sim.deadlock"':
        text = text.replace('["detect", "resolve"]', '["none", "static"]')
    with pytest.raises(SweepError, match="different sweep") as info:
        run_sweep(load_sweep(_write(tmp_path, text, "changed.toml")), out, workers=1,
                  progress=None)  # fmt: skip
    assert said in str(info.value)


TWO_GENERATORS = """
runs_per_point = 1
seed = 3
[generator]
t_max = 40.0
size = [100.0, 100.0]
[grid]
"generator.obstacle_density" = [0.02, 0.05]
"generator.no_fly_fraction" = [0.0, 0.5]
"""


def test_only_the_first_generator_key_may_grow(tmp_path) -> None:
    """Appending to the second generator key would move the stored runs' draws: refused,
    naming the first key; appending to the first grows and equals a fresh run."""
    out = tmp_path / "out"
    run_sweep(load_sweep(_write(tmp_path, TWO_GENERATORS)), out, workers=1, progress=None)
    second = TWO_GENERATORS.replace("[0.0, 0.5]", "[0.0, 0.5, 1.0]")
    with pytest.raises(
        SweepError,
        match=r"of the generator keys only the first, generator\.obstacle_density, may gain",
    ):
        run_sweep(load_sweep(_write(tmp_path, second, "b.toml")), out, workers=1, progress=None)
    grown = TWO_GENERATORS.replace("[0.02, 0.05]", "[0.02, 0.05, 0.08]")
    first = load_sweep(_write(tmp_path, grown, "c.toml"))
    assert run_sweep(first, out, workers=1, progress=None) == (2, 4)
    run_sweep(first, tmp_path / "fresh", workers=1, progress=None)
    assert _rows_by_run(out) == _rows_by_run(tmp_path / "fresh")


def test_a_sweep_without_a_grid_grows(tmp_path) -> None:
    """No grid keys: raising runs_per_point runs the new repetitions."""
    text = 'scenario = "pocket"\nruns_per_point = 2\nseed = 1\n[perturb]\nstarts = 1.0\n'
    out = tmp_path / "out"
    run_sweep(load_sweep(_write(tmp_path, text.replace("t_max", "t_max"))), out, workers=1,
              progress=None)  # fmt: skip
    more = load_sweep(_write(tmp_path, text.replace("= 2", "= 3"), "more.toml"))
    assert run_sweep(more, out, workers=1, progress=None) == (1, 2)


def test_growing_clears_kept_folders_of_unstored_runs(tmp_path) -> None:
    """A kept trajectory whose row was never stored (a killed sweep) does not block the
    renumbering: it is deleted (it runs again) and every kept folder matches its row."""
    import sqlite3

    out = tmp_path / "out"
    run_sweep(load_sweep(_write(tmp_path, GENERATED)), out, workers=1, progress=None,
              keep_trajectories=True)  # fmt: skip
    db = sqlite3.connect(out / "results.sqlite")
    db.execute("DELETE FROM runs WHERE run_id = 3")
    db.commit()
    db.close()
    grown = load_sweep(_write(tmp_path, GENERATED.replace('["detect", "resolve"]',
                                                          '["detect", "resolve", "off"]'),
                              "g.toml"))  # fmt: skip
    assert run_sweep(grown, out, workers=1, progress=None, keep_trajectories=True) == (5, 7)
    _, rows = read_rows(out)
    assert sorted(p.name for p in (out / "runs").iterdir()) == [
        f"{r['run_id']:06d}" for r in sorted(rows, key=lambda r: r["run_id"])
    ]
    for r in rows:
        kept = ctrsim.Result.load(out / "runs" / f"{r['run_id']:06d}")
        assert kept.scenario.sim.deadlock == r["sim.deadlock"]


def test_each_row_keeps_its_scenarios_warnings(tmp_path) -> None:
    """A run whose scenario validates with a ScenarioWarning stores its text, and the
    summary counts the runs that warned; a run that did not warn stores none."""
    text = """
scenario = "pocket"
runs_per_point = 1
seed = 3
[grid]
"sim.t_max" = [2.0]
"target.position" = [[130.0, 130.0], [150.0, 130.0]]
"""
    with pytest.warns(ctrsim.ScenarioWarning, match="reaches outside"):  # checking the points
        sweep = load_sweep(_write(tmp_path, text))
    run_sweep(sweep, tmp_path / "out", workers=1, progress=None)
    grid, rows = read_rows(tmp_path / "out")
    assert rows[0]["warnings"] is None
    assert "reaches outside the area" in rows[1]["warnings"]
    table = ctrsim.sweep.summarise(grid, rows, ["target.position"])
    assert [r["warned"] for r in table] == [0, 1]
