"""
The PettingZoo environment with a random policy
===============================================

:mod:`ctrsim.env` is a PettingZoo ``ParallelEnv`` over :class:`ctrsim.Simulation` (the
``rl`` extra): each UAV is an agent, its action a desired heading (point model), its
observation what it senses in its own frame, its reward the progress it makes. Here one
episode with random actions and one with ``paper_policy`` (the paper's law's own
command), both truncated at 400 s instead of the scenario's 800 s.
"""

import matplotlib.pyplot as plt
import numpy as np

from ctrsim.env import paper_policy, parallel_env

env = parallel_env("paper-fig1", t_max=400.0)
curves = {}
for name in ("random", "paper"):
    observations, infos = env.reset(seed=0)
    for i, agent in enumerate(env.possible_agents):
        env.action_space(agent).seed(i)
    returns = dict.fromkeys(env.possible_agents, 0.0)
    history = []
    while env.agents:
        if name == "paper":
            actions = paper_policy(env)
        else:
            actions = {a: env.action_space(a).sample() for a in env.agents}
        observations, rewards, terminations, truncations, infos = env.step(actions)
        for agent, r in rewards.items():
            returns[agent] += r
        history.append((env.sim.t, sum(returns.values())))
    curves[name] = np.array(history)
    print(name, {a: round(r, 1) for a, r in returns.items()}, f"t = {env.sim.t:.1f} s")

agent = env.possible_agents[0]
print("observation keys of", agent, sorted(env.observation_space(agent).spaces))

fig, ax = plt.subplots(figsize=(8, 4))
for name, curve in curves.items():
    ax.plot(curve[:, 0], curve[:, 1], label=f"{name} policy")
ax.set_xlabel("t [s]")
ax.set_ylabel("team return so far")
ax.legend()
