"""Step-API benchmark: ctrsim.Simulation.step() calls per second on paper-fig1 (3 agents),
without and with a command for one agent, against simulate()'s steps per second measured
in the same process; and, when the rl extra is installed, the PettingZoo env's steps per
second with the paper policy and with random actions.

Run on demand: python benchmarks/bench_step.py [--repeats N]. Each figure is the fastest
of --repeats runs after one untimed (which compiles or loads the kernels).
"""

from __future__ import annotations

import argparse
import time

import ctrsim
from ctrsim.engine.simulation import Simulation


def _best(repeats: int, fn) -> float:
    """The fastest of repeats timed calls of fn (s), after one untimed."""
    fn()
    walls = []
    for _ in range(repeats):
        began = time.perf_counter()
        fn()
        walls.append(time.perf_counter() - began)
    return min(walls)


def _stepped(s, commands) -> None:
    sim = Simulation(s)
    while not sim.done:
        sim.step(commands)


def _env_steps(s, policy: str) -> int:
    """One episode of the env with the paper policy or random actions; its steps."""
    from ctrsim.env import paper_policy, parallel_env

    env = parallel_env(s)
    env.reset(seed=0)
    steps = 0
    while env.agents:
        if policy == "paper":
            actions = paper_policy(env)
        else:
            actions = {a: env.action_space(a).sample() for a in env.agents}
        env.step(actions)
        steps += 1
    env.close()
    return steps


def main() -> None:
    """Print the figures."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    s = ctrsim.load_scenario("paper-fig1")
    steps = s.steps
    whole = _best(args.repeats, lambda: ctrsim.simulate(s))
    print(f"paper-fig1: simulate() {steps / whole:9.0f} steps/s ({whole:.3f} s for {steps})")
    for name, commands in (("no commands", None), ("agent 0 commanded", {0: 0.5})):
        wall = _best(args.repeats, lambda c=commands: _stepped(s, c))
        print(f"paper-fig1: step(), {name:17s} {steps / wall:9.0f} steps/s "
              f"({wall / whole:.1f}x simulate's time; target >= 20,000 steps/s)")  # fmt: skip
    try:
        import importlib

        importlib.import_module("ctrsim.env")
    except ImportError as exc:
        print(f"env figures skipped: {exc}")
        return
    for policy in ("paper", "random"):
        count = [0]

        def episode(p=policy, c=count) -> None:
            c[0] = _env_steps(s, p)

        wall = _best(args.repeats, episode)
        print(f"paper-fig1: parallel_env, {policy} policy {count[0] / wall:9.0f} env steps/s "
              f"({count[0]} steps)")  # fmt: skip


if __name__ == "__main__":
    main()
