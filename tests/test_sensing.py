"""Imperfect sensing (SPEC R22): the [sensing] keys, noise that acts where SPEC says and
nowhere else, and runs reproducible from sim.seed alone."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import ctrsim
from ctrsim.engine.simulation import Simulation
from ctrsim.geometry import BLACK
from ctrsim.results.replay import agent_maps
from ctrsim.scenario import with_overrides
from ctrsim.sweep import load_sweep, read_rows, run_sweep

ALL = {"sensing.position_noise": 0.3, "sensing.own_position_noise": 0.3,
       "sensing.miss_probability": 0.2, "sensing.agent_miss_probability": 0.2}  # fmt: skip


def _run(name: str, **overrides) -> ctrsim.Result:
    return ctrsim.simulate(with_overrides(ctrsim.load_scenario(name), overrides))


@pytest.mark.parametrize(
    ("key", "value", "said"),
    [("position_noise", -0.1, "sensing.position_noise = -0.1 must lie in [0, 226.274)"),
     ("own_position_noise", -1.0, "sensing.own_position_noise = -1 must lie in [0, 226.274)"),
     ("position_noise", 1e308, "308 must lie in [0, 226.274) .a sigma, m, below the area"),
     ("own_position_noise", 1e308, "own_position_noise = 1e"),
     ("miss_probability", 1.0, "sensing.miss_probability = 1 must lie in [0, 1)"),
     ("agent_miss_probability", -0.5, "sensing.agent_miss_probability = -0.5 must lie in")],
)  # fmt: skip
def test_bad_values_are_named_with_their_bound(key, value, said) -> None:
    """Each key's bound, named with the value; a misspelt key gets a suggestion."""
    with pytest.raises(ctrsim.ScenarioError, match=said.replace("[", r"\[").replace(")", r"\)")):
        with_overrides(ctrsim.load_scenario("pocket"), {f"sensing.{key}": value})
    with pytest.raises(ctrsim.ScenarioError, match="did you mean position_noise"):
        with_overrides(ctrsim.load_scenario("pocket"), {"sensing.position_nose": 0.1})


def test_zero_noise_is_todays_run_and_the_keys_round_trip() -> None:
    """An explicit [sensing] table of zeros gives the run without it bit for bit; a noisy
    scenario written to TOML reads back equal."""
    zeros = {
        f"sensing.{k}": 0.0
        for k in (
            "position_noise",
            "own_position_noise",
            "miss_probability",
            "agent_miss_probability",
        )
    }
    a, b = _run("paper-fig1", **zeros), _run("paper-fig1")
    assert np.array_equal(a.positions, b.positions) and a.events == b.events
    assert a.estimate is None
    noisy = with_overrides(ctrsim.load_scenario("pocket"), ALL)
    assert ctrsim.loads_scenario(noisy.to_toml()) == noisy


def test_a_noisy_run_is_reproducible_from_its_seed() -> None:
    """The same seed gives the same run; another seed another; stepped, paused to ask
    the laws, or run in one call, the run is the same bit for bit."""
    s = with_overrides(ctrsim.load_scenario("paper-fig1"), {**ALL, "sim.t_max": 200.0,
                                                            "sim.seed": 4})  # fmt: skip
    a, b = ctrsim.simulate(s), ctrsim.simulate(s)
    assert np.array_equal(a.positions, b.positions)
    assert np.array_equal(a.estimate, b.estimate)
    other = ctrsim.simulate(with_overrides(s, {"sim.seed": 5}))
    assert not np.array_equal(a.positions, other.positions)
    sim = Simulation(s)
    while not sim.done:
        if sim.state.step % 7 == 0:
            sim.law_commands()
        sim.step()
    stepped = sim.result()
    assert np.array_equal(stepped.positions, a.positions)
    assert np.array_equal(stepped.estimate, a.estimate)
    with pytest.raises(ValueError, match="reference engine has no imperfect sensing"):
        ctrsim.simulate(s, engine="reference")


def test_noisy_runs_repeat_in_separate_processes(tmp_path) -> None:
    """50 noisy runs (seeds 0..49) in two separate processes give the same trajectories."""
    code = """
import sys, hashlib, ctrsim
from ctrsim.scenario import with_overrides
base = with_overrides(ctrsim.load_scenario("pocket"), {"sensing.position_noise": 0.3,
    "sensing.own_position_noise": 0.3, "sensing.miss_probability": 0.2,
    "sensing.agent_miss_probability": 0.2, "sim.t_max": 20.0})
h = hashlib.sha256()
for seed in range(50):
    r = ctrsim.simulate(with_overrides(base, {"sim.seed": seed}))
    h.update(r.positions.tobytes()); h.update(r.estimate.tobytes())
print(h.hexdigest())
"""
    digests = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              check=True).stdout.strip() for _ in range(2)}  # fmt: skip
    assert len(digests) == 1


def test_a_noisy_sweep_gives_the_same_rows_on_one_and_two_workers(tmp_path) -> None:
    """Each run draws its sim.seed from the sweep's seed: 1 and 2 workers store the same
    rows; a noise level grid shares each repetition's seed (paired draws)."""
    (tmp_path / "s.toml").write_text(
        'scenario = "pocket"\nruns_per_point = 3\nseed = 2\n[grid]\n'
        '"sensing.position_noise" = [0.0, 0.5]\n"sensing.miss_probability" = [0.0, 0.2]\n'
        '"sim.t_max" = [40.0]\n'
    )
    sweep = load_sweep(tmp_path / "s.toml")
    rows = []
    for workers in (1, 2):
        run_sweep(sweep, tmp_path / f"w{workers}", workers=workers, progress=None)
        rows.append([{k: v for k, v in r.items() if k != "wall_time"}
                     for r in read_rows(tmp_path / f"w{workers}")[1]])  # fmt: skip
    assert rows[0] == rows[1]
    by_rep = {}
    for r in rows[0]:
        by_rep.setdefault(r["rep"], set()).add(r["seed"])
    assert all(len(seeds) == 1 for seeds in by_rep.values())


def test_own_estimates_scatter_by_their_sigma_and_are_saved(tmp_path) -> None:
    """The estimate differs from the true position by Gaussian noise of the given sigma
    on each axis (mean 0); it is in trajectory.npz and reads back exactly."""
    r = _run("paper-fig1", **{"sensing.own_position_noise": 0.5})
    error = (r.estimate - r.positions).reshape(-1, 2)
    assert np.abs(error.mean(axis=0)).max() < 0.02
    assert np.allclose(error.std(axis=0), 0.5, rtol=0.03)
    back = ctrsim.Result.load(r.save(tmp_path / "run"))
    assert np.array_equal(back.estimate, r.estimate)


def test_phase_switches_use_true_positions() -> None:
    """With large own-position noise each agent enters phase 2 in the step its true
    distance to p_g first falls within D."""
    r = _run("paper-fig1", **{"sensing.own_position_noise": 3.0})
    d = np.hypot(*(r.positions[:, :, :2] - (150.0, 150.0)).transpose(2, 0, 1))
    for e in r.events_of("phase_switch"):
        k = round(e.time / 0.1)
        assert d[k, e.agent] <= r.scenario.switch_radius < d[k - 1, e.agent]


def test_missed_cells_follow_their_probability() -> None:
    """With memory none, an agent's map holds about 1 - q of the obstacle cells within
    r_d of it: each is missed with probability q in each step."""
    r = _run("paper-fig1", **{"sensing.miss_probability": 0.3, "sim.t_max": 150.0})
    s = r.scenario
    from ctrsim.scenario.world import obstacle_grid

    truth = obstacle_grid(s) > 0
    ci, cj = np.meshgrid(np.arange(200), np.arange(200), indexing="ij")
    seen = held = 0
    for row, colour in agent_maps(r, list(range(0, 1500, 10))):
        for i in range(3):
            if r.phase[row, i] != 1:
                continue
            x, y = r.positions[row, i]
            near = np.hypot(np.clip(x, ci, ci + 1) - x, np.clip(y, cj, cj + 1) - y) <= 15.0
            cells = truth & near
            seen += int(cells.sum())
            held += int((cells & (colour[i] == BLACK)).sum())
    assert seen > 2000
    assert held / seen == pytest.approx(0.7, abs=0.03)


def test_missed_agents_follow_their_probability() -> None:
    """Agents within r_d of each other are marked on each other's maps in about 1 - q of
    the steps."""
    s = with_overrides(
        ctrsim.load_scenario("paper-fig1"),
        {
            "sensing.agent_miss_probability": 0.4,
            "sim.t_max": 100.0,
            "agents.starts": [[10.0, 10.0], [18.0, 10.0], [185.0, 10.0]],
        },
    )  # 0 and 1 fly together
    sim = Simulation(s)
    marked = pairs = 0
    while not sim.done:
        p = sim.state.positions  # where step k senses from
        state = sim.step()
        for i in np.flatnonzero(state.phases == 1):
            m = sim.agent_map(i)
            for j in range(len(p)):
                if j != i and np.linalg.norm(p[j] - p[i]) <= s.agents.detection_radius - 1.0:
                    pairs += 1
                    marked += m[int(p[j, 0]), int(p[j, 1])] == BLACK
    assert pairs > 100
    assert marked / pairs == pytest.approx(0.6, abs=0.08)


def test_sensed_positions_are_noisy_where_the_agents_mark_each_other() -> None:
    """With position_noise, an agent marks another in the cell its noisy view puts it
    in: mostly not the true cell when sigma spans several cells."""
    s = with_overrides(ctrsim.load_scenario("paper-fig1"), {
        "sensing.position_noise": 2.0, "sim.t_max": 100.0,
        "agents.starts": [[10.0, 10.0], [18.0, 10.0], [185.0, 10.0]]})  # fmt: skip
    sim = Simulation(s)
    exact = pairs = 0
    while not sim.done:
        p = sim.state.positions
        state = sim.step()
        for i, j in ((0, 1), (1, 0)):
            if state.phases[i] == 1 and np.linalg.norm(p[j] - p[i]) <= 12.0:
                pairs += 1
                exact += sim.agent_map(i)[int(p[j, 0]), int(p[j, 1])] == BLACK
    assert pairs > 100 and exact / pairs < 0.5
