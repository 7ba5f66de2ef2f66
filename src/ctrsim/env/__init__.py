"""ctrsim.env: a PettingZoo ParallelEnv over ctrsim.Simulation (the `rl` extra).

Each UAV is an agent ("uav_0", ...). An action replaces its law for one step: a desired
heading (rad, CCW from +x) for the point model, a turn-rate command in [-1, 1] omega_max
for a fixed-wing; the vehicle model then flies it (ctrsim.Simulation.step). An agent left
out of the actions follows its law. Observations are in the agent's own frame (x along
its heading, y to its left): the target, the agents it senses, its heading, phase and
rank, and a patch of its own map. Rewards are sums of documented terms (EnvOptions),
each also in the infos. The episode terminates when the formation has held for
hold_time, and is truncated at t_max.
"""

from __future__ import annotations

try:
    import gymnasium  # noqa: F401
    import pettingzoo  # noqa: F401
except ImportError as exc:  # the rl extra
    raise ImportError(f'ctrsim.env needs the rl extra: pip install "ctrsim[rl]" ({exc})') from None

from .options import EnvOptions
from .parallel import CtrsimParallelEnv, parallel_env
from .policy import paper_policy

__all__ = ["CtrsimParallelEnv", "EnvOptions", "paper_policy", "parallel_env"]
