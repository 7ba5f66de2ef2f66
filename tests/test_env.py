"""ctrsim.env: the PettingZoo ParallelEnv (the rl extra), its API, seeding, observations,
rewards, and the paper policy that flies as simulate() does."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ctrsim
from ctrsim.results.metrics import held_rows
from ctrsim.scenario import with_overrides

pettingzoo = pytest.importorskip("pettingzoo", reason='the rl extra: pip install "ctrsim[rl]"')
from pettingzoo.test import parallel_api_test, parallel_seed_test  # noqa: E402

from ctrsim.env import paper_policy, parallel_env  # noqa: E402


def test_parallel_api_test_passes() -> None:
    """PettingZoo's own API test, 1,000 cycles, on paper-fig1 (random headings)."""
    parallel_api_test(parallel_env("paper-fig1", t_max=150.0), num_cycles=1000)


def test_parallel_api_test_passes_for_fixed_wings() -> None:
    """The same for fixed-wings in wind (turn-rate actions)."""
    parallel_api_test(parallel_env("fixed-wing-fig1", t_max=120.0), num_cycles=1000)


def test_parallel_seed_test_passes() -> None:
    """PettingZoo's seed test: two envs reset with one seed give the same episode, also
    with gusts (the env's one randomness, from the seed)."""
    gusty = with_overrides(ctrsim.load_scenario("fixed-wing-fig1"), {"wind.gust": 0.05})
    parallel_seed_test(lambda: parallel_env(gusty, t_max=60.0), num_cycles=300)
    parallel_seed_test(lambda: parallel_env("paper-fig1", t_max=60.0), num_cycles=300)


def test_the_paper_policy_flies_as_simulate() -> None:
    """An episode of paper-fig1 driven by paper_policy gives simulate()'s trajectory to
    1e-9 m, and ends when the formation has held (terminated), not at t_max."""
    s = ctrsim.load_scenario("paper-fig1")
    env = parallel_env(s)
    env.reset(seed=0)
    terminated, returns = False, dict.fromkeys(env.possible_agents, 0.0)
    while env.agents:
        _, rewards, terminations, _, infos = env.step(paper_policy(env))
        terminated = all(terminations.values())
        for agent, r in rewards.items():
            returns[agent] += r
    assert all(info["terms"]["formed"] == 100.0 for info in infos.values())
    assert all(r > 200.0 for r in returns.values()), returns
    flown = env.sim.result()
    free = ctrsim.simulate(s)
    k = len(flown.t)
    assert terminated and k < len(free.t)
    assert np.abs(flown.positions - free.positions[:k]).max() < 1e-9
    # the episode ends at the step the metrics date the hold complete, no sooner: the
    # flown run's own metrics find the formation reached, at simulate()'s time
    assert flown.metrics()["formation_reached"]
    formed_at = free.metrics()["time_to_formation"]
    assert flown.metrics()["time_to_formation"] == formed_at == pytest.approx(320.7)
    first = round(formed_at / s.sim.dt)
    assert k - 1 == first + held_rows(s) - 1


def test_spaces_are_the_same_objects_and_observations_fit_them() -> None:
    """observation_space and action_space return one object per agent; every observation
    lies in its space; the map patch is the agent's own map around it."""
    env = parallel_env("paper-fig1", patch=9, neighbours=2)
    obs, _ = env.reset(seed=1)
    for agent in env.possible_agents:
        assert env.observation_space(agent) is env.observation_space(agent)
        assert env.action_space(agent) is env.action_space(agent)
        assert env.observation_space(agent).contains(obs[agent])
    assert obs["uav_0"]["map"].shape == (9, 9)
    for _ in range(600):
        obs, *_ = env.step({})
    i = 0
    full = env.sim.agent_map(i)
    cell = np.floor(env.sim.state.positions[i, :2] / 1.0).astype(int)
    assert np.array_equal(obs["uav_0"]["map"], full[cell[0] - 4 : cell[0] + 5,
                                                    cell[1] - 4 : cell[1] + 5])  # fmt: skip


def _check_frame(obs: dict, state, agents: list[str]) -> int:
    """The observations of state in each agent's frame; returns how many agents were
    sensed in all."""
    sensed = 0
    for i, agent in enumerate(agents):
        o, psi, p = obs[agent], state.headings[i], state.positions[i]
        rel = np.asarray((150.0, 150.0)) - p
        tx, ty = o["target"]
        assert math.hypot(tx, ty) == pytest.approx(math.hypot(*rel))
        bearing = math.atan2(ty, tx) - (math.atan2(rel[1], rel[0]) - psi)
        assert math.remainder(bearing, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
        assert o["heading"] == pytest.approx([math.cos(psi), math.sin(psi)])
        gaps = {j: float(np.linalg.norm(state.positions[j] - p)) for j in range(3) if j != i}
        seen = sorted((j for j in gaps if gaps[j] <= 15.0), key=gaps.get)
        assert o["neighbour_mask"].tolist() == [1] * len(seen) + [0] * (3 - len(seen))
        for slot, j in enumerate(seen):
            assert np.linalg.norm(o["neighbours"][slot]) == pytest.approx(gaps[j])
        assert not o["neighbours"][len(seen) :].any()
        sensed += len(seen)
    return sensed


def test_observations_are_in_the_agents_own_frame() -> None:
    """The target's and the sensed agents' offsets are seen at their bearing from the
    agent's heading and at their true distance; the nearest first, the rest masked."""
    env = parallel_env("paper-fig1", neighbours=3)
    env.reset()
    sensed = 0
    for k in range(2000):
        obs, *_ = env.step({})
        if k % 20 == 0:
            sensed += _check_frame(obs, env.sim.state, env.possible_agents)
    assert sensed > 0, "the agents sensed each other at some of the steps"


def test_rewards_are_the_sums_of_their_terms() -> None:
    """Each reward is the sum of the terms in its info; phase-1 progress is the metres
    come closer to p_g, weighted; an agent held back (a heading away from the target)
    gets a negative progress."""
    env = parallel_env("paper-fig1", progress_weight=2.0)
    env.reset()
    before = env.sim.state.positions.copy()
    away = {"uav_0": np.array([math.atan2(*(before[0, :2] - (150.0, 150.0))[::-1])])}
    _, rewards, _, _, infos = env.step(away)
    after = env.sim.state.positions
    for agent, r in rewards.items():
        assert r == pytest.approx(sum(infos[agent]["terms"].values()))
    d = [np.hypot(*(p[:2] - (150.0, 150.0))) for p in (before[1], after[1])]
    assert infos["uav_1"]["terms"]["progress"] == pytest.approx(2.0 * (d[0] - d[1]))
    assert infos["uav_0"]["terms"]["progress"] == pytest.approx(-2.0 * 0.1, rel=1e-6)


def test_truncation_at_t_max_and_bad_input() -> None:
    """An episode that does not form is truncated at t_max; after it, step() asks for a
    reset; an unknown agent in the actions or an unknown option is an error naming it."""
    env = parallel_env("pocket", t_max=5.0)
    env.reset()
    steps = 0
    while env.agents:
        _, _, terminations, truncations, _ = env.step({})
        steps += 1
    assert steps == 50 and all(truncations.values()) and not any(terminations.values())
    with pytest.raises(RuntimeError, match="call reset"):
        env.step({})
    env.reset()
    with pytest.raises(ValueError, match="'uav_9' is not an agent of this env"):
        env.step({"uav_9": np.array([0.0])})
    with pytest.raises(TypeError, match="unknown option 'neighbors'; did you mean neighbours"):
        parallel_env("pocket", neighbors=2)
    with pytest.raises(ValueError, match="patch = 4 must be an odd integer >= 1"):
        parallel_env("pocket", patch=4)


def test_render_draws_the_current_frame() -> None:
    """render() with render_mode rgb_array is an (h, w, 3) uint8 frame that changes as
    the agents move; without a render mode it is None."""
    env = parallel_env("pocket", render_mode="rgb_array")
    env.reset()
    first = env.render()
    for _ in range(100):
        env.step({})
    assert first.ndim == 3 and first.shape[2] == 3 and first.dtype == np.uint8
    assert (env.render() != first).any()
    env.close()
    assert parallel_env("pocket").render() is None


def test_episodes_differ_after_a_seed_and_repeat_with_it() -> None:
    """reset() without a seed draws a new noise seed from the env's generator: two
    episodes after reset(seed=3) differ; reset(seed=3) repeats the first."""
    noisy = with_overrides(
        ctrsim.load_scenario("pocket"),
        {"sensing.position_noise": 0.5, "sensing.own_position_noise": 0.5},
    )
    env = parallel_env(noisy, t_max=10.0)

    def episode(seed=None):
        env.reset(seed=seed)
        while env.agents:
            env.step({})
        return env.sim.result().positions

    a = episode(3)
    b = episode()
    assert not np.array_equal(a, b)
    assert np.array_equal(episode(3), a)
    with pytest.raises(ValueError, match="neighbours = 0 must be an integer >= 1"):
        parallel_env("pocket", neighbours=0)


def test_noisy_observations_are_the_agents_views() -> None:
    """Under own-position noise an agent observes the target from where it believes it
    is (its estimate, as the trajectory records it), not from where it is."""
    noisy = with_overrides(ctrsim.load_scenario("paper-fig1"), {"sensing.own_position_noise": 2.0})
    env = parallel_env(noisy)
    obs, _ = env.reset(seed=0)
    for _ in range(5):
        obs, *_ = env.step({})
    believed = env.sim.state.views[0, 0, :2]
    rel = np.asarray((150.0, 150.0)) - believed
    assert math.hypot(*obs["uav_0"]["target"]) == pytest.approx(math.hypot(*rel))
    true = np.asarray((150.0, 150.0)) - env.sim.state.positions[0, :2]
    assert abs(math.hypot(*rel) - math.hypot(*true)) > 1e-3


def _leader_seen(env, obs, agent: int) -> np.ndarray | None:
    """The world offset from agent to the leader that obs says (None: not known)."""
    o = obs[f"uav_{agent}"]
    if not o["leader_known"]:
        return None
    c, s = o["heading"]
    return np.array([[c, -s], [s, c]]) @ o["leader"]  # the agent's frame -> the world


def test_the_leader_is_observed_where_the_agent_believes_it_is() -> None:
    """With the paper's perfect link a follower observes the rank-1 agent where it is,
    the leader itself observes none; with a radio of 5 m range (SPEC R29) no agent hears
    another's entry, each claims rank 1, believes itself the leader and observes none."""
    env = parallel_env("paper-fig1")
    obs, _ = env.reset(seed=0)
    while env.agents and env.sim.state.ranks.tolist().count(0) > 1:
        obs, *_ = env.step(paper_policy(env))
    state = env.sim.state
    leader = int(np.flatnonzero(state.ranks == 1)[0])
    for i in range(3):
        seen = _leader_seen(env, obs, i)
        if i == leader:
            assert seen is None
        else:
            assert seen == pytest.approx(state.positions[leader, :2] - state.positions[i, :2])
    with pytest.warns(ctrsim.ScenarioWarning, match="comms.range"):
        deaf = with_overrides(ctrsim.load_scenario("paper-fig1"), {"comms.range": 5.0})
    env = parallel_env(deaf, t_max=400.0)
    obs, _ = env.reset(seed=0)
    while env.agents:
        obs, *_ = env.step(paper_policy(env))
    assert env.sim.state.ranks.tolist() == [1, 1, 1]
    assert all(_leader_seen(env, obs, i) is None for i in range(3))
