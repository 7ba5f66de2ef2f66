"""The agents' own maps, recomputed by replaying a run (ctrsim.results.replay), and what shows them:
the report's map layer data, `ctrsim plot --kind map`, `ctrsim animate --agent`."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import ctrsim
from ctrsim.cli.main import main
from ctrsim.geometry import BLACK
from ctrsim.results.replay import ReplayError, agent_maps, map_changes, recorded_steps
from ctrsim.scenario import with_overrides
from ctrsim.viz.report import map_layer

CASES = {
    "pocket static": ("pocket", {"sim.memory": "static", "sim.t_max": 120.0}),
    "paper-fig1": ("paper-fig1", {"sim.t_max": 150.0}),
    "3D": ("paper-fig3", {"sim.t_max": 120.0}),
    "record_every 7": ("pocket", {"sim.record_every": 7, "sim.t_max": 90.0}),
    "fixed-wing in gusts": ("fixed-wing-fig1", {"wind.gust": 0.05, "sim.t_max": 90.0}),
}


def _run(name: str, overrides: dict) -> ctrsim.Result:
    return ctrsim.simulate(with_overrides(ctrsim.load_scenario(name), overrides))


@pytest.mark.parametrize("case", CASES)
def test_changes_rebuild_the_maps_both_ways(case) -> None:
    """Applying map_changes' codes frame by frame gives agent_maps' maps at every frame,
    each code's old colour is what the map held, and undoing them all gives empty maps."""
    result = _run(*CASES[case])
    rows = list(range(0, len(result.t), 3))
    s = result.scenario
    maps = np.zeros((s.n_agents, s.world.shape[0] * s.world.shape[1]), np.uint8)
    history = []
    full = agent_maps(result, rows)
    for (row, codes), (row2, colour) in zip(map_changes(result, rows), full, strict=True):
        assert row == row2
        for i, c in enumerate(codes):
            assert np.all(np.diff(c // 16) > 0), "one code per cell, in cell order"
            assert np.array_equal(maps[i, c // 16], (c // 4) % 4)
            maps[i, c // 16] = c % 4
        assert np.array_equal(maps, colour.reshape(len(maps), -1)), row
        history.append(codes)
    assert any(len(c) for codes in history for c in codes), "the maps changed"
    for codes in reversed(history):
        for i, c in enumerate(codes):
            maps[i, c[::-1] // 16] = (c[::-1] // 4) % 4
    assert not maps.any()


def test_a_memoryless_map_holds_what_is_sensed_now() -> None:
    """With memory none (SPEC R2), a phase-1 agent's black cells are the obstacle cells whose
    nearest point is within r_d of its position (R1) and the cells of the agents it
    detects (the last row is t_max, where nothing is sensed: it keeps the step before's)."""
    result = _run("paper-fig1", {"sim.t_max": 150.0})
    s = result.scenario
    (nx, ny), res = s.world.shape, s.world.resolution
    x0, y0 = s.world.origin
    truth = np.zeros((nx, ny), bool)
    for o in s.obstacles:
        i0, j0 = int((o.corner[0] - x0) / res), int((o.corner[1] - y0) / res)
        truth[i0 : i0 + int(o.size[0] / res), j0 : j0 + int(o.size[1] / res)] = True
    ci, cj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    checked = 0
    for row, colour in agent_maps(result, list(range(0, len(result.t) - 1, 50))):
        p = result.positions[row]
        for i in range(s.n_agents):
            if result.phase[row, i] != 1:
                continue
            near_x = np.clip(p[i, 0], x0 + ci * res, x0 + (ci + 1) * res)
            near_y = np.clip(p[i, 1], y0 + cj * res, y0 + (cj + 1) * res)
            seen = np.hypot(near_x - p[i, 0], near_y - p[i, 1]) <= s.agents.detection_radius
            expected = truth & seen
            for j in range(s.n_agents):
                if j != i and np.hypot(*(p[j] - p[i])) <= s.agents.detection_radius:
                    expected[int((p[j, 0] - x0) / res), int((p[j, 1] - y0) / res)] = True
            assert np.array_equal(colour[i] == BLACK, expected), (row, i)
            checked += int(expected.any())
    assert checked > 5, "obstacles were in sight at some of the rows"


def test_a_changed_folder_is_refused(tmp_path) -> None:
    """A result whose recorded positions the replay does not reach is a ReplayError naming
    the time; rows out of order are a ValueError."""
    result = _run("pocket", {"sim.t_max": 30.0})
    moved = result.positions.copy()
    moved[100:, 0, 0] += 1e-9
    changed = dataclasses.replace(result, positions=moved)
    with pytest.raises(ReplayError, match=r"t = 10 s \(step 100\)"):
        list(agent_maps(changed, [0, 50, 100, 200]))
    with pytest.raises(ValueError, match="increasing rows"):
        list(agent_maps(result, [5, 5]))
    with pytest.raises(ValueError, match="increasing rows"):
        list(agent_maps(result, [len(result.t)]))
    layer = map_layer(changed, np.arange(0, 300, 10))
    assert layer["agents"] == [] and "another version of ctrsim" in layer["note"]


def test_map_layer_embeds_every_agent_and_respects_its_bound() -> None:
    """The report's layer: per agent the codes of all frames and frames + 1 offsets; past
    max_changes it is left out with a note."""
    result = _run("pocket", {"sim.memory": "static", "sim.t_max": 60.0})
    take = np.arange(0, len(result.t), 4)
    layer = map_layer(result, take)
    assert len(layer["agents"]) == 3 and layer["note"] == ""
    for a in layer["agents"]:
        assert len(a["starts"]) == len(take) + 1 and a["starts"][-1] == len(a["codes"])
    total = sum(len(a["codes"]) for a in layer["agents"])
    small = map_layer(result, take, max_changes=total - 1)
    assert small["agents"] == [] and f"{total - 1:,}" in small["note"]
    assert json.loads(json.dumps(layer)) == layer


def test_recorded_steps_follow_record_every() -> None:
    """Rows of a run with record_every = 7 are steps 0, 7, 14, ... and the last."""
    result = _run("pocket", {"sim.record_every": 7, "sim.t_max": 10.0})
    steps = recorded_steps(result)
    assert steps[:3].tolist() == [0, 7, 14] and steps[-1] == 100


@pytest.mark.slow  # an animation rendered whole
def test_plot_map_and_animate_agent(tmp_path, capsys) -> None:
    """`ctrsim plot --kind map --agent I --time T` writes a PNG that differs between agents
    and from the animation's frame without a map; `animate --agent` writes a GIF; a bad
    agent or time exits 1 naming the bound."""
    from PIL import Image

    run = tmp_path / "run"
    assert main(["run", "pocket", "--out", str(run), "--set", "sim.t_max=40"]) == 0
    pngs = {}
    for agent in (0, 1):
        out = tmp_path / f"map{agent}.png"
        args = ["plot", str(run), "--kind", "map", "--agent", str(agent), "--time", "30"]
        assert main([*args, "--out", str(out)]) == 0
        pngs[agent] = np.asarray(Image.open(out))
    assert pngs[0].shape == pngs[1].shape and not np.array_equal(pngs[0], pngs[1])
    gif = tmp_path / "a.gif"
    args = ["animate", str(run), "--agent", "0", "--speed", "10", "--out", str(gif)]
    assert main(args) == 0
    assert Image.open(gif).n_frames == 61  # 40 s at 10 s per second, 15 fps
    capsys.readouterr()
    assert main(["plot", str(run), "--kind", "map", "--agent", "3"]) == 1
    assert "agent = 3 must be an agent of the run: 0 .. 2" in capsys.readouterr().err
    assert main(["plot", str(run), "--kind", "map", "--time", "41"]) == 1
    assert "time = 41 s must lie in the run's [0, 40] s" in capsys.readouterr().err


def test_gusty_runs_replay_however_far_apart_the_rows(tmp_path) -> None:
    """Gusts are drawn 101 steps at a time: rows hundreds of steps apart still replay
    (the replay draws them as the run did), and plot --kind map works at any time."""
    result = _run("fixed-wing-fig1", {"wind.gust": 0.05, "sim.t_max": 60.0})
    rows = [0, 300, 599, 600]
    far = {r: c.copy() for r, c in agent_maps(result, rows)}
    near = {r: c.copy() for r, c in agent_maps(result, range(601)) if r in rows}
    assert all(np.array_equal(far[r], near[r]) for r in rows)
    run = result.save(tmp_path / "run")
    assert main(["plot", str(run), "--kind", "map", "--time", "30",
                 "--out", str(tmp_path / "m.png")]) == 0  # fmt: skip


@pytest.mark.slow  # an animation rendered whole
def test_animate_agent_on_a_short_run_draws_every_frame(tmp_path) -> None:
    """A 20 s run animated in 301 frames has several frames per recorded row: each draws
    the row's map (no frame is left without one)."""
    run = tmp_path / "run"
    assert main(["run", "pocket", "--out", str(run), "--set", "sim.t_max=20"]) == 0
    assert main(["animate", str(run), "--agent", "1", "--out", str(tmp_path / "a.gif")]) == 0
    from PIL import Image

    with Image.open(tmp_path / "a.gif") as im:
        assert im.n_frames == 301


def test_plot_agent_and_time_only_with_kind_map(tmp_path, capsys) -> None:
    """--agent or --time with another kind is an error saying so, not silently ignored."""
    run = tmp_path / "run"
    assert main(["run", "pocket", "--out", str(run), "--set", "sim.t_max=5"]) == 0
    capsys.readouterr()
    assert main(["plot", str(run), "--kind", "errors", "--agent", "1"]) == 1
    assert "--agent and --time are for --kind map, not --kind errors" in capsys.readouterr().err


def test_changes_rebuild_the_maps_under_position_noise() -> None:
    """Agents marked where noisy views put them (3 m sigma) may lie beyond the sensing
    reach: the codes still rebuild every map."""
    s = with_overrides(ctrsim.load_scenario("paper-fig1"), {
        "sensing.position_noise": 3.0, "sim.t_max": 60.0,
        "agents.starts": [[10.0, 10.0], [22.0, 10.0], [10.0, 22.0]]})  # fmt: skip
    result = ctrsim.simulate(s)
    rows = list(range(0, len(result.t), 2))
    maps = np.zeros((3, 200 * 200), np.uint8)
    for (row, codes), (_, colour) in zip(map_changes(result, rows), agent_maps(result, rows),
                                         strict=True):  # fmt: skip
        for i, c in enumerate(codes):
            maps[i, c // 16] = c % 4
        assert np.array_equal(maps, colour.reshape(3, -1)), row
