"""`ctrsim run` as a user runs it: the run folder, the figure, the exit codes."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import ctrsim
from ctrsim.cli.main import main

RUN_FILES = ("scenario.toml", "trajectory.npz", "events.jsonl", "metrics.json", "trajectory.png")
METRIC_KEYS = {
    "formation_reached", "time_to_formation", "final_radius_error_max", "final_side_error_max",
    "min_interagent_distance", "min_obstacle_clearance", "steps_inside_obstacle", "replans",
    "no_path_events", "deadlocks", "path_length", "ranks", "sim_time", "steps", "wall_time",
    "formation_time_1pct", "slot_order_ok", "max_turn_rate", "turn_saturation_fraction",
    "ground_speed_min", "ground_speed_max", "final_slot_error_max", "airspeed_min",
    "formation_held_fraction",
    "airspeed_max", "airspeed_saturation_fraction", "plan_curvature_max", "cross_track_max",
    "delivery_ratio", "message_age_mean", "message_age_max", "rank_conflicts",
}  # fmt: skip


def test_run_writes_the_run_folder(tmp_path, capsys) -> None:
    """run writes every file; metrics.json has exactly the documented keys; exit 0."""
    out = tmp_path / "run"
    code = main(["run", "pocket", "--out", str(out), "--set", "sim.t_max=40"])
    assert code == 0
    for name in RUN_FILES:
        assert (out / name).stat().st_size > 0, name
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics) == METRIC_KEYS
    assert metrics["steps"] == 400
    with np.load(out / "trajectory.npz") as data:
        assert set(data.files) == {"t", "positions", "phase", "rank", "heading"}
        assert data["positions"].shape == (401, 3, 2)
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    assert {"time", "agent", "kind", "detail"} <= set(events[0])
    printed = capsys.readouterr().out
    assert "formation" in printed and str(out) in printed


def test_run_folder_scenario_reloads_and_reruns_identically(tmp_path) -> None:
    """scenario.toml is exactly what ran: loading and running it gives the same trajectory."""
    out = tmp_path / "run"
    assert main(["run", "paper-fig2", "--out", str(out), "--set", "sim.t_max=30"]) == 0
    again = ctrsim.simulate(ctrsim.load_scenario(out / "scenario.toml"))
    saved = ctrsim.Result.load(out)
    assert again.positions.tobytes() == saved.positions.tobytes()


def test_run_default_out_is_runs_name(tmp_path, monkeypatch) -> None:
    """Without --out the folder is runs/<name> under the current directory."""
    monkeypatch.chdir(tmp_path)
    assert main(["run", "pocket", "--set", "sim.t_max=5"]) == 0
    assert (tmp_path / "runs" / "pocket" / "metrics.json").exists()


@pytest.mark.parametrize(
    "args",
    [
        ["run", "no-such-scenario"],
        ["run", "pocket", "--set", "sim.memory=forever"],
        ["run", "pocket", "--set", "agents.detection_raduis=3"],
        ["run", "pocket", "--set", "nonsense"],
    ],
)
def test_run_invalid_exits_2_with_problem_list(args: list[str], capsys) -> None:
    """Invalid scenarios or overrides exit 2 and print the problems, no traceback."""
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "invalid scenario" in err and "Traceback" not in err


def test_console_script_runs_main_job(tmp_path) -> None:
    """`python -m ctrsim run` works as a separate process and prints the summary."""
    proc = subprocess.run(
        [sys.executable, "-m", "ctrsim", "run", "paper-fig1", "--out", str(tmp_path / "r"),
         "--set", "sim.t_max=10"],
        capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "paper-fig1" in proc.stdout
    assert (tmp_path / "r" / "trajectory.png").exists()


def test_ctrl_c_during_run_exits_130_and_keeps_the_steps(tmp_path, capsys, monkeypatch):
    """A KeyboardInterrupt in the middle of the run: exit 130, and the run folder holds
    the steps computed so far."""
    import ctrsim.engine.run

    advance, calls = ctrsim.engine.run.Run.advance, []

    def interrupted(self, k_end):
        calls.append(k_end)
        if len(calls) == 4:
            raise KeyboardInterrupt
        advance(self, k_end)

    monkeypatch.setattr(ctrsim.engine.run.Run, "advance", interrupted)
    out = tmp_path / "run"
    assert main(["run", "paper-fig1", "--out", str(out), "--set", "sim.t_max=50"]) == 130
    done = calls[2]  # the steps of the three chunks before the interrupted one
    assert f"interrupted at t = {done * 0.1:g}" in capsys.readouterr().err
    with np.load(out / "trajectory.npz") as data:
        assert data["positions"].shape == (done + 1, 3, 2)


def test_list_shows_the_built_in_sweeps_too(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "law-study (sweep)" in out and "deadlock-study (sweep)" in out


def test_run_computes_the_metrics_once_and_stores_the_trajectory_uncompressed(
    tmp_path, monkeypatch
) -> None:
    """ctrsim run passes one metrics computation to the folder, the figure and the
    summary (a long run's take seconds), and writes trajectory.npz's arrays stored, not
    deflated (zlib hardly shrinks them)."""
    import zipfile

    import ctrsim.results.metrics

    calls = []
    real = ctrsim.results.metrics.compute_metrics
    monkeypatch.setattr(ctrsim.results.metrics, "compute_metrics",
                        lambda result: calls.append(1) or real(result))  # fmt: skip
    out = tmp_path / "run"
    assert main(["run", "pocket", "--out", str(out), "--set", "sim.t_max=40"]) == 0
    assert len(calls) == 1
    with zipfile.ZipFile(out / "trajectory.npz") as z:
        assert {i.compress_type for i in z.infolist()} == {zipfile.ZIP_STORED}
